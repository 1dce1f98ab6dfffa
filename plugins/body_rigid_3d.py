"""Rigid bodies in 3D: six degrees of freedom, advanced in the same integrator stages as the fluid (Cao et al.'s
Eqs 14-18, docs/methods.md, in three dimensions).

Translation: dX/dt = V, M dV/dt = F + M g. Rotation about the centre of gravity G, in the world frame:
dL/dt = T (the angular momentum L and the torque T about G), the orientation a unit quaternion q = (w, x, y, z)
with dq/dt = 1/2 (0, omega) (x) q, omega = I^-1 L, I = R I_b R^T (I_b the inertia tensor in the body's frame,
R the rotation of q; q is renormalised at each evaluation). The body's particles follow the rigid motion:
x_k = G + R r_k, v_k = V + omega x (R r_k), a_k = A + alpha x (R r_k) + omega x (omega x R r_k), with
alpha = I^-1 (T - omega x L) (Euler's equations in the world frame); the walls pass reads a_k (Adami walls).

The body is solid: fluid is made nowhere inside its shape, and its particles are the lattice points inside it
within ``scheme.boundary.layers`` spacings of its surface. Its mass is given; its inertia tensor is computed from
the lattice points of the whole solid at the scene's dx (uniform density), or given (``inertia``, the principal
moments along x, y, z of the body's frame at t = 0).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from sphkit.fields import Field as StateField
from sphkit.interfaces import Body
from sphkit.jit import jit

from .pair_terms import reaction_contribution

Vec3 = tuple[float, float, float]


# --------------------------------------------------------------------------- quaternions (numpy)
def quat_mul(a, b):
    """The Hamilton product a (x) b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def rotation(q):
    """The rotation matrix of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def inertia_of(points, mass):
    """The inertia tensor about the points' mean of ``mass`` spread evenly over ``points`` (n, 3)."""
    r = points - points.mean(axis=0)
    m = mass / len(points)
    return m * (np.sum(r * r) * np.eye(3) - r.T @ r)


def angular_rates(q, L, inverse_inertia_body, torque):
    """(omega, alpha, dq/dt) in the world frame from the orientation q, the angular momentum L, the inverse of the
    body-frame inertia tensor and the torque (numpy reference of :func:`_angular`)."""
    R = rotation(q)
    inv = R @ inverse_inertia_body @ R.T
    omega = inv @ L
    alpha = inv @ (torque - np.cross(omega, L))
    qdot = 0.5 * quat_mul(np.array([0.0, *omega]), q)
    return omega, alpha, qdot


