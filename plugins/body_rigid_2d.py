"""A rigid 2D body of dummy particles (3 degrees of freedom: x, z, theta), Cao et al. section 2.2.

Body particles are a few layers thick inside the outline and act on the fluid as dummy wall
particles (Eq. 14 with the body's acceleration, Eq. 16 corrected as in docs/methods.md):
    a_b = A_G + alpha x r_Gb - omega^2 r_Gb,   r_Gb = x_b - x_G
The fluid force is the exact reaction of the pair forces its particles exert on the fluid
(Eq. 18 corrected): F = sum_b f_b, T = sum_b (x_b - x_G) x f_b; M dV/dt = F + M g, I domega/dt = T.
Mass and inertia are per unit length (2D).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from sphkit.fields import Field as StateField
from sphkit.interfaces import Body
from sphkit.jit import jit
from sphkit.meshes import distance_to_outline

from .pair_terms import reaction_contribution


Vec2 = tuple[float, float]


def _polygon_inside(pts, poly):
    from matplotlib.path import Path

    return Path(poly).contains_points(pts)


def outline_lattice(poly, dx):
    """Lattice points (spacing dx, from the outline's lower-left corner) inside ``poly``: a body's own lattice."""
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    nx = int(np.ceil((hi[0] - lo[0]) / dx)) + 1
    nz = int(np.ceil((hi[1] - lo[1]) / dx)) + 1
    X, Z = np.meshgrid(lo[0] + dx * (np.arange(nx) + 0.5), lo[1] + dx * (np.arange(nz) + 0.5))
    pts = np.column_stack([X.ravel(), Z.ravel()])
    return pts[_polygon_inside(pts, poly)]


def shell_particles(poly, dx, layers):
    """The points of :func:`outline_lattice` less than ``layers`` dx from the outline: a shell ``layers``
    particles thick."""
    pts = outline_lattice(poly, dx)
    return pts[distance_to_outline(pts, poly) < layers * dx]


def in_rectangles(pts, rects):
    """True for points inside any of the rectangles ((xmin, zmin), (xmax, zmax)), edges included."""
    cut = np.zeros(len(pts), bool)
    for (a, b) in rects:
        cut |= (pts[:, 0] >= a[0]) & (pts[:, 0] <= b[0]) & (pts[:, 1] >= a[1]) & (pts[:, 1] <= b[1])
    return cut




class RigidMotion2D(Body):
    """The rigid motion in the plane (x, z, theta) of a body of dummy particles; a subclass gives the
    outline (:meth:`outline`, :meth:`make_particles`, :meth:`contains`). Not registered itself."""

    dims = (2,)  # the motion of a plane body (x, z, theta)

    mass: float = Field(1.0, gt=0, description="mass per unit length [kg/m]")
    inertia: float = Field(0.083, gt=0, description="moment of inertia about G per unit length [kg m^2/m]")
    cog: Vec2 | None = Field(None, description="centre of gravity G [m] (default: the shape's centre)")
    velocity: Vec2 = Field((0.0, 0.0), description="initial velocity of G [m/s]")
    omega: float = Field(0.0, description="initial angular velocity [rad/s]")
    fixed: bool = Field(False, description="held still (a fixed obstacle)")

    _X = PrivateAttr()
    _state = PrivateAttr()

    def g_point(self):
        if self.cog is not None:
            return np.asarray(self.cog, float)
        return self.outline().mean(axis=0)

    def to_initial_frame(self, pts):
        """Points of the plane now, expressed where they were in the body's pose at t = 0 (the inverse rigid
        motion): the frame in which the outline, the interior and the openings are given."""
        s = self._state
        G0 = s["X0"]
        th = s["th"][0, 0]
        c, sn = np.cos(th), np.sin(th)
        r = np.asarray(pts, float) - s["X"][0]
        return np.column_stack([c * r[:, 0] + sn * r[:, 1], -sn * r[:, 0] + c * r[:, 1]]) + G0

    def from_initial_frame(self, pts):
        """The inverse of :meth:`to_initial_frame`: where points given in the pose at t = 0 are now."""
        s = self._state
        th = s["th"][0, 0]
        c, sn = np.cos(th), np.sin(th)
        r = np.asarray(pts, float) - s["X0"]
        return np.column_stack([c * r[:, 0] - sn * r[:, 1], sn * r[:, 0] + c * r[:, 1]]) + s["X"][0]

    def rotate(self, vecs):
        """Directions given in the pose at t = 0 (rows), turned with the body to now."""
        th = self._state["th"][0, 0]
        c, sn = np.cos(th), np.sin(th)
        v = np.asarray(vecs, float).reshape(-1, 2)
        return np.column_stack([c * v[:, 0] - sn * v[:, 1], sn * v[:, 0] + c * v[:, 1]])


    # ---- state ---------------------------------------------------------
    def make(self, ctx):
        return [reaction_contribution(self.name)]

    def setup(self, gravity, positions, first_id=0):
        G = self.g_point()
        st = {
            "X": G.reshape(1, 2).copy(), "V": np.array([self.velocity], float), "A": np.zeros((1, 2)),
            "th": np.zeros((1, 1)), "om": np.array([[self.omega]], float), "al": np.zeros((1, 1)),
            "F": np.zeros(2), "T": 0.0, "g": np.asarray(gravity, float),
            "mask": np.array([0 if self.fixed else 1], np.uint8),
        }
        # body-frame offsets of the particles, ordered by particle id (stable through re-sorting)
        st["X0"] = G.copy()
        st["r0"] = positions - G
        st["first_id"] = int(first_id)
        self._state = st
        self.set_loads(np.zeros(2), 0.0)

    def fields(self):
        s = self._state
        m = s["mask"]
        return [StateField("body_X", s["X"], s["V"], m, drift=True), StateField("body_V", s["V"], s["A"], m),
                StateField("body_th", s["th"], s["om"], m, drift=True), StateField("body_om", s["om"], s["al"], m)]

    def update_particles(self, d, body_id):
        s = self._state
        _placer()(d.pos, d.vel, d.bacc, d.body, d.ids, body_id, s["first_id"], s["r0"], s["X"][0, 0], s["X"][0, 1],
               s["V"][0, 0], s["V"][0, 1], s["A"][0, 0], s["A"][0, 1], s["th"][0, 0], s["om"][0, 0], s["al"][0, 0])

    def set_loads(self, force, torque):
        s = self._state
        s["F"] = np.asarray(force, float).copy()
        s["T"] = float(torque)
        if self.fixed:
            s["A"][0] = 0.0
            s["al"][0, 0] = 0.0
        else:
            s["A"][0] = s["F"] / self.mass + s["g"]  # Eq. 18 (corrected)
            s["al"][0, 0] = s["T"] / self.inertia

    def centre(self):
        return self._state["X"][0].copy()

    def record(self):
        s = self._state
        return {"x": s["X"][0, 0], "z": s["X"][0, 1], "vx": s["V"][0, 0], "vz": s["V"][0, 1],
                "theta": s["th"][0, 0], "omega": s["om"][0, 0], "Fx": s["F"][0], "Fz": s["F"][1], "T": s["T"]}

    def save_state(self):
        s = self._state
        return {k: np.asarray(s[k]).tolist() for k in ("X", "V", "A", "th", "om", "al", "F", "T")}

    def load_state(self, state):
        s = self._state
        for k in ("X", "V", "A", "th", "om", "al"):
            s[k][...] = np.asarray(state[k])
        s["F"] = np.asarray(state["F"], float)
        s["T"] = float(state["T"])


class RigidBody2D(RigidMotion2D):
    """A rigid body: a rectangle or a polygon, free (or fixed), with openings cut from it."""

    name = "rigid-2d"
    reference = "Cao et al. section 2.2, Eqs 14-18 (corrected, docs/methods.md)"
    shape: Literal["rectangle", "polygon", "mesh"] = Field(
        "rectangle", description="outline: a rectangle, a polygon, or the section of a closed triangle mesh")
    center: Vec2 = Field((0.0, 0.0), description="rectangle centre [m]")
    width: float = Field(1.0, gt=0, description="rectangle width [m]")
    height: float = Field(0.5, gt=0, description="rectangle height [m]")
    vertices: list[Vec2] | None = Field(None, description="polygon vertices, counter-clockwise [m]")
    mesh: str | None = Field(None, description="shape = 'mesh': a closed triangle surface (STL, OBJ, PLY, VTP, VTK) "
                                               "in metres, relative to the working directory; the outline is its "
                                               "section by the plane y = `section` (one loop)")
    section: float = Field(0.0, description="shape = 'mesh': the y [m] of the cutting plane")
    openings: list[tuple[Vec2, Vec2]] = Field(default_factory=list, description="rectangles (min, max) whose "
                                                                                   "particles are removed [m]")

    @model_validator(mode="after")
    def _check(self):
        if self.shape == "polygon" and (not self.vertices or len(self.vertices) < 3):
            raise ValueError("a polygon body needs at least 3 vertices")
        if (self.mesh is not None) != (self.shape == "mesh"):
            raise ValueError("mesh: given exactly when shape = 'mesh' (the file of a closed surface)")
        if self.shape == "mesh":
            self.outline()  # a file that is missing, open or cut into several loops is refused now, by name
        return self

    def outline(self) -> np.ndarray:
        if self.shape == "polygon":
            return np.asarray(self.vertices, float)
        if self.shape == "mesh":
            from sphkit.meshes import section_polygon

            return section_polygon(self.mesh, self.section)
        cx, cz = self.center
        w, h = self.width / 2, self.height / 2
        return np.array([[cx - w, cz - h], [cx + w, cz - h], [cx + w, cz + h], [cx - w, cz + h]])

    def contains(self, pts, dx=0.0):
        return _polygon_inside(pts, self.outline())

    def make_particles(self, dx, layers):
        pts = shell_particles(self.outline(), dx, layers)
        return pts[~in_rectangles(pts, self.openings)]


_cache = {}


def _placer():
    if "place" not in _cache:
        _cache["place"] = jit(_place)
    return _cache["place"]


def _place(pos, vel, bacc, body, ids, bid, first_id, r0, X, Z, VX, VZ, AX, AZ, th, om, al):
    c, s = np.cos(th), np.sin(th)
    for i in range(pos.shape[0]):
        if body[i] != bid:
            continue
        k = ids[i] - first_id
        rx = c * r0[k, 0] - s * r0[k, 1]
        rz = s * r0[k, 0] + c * r0[k, 1]
        pos[i, 0] = X + rx
        pos[i, 1] = Z + rz
        vel[i, 0] = VX - om * rz
        vel[i, 1] = VZ + om * rx
        bacc[i, 0] = AX - al * rz - om * om * rx  # Eq. 16 with the translation (docs/methods.md)
        bacc[i, 1] = AZ + al * rx - om * om * rz
