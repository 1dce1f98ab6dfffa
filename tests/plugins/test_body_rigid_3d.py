"""Rigid bodies in 3D: a torque-free body spinning near its intermediate axis keeps L exactly and its energy to
1e-10 over 10 turns, and flips as Euler's equations say it must; free fall; a uniform pressure gives no net force
or torque; the hydrostatic load on a box held at the surface is Archimedes'; the particles follow the rigid
motion; a 2D body in a 3D scene (and a 3D body in a 2D one) is refused by name."""

import numpy as np
import pytest

from sphkit.plugins import get_registry
from sphkit.scene import Scene
from sphkit_plugins.body_rigid_3d import RigidBody3D, inertia_of, quat_mul, rotation


def _free(body, gravity=(0.0, 0.0, 0.0)):
    body._dx = 0.05
    body.setup(gravity, np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]) + np.asarray(body.center), 0)
    integ = get_registry().create("integrator", "predictor-corrector")
    fields = body.fields()

    def evaluate():
        body.set_loads(np.zeros(3), np.zeros(3))

    return integ, fields, evaluate


def test_a_torque_free_body_keeps_its_energy_and_momentum_and_flips_about_its_intermediate_axis():
    """Principal moments (1, 2, 3) kg m^2, spin 2 pi rad/s about the intermediate axis with a 1% wobble: 10 turns
    at dt = 5e-5 s (omega dt = 3.1e-4). L (world frame) is exact; the energy, 1/2 omega . L, moves by the
    integrator's error (third order in dt per turn: 6.4e-7 at omega dt = 0.01, 8.0e-8 at 0.005)."""
    b = RigidBody3D(shape="box", size=(0.3, 0.2, 0.1), mass=2.0, inertia=(1.0, 2.0, 3.0),
                    omega=(0.02 * np.pi, 2 * np.pi, 0.02 * np.pi))
    integ, fields, evaluate = _free(b)
    L0, E0 = b._state["L"][0].copy(), b.kinetic_energy()[1]
    dt, steps = 5e-5, 200_000
    signs = []
    for k in range(steps):
        integ.step(fields, evaluate, dt)
        if k % 200 == 0:
            signs.append(np.sign(b.body_omega()[1]))
    evaluate()
    dE = abs(b.kinetic_energy()[1] / E0 - 1.0)
    flips = int(np.count_nonzero(np.diff(signs)))
    print(f"10 turns, {steps} steps: |dE/E| {dE:.2e}, |dL| {np.abs(b._state['L'][0] - L0).max():.1e}, "
          f"|q| - 1 {abs(np.linalg.norm(b._state['q'][0]) - 1):.1e}, flips of the body-frame omega_y {flips}")
    assert np.array_equal(b._state["L"][0], L0)
    assert dE < 1e-10
    assert flips >= 2  # the intermediate axis is unstable: the body turns over, and back


def test_free_fall_is_exact_for_the_second_order_integrator():
    b = RigidBody3D(shape="sphere", center=(0.0, 0.0, 1.0), radius=0.1, mass=1.0, velocity=(0.5, 0.0, 0.0))
    integ, fields, evaluate = _free(b, gravity=(0.0, 0.0, -9.81))
    x0 = b.centre()
    dt, n = 1e-3, 500
    for _ in range(n):
        integ.step(fields, evaluate, dt)
    t = n * dt
    want = x0 + np.array([0.5 * t, 0.0, -0.5 * 9.81 * t * t])
    np.testing.assert_allclose(b.centre(), want, rtol=0, atol=1e-12)


def test_the_inertia_tensor_of_a_box_from_its_lattice_points():
    b = RigidBody3D(shape="box", size=(0.4, 0.2, 0.1), mass=8.0)
    ib = b.inertia_body(0.01)
    # a lattice of 40 x 20 x 10 points: the variance along an edge of n points is L^2 / 12 (1 - 1 / n^2)
    var = [L * L / 12 * (1 - 1 / n ** 2) for L, n in ((0.4, 40), (0.2, 20), (0.1, 10))]
    want = 8.0 * np.array([var[1] + var[2], var[0] + var[2], var[0] + var[1]])
    np.testing.assert_allclose(np.diag(ib), want, rtol=1e-12)
    assert np.abs(ib - np.diag(np.diag(ib))).max() < 1e-12
    pts = np.random.default_rng(0).normal(size=(50, 3))
    R = rotation(np.array([np.cos(0.3), 0.0, np.sin(0.3), 0.0]))
    np.testing.assert_allclose(inertia_of(pts @ R.T, 1.0), R @ inertia_of(pts, 1.0) @ R.T, atol=1e-12)


def test_quaternions_compose_as_rotations():
    rng = np.random.default_rng(1)
    a, b = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
    np.testing.assert_allclose(rotation(quat_mul(a, b)), rotation(a) @ rotation(b), atol=1e-14)
    np.testing.assert_allclose(rotation(a) @ rotation(a).T, np.eye(3), atol=1e-14)