def _angular_impl(q, L, inv_body, torque, omega, alpha, qdot):
    """:func:`angular_rates` into ``omega``, ``alpha``, ``qdot`` (compiled: a body's rates are taken at every
    evaluation)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    inv = R @ inv_body @ R.T
    for a in range(3):
        omega[a] = inv[a, 0] * L[0] + inv[a, 1] * L[1] + inv[a, 2] * L[2]
    t0 = torque[0] - (omega[1] * L[2] - omega[2] * L[1])
    t1 = torque[1] - (omega[2] * L[0] - omega[0] * L[2])
    t2 = torque[2] - (omega[0] * L[1] - omega[1] * L[0])
    for a in range(3):
        alpha[a] = inv[a, 0] * t0 + inv[a, 1] * t1 + inv[a, 2] * t2
    ox, oy, oz = omega[0], omega[1], omega[2]  # 1/2 (0, omega) (x) q
    qdot[0] = 0.5 * (-ox * x - oy * y - oz * z)
    qdot[1] = 0.5 * (ox * w + oy * z - oz * y)
    qdot[2] = 0.5 * (-ox * z + oy * w + oz * x)
    qdot[3] = 0.5 * (ox * y - oy * x + oz * w)


_cache = {}


def _placer():
    if "place" not in _cache:
        _cache["place"] = jit(_place)
    return _cache["place"]


def _place(pos, vel, bacc, body, ids, bid, first_id, r0, R, X, V, A, om, al):
    for i in range(pos.shape[0]):
        if body[i] != bid:
            continue
        k = ids[i] - first_id
        r = np.empty(3)
        for a in range(3):
            r[a] = R[a, 0] * r0[k, 0] + R[a, 1] * r0[k, 1] + R[a, 2] * r0[k, 2]
        wr0 = om[1] * r[2] - om[2] * r[1]  # omega x r
        wr1 = om[2] * r[0] - om[0] * r[2]
        wr2 = om[0] * r[1] - om[1] * r[0]
        pos[i, 0] = X[0] + r[0]
        pos[i, 1] = X[1] + r[1]
        pos[i, 2] = X[2] + r[2]
        vel[i, 0] = V[0] + wr0
        vel[i, 1] = V[1] + wr1
        vel[i, 2] = V[2] + wr2
        # a = A + alpha x r + omega x (omega x r)
        bacc[i, 0] = A[0] + (al[1] * r[2] - al[2] * r[1]) + (om[1] * wr2 - om[2] * wr1)
        bacc[i, 1] = A[1] + (al[2] * r[0] - al[0] * r[2]) + (om[2] * wr0 - om[0] * wr2)
        bacc[i, 2] = A[2] + (al[0] * r[1] - al[1] * r[0]) + (om[0] * wr1 - om[1] * wr0)


class RigidBody3D(Body):
    """A rigid box or sphere (or the inside of a closed mesh), free or fixed, in a 3D scene."""

    name = "rigid-3d"
    reference = "Cao et al. section 2.2, Eqs 14-18 in 3D (docs/methods.md); unit-quaternion attitude"
    dims = (3,)

    shape: Literal["box", "sphere", "mesh"] = Field("box", description="a box (center, size), a sphere (center, "
                                                                      "radius) or the inside of a closed mesh")
    center: Vec3 = Field((0.0, 0.0, 0.0), description="the box's or sphere's centre [m]")
    size: Vec3 = Field((0.2, 0.2, 0.2), description="the box's edges along x, y, z [m]")
    radius: float = Field(0.1, gt=0, description="the sphere's radius [m]")
    mesh: str | None = Field(None, description="shape = 'mesh': a closed triangle surface (STL, OBJ, PLY) [m]")
    mass: float = Field(1.0, gt=0, description="mass [kg]")
    inertia: Vec3 | None = Field(None, description="principal moments of inertia about G along the body's x, y, z "
                                                   "at t = 0 [kg m^2]; default: from the solid's lattice points, "
                                                   "uniform density")
    cog: Vec3 | None = Field(None, description="centre of gravity G [m] (default: the solid's centroid)")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="initial velocity of G [m/s]")
    omega: Vec3 = Field((0.0, 0.0, 0.0), description="initial angular velocity (world frame) [rad/s]")
    fixed: bool = Field(False, description="held still (a fixed obstacle)")

    _state = PrivateAttr()
    _dx = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _shape(self):
        if (self.mesh is not None) != (self.shape == "mesh"):
            raise ValueError("mesh: given exactly when shape = 'mesh'")
        return self

    # ---- geometry -------------------------------------------------------
    def _inside(self, pts):
        pts = np.asarray(pts, float)
        if self.shape == "box":
            h = 0.5 * np.asarray(self.size, float)
            return np.all(np.abs(pts - np.asarray(self.center, float)) <= h, axis=1)
        if self.shape == "sphere":
            return np.linalg.norm(pts - np.asarray(self.center, float), axis=1) <= self.radius
        from sphkit.meshes import inside_mesh

        return inside_mesh(pts, self.mesh)

    def _depth(self, pts):
        """How far inside the surface each point lies (box, sphere; a mesh: from its closest surface point)."""
        pts = np.asarray(pts, float)
        if self.shape == "box":
            h = 0.5 * np.asarray(self.size, float)
            return np.min(h - np.abs(pts - np.asarray(self.center, float)), axis=1)
        if self.shape == "sphere":
            return self.radius - np.linalg.norm(pts - np.asarray(self.center, float), axis=1)
        from sphkit.meshes import distance_to_surface

        return distance_to_surface(pts, self.mesh)

    def _bounds(self):
        if self.shape == "box":
            h = 0.5 * np.asarray(self.size, float)
            return np.asarray(self.center) - h, np.asarray(self.center) + h
        if self.shape == "sphere":
            return np.asarray(self.center) - self.radius, np.asarray(self.center) + self.radius
        from sphkit.meshes import bounds

        lo, hi = bounds(self.mesh, 3)
        return np.asarray(lo, float), np.asarray(hi, float)

    def solid_points(self, dx):
        """The lattice points (spacing dx, from the scene's lattice origin 0) inside the solid."""
        lo, hi = self._bounds()
        axes = [np.arange(np.floor(lo[a] / dx), np.ceil(hi[a] / dx) + 1) * dx + 0.5 * dx for a in range(3)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        return g[self._inside(g)]

    def contains(self, pts, dx=0.0):
        return self._inside(pts)

    def make_particles(self, dx, layers):
        self._dx = float(dx)
        pts = self.solid_points(dx)
        return pts[self._depth(pts) < layers * dx]

    def g_point(self, dx):
        return np.asarray(self.cog, float) if self.cog is not None else self.solid_points(dx).mean(axis=0)

    def inertia_body(self, dx):
        if self.inertia is not None:
            return np.diag(np.asarray(self.inertia, float))
        return inertia_of(self.solid_points(dx), self.mass)

    # ---- state ----------------------------------------------------------
    def make(self, ctx):
        return [reaction_contribution(self.name)]

    def setup(self, gravity, positions, first_id=0):
        dx = self._dx if self._dx is not None else float(np.min(np.diff(np.unique(positions[:, 0]))))
        G = self.g_point(dx)
        Ib = self.inertia_body(dx)
        omega = np.asarray(self.omega, float)
        st = {"X": G.reshape(1, 3).copy(), "V": np.array([self.velocity], float), "A": np.zeros((1, 3)),
              "q": np.array([[1.0, 0.0, 0.0, 0.0]]), "qd": np.zeros((1, 4)),
              "L": (Ib @ omega).reshape(1, 3), "T": np.zeros((1, 3)), "om": omega.copy(), "al": np.zeros(3),
              "F": np.zeros(3), "g": np.asarray(gravity, float), "Ib": Ib, "Ib_inv": np.linalg.inv(Ib),
              "mask": np.array([0 if self.fixed else 1], np.uint8), "r0": positions - G, "first_id": int(first_id)}
        self._state = st
        self.set_loads(np.zeros(3), np.zeros(3))

    def fields(self):
        s = self._state
        m = s["mask"]
        return [StateField("body_X", s["X"], s["V"], m, drift=True), StateField("body_V", s["V"], s["A"], m),
                StateField("body_q", s["q"], s["qd"], m, drift=True), StateField("body_L", s["L"], s["T"], m)]

    def _rates(self):
        s = self._state
        q = s["q"][0]
        q /= np.sqrt(q @ q)  # in place: the integrator's value
        if "angular" not in _cache:
            _cache["angular"] = jit(_angular_impl)
        _cache["angular"](q, s["L"][0], s["Ib_inv"], s["T"][0], s["om"], s["al"], s["qd"][0])

    def update_particles(self, d, body_id):
        s = self._state
        self._rates()
        _placer()(d.pos, d.vel, d.bacc, d.body, d.ids, body_id, s["first_id"], s["r0"], rotation(s["q"][0]),
                  s["X"][0], s["V"][0], s["A"][0], s["om"], s["al"])

    def set_loads(self, force, torque):
        s = self._state
        s["F"] = np.asarray(force, float).copy()
        if self.fixed:
            s["A"][0] = 0.0
            s["T"][0] = 0.0
        else:
            s["A"][0] = s["F"] / self.mass + s["g"]  # Eq. 18 (corrected) in 3D
            s["T"][0] = np.asarray(torque, float)
        self._rates()

    # ---- what it records --------------------------------------------------
    def kinetic_energy(self):
        """(translational, rotational) kinetic energy [J]."""
        s = self._state
        return 0.5 * self.mass * float(s["V"][0] @ s["V"][0]), 0.5 * float(s["om"] @ s["L"][0])

    def record(self):
        s = self._state
        X, V, q, L = s["X"][0], s["V"][0], s["q"][0], s["L"][0]
        return {"x": X[0], "y": X[1], "z": X[2], "vx": V[0], "vy": V[1], "vz": V[2], "qw": q[0], "qx": q[1],
                "qy": q[2], "qz": q[3], "Lx": L[0], "Ly": L[1], "Lz": L[2], "Fx": s["F"][0], "Fy": s["F"][1],
                "Fz": s["F"][2], "Tx": s["T"][0, 0], "Ty": s["T"][0, 1], "Tz": s["T"][0, 2]}

    def centre(self):
        return self._state["X"][0].copy()

    def body_omega(self):
        """The angular velocity in the body's frame (its axes at t = 0)."""
        return rotation(self._state["q"][0]).T @ self._state["om"]

    def save_state(self):
        s = self._state
        return {k: np.asarray(s[k]).tolist() for k in ("X", "V", "A", "q", "L", "T", "F")}

    def load_state(self, state):
        s = self._state
        for k in ("X", "V", "A", "q", "L", "T"):
            s[k][...] = np.asarray(state[k])
        s["F"] = np.asarray(state["F"], float)
        self._rates()