def _tank(bodies, gravity=None, water_top=0.3, p0=0.0, **scheme):
    data = {"name": "body-3d", "dx": 0.025, "end_time": 0.01, "cfl": 0.2,
            "domain": {"min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.4]},
            "walls": {"sides": ["left", "right", "front", "back", "bottom"]},
            "phases": {"water": {"eos": {"name": "tait", "rho0": 1000.0, "gamma": 7.0, "sound_speed": 20.0,
                                         "background_pressure": p0}}},
            "blocks": [{"phase": "water", "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, water_top]}],
            "scheme": {"kernel": "wendland-c2", "filter": "none", **scheme},
            "bodies": bodies, "output": {"dir": "unused", "vtu": False}}
    if gravity is not None:
        data["gravity"] = gravity
    return Scene.model_validate(data)


def test_a_uniform_pressure_gives_no_net_force_or_torque():
    """A box held inside water at a uniform 5 kPa, no gravity: the force on it is below 1% of p times one face's
    area, the torque below 1% of that times the box's size."""
    scene = _tank([{"name": "rigid-3d", "shape": "box", "center": [0.2, 0.2, 0.15], "size": [0.1, 0.15, 0.1],
                    "fixed": True}], gravity=[0.0, 0.0, 0.0], p0=5000.0)
    s = scene.build()
    b = s.bodies[0]
    rec = b.record()
    F = np.array([rec["Fx"], rec["Fy"], rec["Fz"]])
    face = 5000.0 * 0.1 * 0.1
    T = s._loads[0, 3:6]
    print(f"uniform 5 kPa: |F| {np.linalg.norm(F):.3g} N against p A = {face:.3g} N; |T| {np.linalg.norm(T):.3g} N m")
    assert np.linalg.norm(F) < 0.01 * face
    assert np.linalg.norm(T) < 0.01 * face * 0.1


def test_the_hydrostatic_load_on_a_box_held_below_the_surface_is_archimedes():
    """A box 0.1 x 0.15 x 0.1 m held 0.1 m below the surface of water at rest: the fluid's vertical force at
    t = 0 equals rho g V within 5% (dx = 0.025 m: four particles across the box's height)."""
    scene = _tank([{"name": "rigid-3d", "shape": "box", "center": [0.2, 0.2, 0.15], "size": [0.1, 0.15, 0.1],
                    "fixed": True}])
    s = scene.build()
    Fz = s.bodies[0].record()["Fz"]
    want = 1000.0 * 9.81 * 0.1 * 0.15 * 0.1
    print(f"buoyancy at t = 0: {Fz:.2f} N against rho g V = {want:.2f} N ({Fz / want - 1:+.2%})")
    assert abs(Fz / want - 1.0) < 0.05


def test_the_particles_follow_the_rigid_motion():
    scene = _tank([{"name": "rigid-3d", "shape": "sphere", "center": [0.2, 0.2, 0.35], "radius": 0.04,
                    "omega": [0.0, 0.0, 3.0], "velocity": [0.1, 0.0, 0.0]}], water_top=0.2)
    s = scene.build()
    b = s.bodies[0]
    p = s.particles
    mine = p.body == 0
    r = p.pos[mine] - b.centre()
    v_want = np.array([0.1, 0.0, 0.0]) + np.cross(b._state["om"], r)
    np.testing.assert_allclose(p.vel[mine], v_want, atol=1e-12)
    for _ in range(20):
        s.step()
    mine = p.body == 0  # (the particles are re-sorted by cell as the run goes)
    r = p.pos[mine] - b.centre()
    k = p.ids[mine] - b._state["first_id"]
    R = rotation(b._state["q"][0])
    np.testing.assert_allclose(r, b._state["r0"][k] @ R.T, atol=1e-12)  # x = G + R r0
    assert b.centre()[0] > 0.2 and abs(np.linalg.norm(b._state["q"][0]) - 1.0) < 1e-14


def test_bodies_of_the_other_dimension_are_refused_by_name():
    with pytest.raises(ValueError, match=r"bodies\[0\]: 'rigid-2d' is a body of 2D scenes"):
        _tank([{"name": "rigid-2d", "center": [0.2, 0.2], "width": 0.1, "height": 0.1}])


def test_the_compiled_angular_rates_equal_the_numpy_reference():
    from sphkit.jit import jit
    from sphkit_plugins.body_rigid_3d import _angular_impl, angular_rates

    rng = np.random.default_rng(4)
    f = jit(_angular_impl)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        L, T = rng.normal(size=3), rng.normal(size=3)
        inv = np.linalg.inv(np.diag(rng.uniform(0.5, 3.0, 3)))
        om, al, qd = np.empty(3), np.empty(3), np.empty(4)
        f(q, L, inv, T, om, al, qd)
        want = angular_rates(q, L, inv, T)
        for got, w in zip((om, al, qd), want):
            np.testing.assert_allclose(got, w, rtol=1e-12, atol=1e-14)


def test_a_body_from_a_sphere_mesh_is_the_sphere_body(tmp_path):
    """rigid-3d of shape 'mesh' (a closed sphere surface) makes the shell the analytic sphere makes, except the
    lattice points within the facets' distance of the surface."""
    pv = pytest.importorskip("pyvista")
    c, r, dx = (0.2, 0.2, 0.2), 0.1, 0.02
    pv.Sphere(radius=r, center=c, theta_resolution=120, phi_resolution=120).save(str(tmp_path / "ball.stl"))
    a = RigidBody3D(shape="mesh", mesh=str(tmp_path / "ball.stl"), mass=1.0)
    b = RigidBody3D(shape="sphere", center=c, radius=r, mass=1.0)
    pa, pb = a.make_particles(dx, 3), b.make_particles(dx, 3)
    key = lambda p: set(map(tuple, np.round(p / dx - 0.5).astype(int)))
    ka, kb = key(pa), key(pb)
    assert len(kb) > 500
    odd = np.array(sorted(ka ^ kb), float) * dx + 0.5 * dx
    d = np.linalg.norm(odd - np.asarray(c), axis=1) if len(odd) else np.zeros(0)
    assert np.all((np.abs(d - r) < 3e-4) | (np.abs(d - (r - 3 * dx)) < 3e-4))  # on the surface or the shell's depth
    assert len(odd) < 0.05 * len(kb)
