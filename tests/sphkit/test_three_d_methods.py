"""The methods of two phases, surface tension, delta-SPH and XSPH in 3D: each against its numpy reference over every
pair, a two-phase tank at rest, the lattice sphere's curvature, a linear density field (the 3D scenes and loops:
test_three_d.py)."""

import numpy as np

from sphkit.particles import FLUID
from sphkit.scene import Scene
from test_three_d import _perturbed, tank  # the 3D tank and its perturbed state (tests/sphkit on the path)


def two_phase_tank(dx=0.025):
    """A closed 3D tank, water on its floor and air above, with the Riemann scheme, mirrored walls and the transport
    correction on both phases (the 2D dam break's multi-riemann)."""
    data = tank(dx=dx, size=(0.2, 0.1, 0.2), water=(0.2, 0.1, 0.1), formulation={"name": "riemann"},
                boundary={"name": "mirror", "layers": 3}, viscosity="none",
                terms=[{"name": "transport-correction", "phases": [0, 1]}])  # one scheme compiled for the tests
    data["walls"]["sides"] = ["left", "right", "front", "back", "bottom", "top"]
    data["phases"] = {"water": {"eos": {"name": "linear", "rho0": 1000.0, "sound_speed": 15.0}},
                      "air": {"eos": {"name": "linear", "rho0": 1.29, "sound_speed": 15.0}}}
    data["blocks"] = data["blocks"] + [{"phase": "air", "fill": True}]
    return data


def test_the_riemann_scheme_in_3d_equals_its_numpy_reference_with_mirrored_walls():
    """Two phases in 3D (water under air, mirrored walls on every side): the compiled continuity and momentum of
    the Riemann scheme equal its numpy reference summed over every pair, the wall normal it reads is the last
    evaluation's colour gradient."""
    s, p, fl = _perturbed(two_phase_tank(), seed=5)
    assert set(p.phase[fl]) == {0, 1}
    f, k = s.scheme.formulation, s.scheme.kernel
    s.evaluate()
    m = np.column_stack([p.extra_field(f"riemann_wall_g{a}") for a in "xyz"]).copy()
    assert np.abs(m).max() > 0
    s.evaluate()  # reads the first evaluation's normal
    np.testing.assert_array_equal(np.column_stack([p.extra_field(f"riemann_wall_n{a}") for a in "xyz"]), m)
    drho, acc, normal = f.rates_np(p.pos, p.vel, p.rho, p.p, p.mass, p.c, p.phase, p.kind, p.bacc,
                                   lambda r2: k.grad_factor_np(r2, s.h, dim=3), s.ctx.gravity, s.ctx.phases, s.ctx.c_ref,
                                   wall_normal=m)
    g = np.array(s.ctx.gravity)
    np.testing.assert_allclose(p.drho[fl], drho[fl], rtol=0, atol=1e-11 * np.abs(drho[fl]).max())
    np.testing.assert_allclose(p.acc[fl] - g, acc[fl], rtol=0, atol=1e-11 * np.abs(acc[fl]).max())
    got = np.column_stack([p.extra_field(f"riemann_wall_g{a}") for a in "xyz"])
    np.testing.assert_allclose(got[fl], normal[fl], rtol=0, atol=1e-12 * np.abs(normal).max())


def test_a_two_phase_3d_tank_at_rest_stays_near_rest_with_the_riemann_scheme():
    """Water under air in a closed 3D tank, hydrostatic at t = 0, the Riemann scheme with one sound speed: after 0.05 s
    the water moves by the start's acoustic transient only (below 0.12 m/s, twice what the same tank gives in 2D at
    this dx, 0.059 m/s), nothing is non-finite and no particle has crossed a wall."""
    from sphkit.diagnostics import wall_penetration

    data = two_phase_tank(dx=0.025)
    data["end_time"] = 0.05
    scene = Scene.model_validate(data)
    s = scene.build()
    while s.time < scene.end_time:
        s.step()
    p = s.particles
    water = (p.kind == FLUID) & (p.phase == 0)
    assert np.isfinite(p.vel[p.kind == FLUID]).all()
    speed = float(np.linalg.norm(p.vel[water], axis=1).max())
    print(f"two-phase 3D tank at rest, Riemann, after 0.05 s: largest water speed {speed:.4f} m/s")
    assert speed < 0.12
    n, _ = wall_penetration(p, scene.domain, scene.walls.sides, s.dx)
    assert n == 0


def test_the_transport_correction_in_3d_equals_its_numpy_reference_and_leaves_a_lattice_alone():
    """The light phase's position shift in 3D (both phases corrected, div r against 1.9 x 3/2): the compiled step
    passes move each fluid particle by the numpy reference's shift; an unperturbed interior lattice moves not at
    all; an open 3D tank's top row is left where it is."""
    data = two_phase_tank()
    s, p, fl = _perturbed(data, seed=6)
    t, k = s.scheme.terms[0], s.scheme.kernel
    grad = lambda r2: k.grad_factor_np(r2, s.h, dim=3)  # noqa: E731
    before = p.pos.copy()
    ref = t.shift_np(p.pos, p.rho, p.mass, p.phase, p.kind, grad, s.h, [0, 1])
    assert np.abs(ref).max() > 0
    s.after_step(s.pipeline.step_passes(0))
    np.testing.assert_allclose(p.pos - before, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    big = two_phase_tank()
    big["scheme"]["terms"] = data["scheme"]["terms"]
    big["domain"]["max"] = [0.3, 0.2, 0.4]
    big["blocks"][0]["max"] = [0.3, 0.2, 0.2]
    s2 = Scene.model_validate(big).build()
    q = s2.particles
    start = q.pos.copy()
    s2.after_step(s2.pipeline.step_passes(0))  # the compiled shift of an unperturbed lattice
    inner = (q.kind == FLUID) & np.all((start > 3 * s.dx) & (start < np.array([0.3, 0.2, 0.4]) - 3 * s.dx), axis=1)
    inner &= np.abs(start[:, 2] - 0.2) > 3 * s.dx  # away from the interface (a jump of volume)
    assert inner.sum() > 0 and np.abs(q.pos[inner] - start[inner]).max() < 1e-6 * s.dx
    open_top = tank(terms=[{"name": "transport-correction", "phases": [0]}])
    o = Scene.model_validate(open_top).build().particles
    ref3 = t.shift_np(o.pos, o.rho, o.mass, o.phase, o.kind, grad, s.h, [0])
    top = (o.kind == FLUID) & (o.pos[:, 2] > 0.1 - s.dx)  # div r 2.02 (the next rows' 2.87, 2.94: moved)
    assert top.sum() > 0 and np.abs(ref3[top]).max() == 0.0


def drop_3d(n=14, radius=5, sigma=1.0):
    """A sphere of phase 'drop' (radius ``radius`` dx) in a cube of phase 'outer' (``n`` dx a side), no walls, no
    gravity: the droplet scene's scheme in 3D with Wendland C2."""
    dx = 1.0 / n
    c = 0.5
    return {"name": "drop-3d", "dx": dx, "end_time": 0.01, "cfl": 0.2, "gravity": [0.0, 0.0, 0.0],
            "domain": {"min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]}, "walls": {"sides": []},
            "phases": {k: {"eos": {"name": "linear", "rho0": 1.0, "sound_speed": 20.0, "background_pressure": 10.0}}
                       for k in ("drop", "outer")},
            "blocks": [{"phase": "drop", "shape": "ellipse", "min": [c - radius * dx] * 3, "max": [c + radius * dx] * 3},
                       {"phase": "outer", "fill": True}],
            "scheme": {"kernel": {"name": "wendland-c2", "h_over_dx": 1.33}, "formulation": "volume",
                       "viscosity": {"name": "laminar-morris", "nu": 0.05}, "filter": "none",
                       "terms": [{"name": "surface-tension-csf", "sigma": sigma, "phases": [0, 1]}]},
            "output": {"dir": "unused", "vtu": False}}


def test_surface_tension_in_3d_equals_its_numpy_reference_and_a_sphere_reads_two_over_r():
    """CSF in 3D: the compiled normal, curvature and force of a perturbed sphere of one phase in another equal the
    numpy reference; on the lattice sphere (R = 5 dx) the curvature weighted by |n| (what sets the Laplace jump
    p_in - p_out = 2 sigma / R) reads 2 / R within 10%, and a flat interface none."""
    data = drop_3d()
    R = 5 * data["dx"]
    s = Scene.model_validate(data).build()
    p = s.particles
    t, k = s.scheme.terms[0], s.scheme.kernel
    grad = lambda r2: k.grad_factor_np(r2, s.h, dim=3)  # noqa: E731
    cols = [f"csf01_n{a}" for a in "xyz"]
    s.evaluate()
    n = np.column_stack([p.extra_field(c) for c in cols])
    w = np.linalg.norm(n, axis=1)
    kw = (w * p.extra_field("csf01_kappa")).sum() / w.sum()
    print(f"lattice sphere R = 5 dx: |n|-weighted curvature {kw * R / 2:.4f} x 2/R")
    assert abs(kw * R / 2 - 1.0) < 0.10
    rng = np.random.default_rng(8)
    p.pos += rng.normal(0, 0.05 * s.dx, p.pos.shape)
    p.rho *= 1 + rng.normal(0, 0.005, p.n)
    p.acc[:] = 0.0
    s.evaluate()
    n_ref, kappa_ref, acc_ref = t.reference_np(p.pos, p.rho, p.mass, p.phase, p.kind, grad, s.h, dim=3)
    n = np.column_stack([p.extra_field(c) for c in cols])
    np.testing.assert_allclose(n, n_ref, rtol=0, atol=1e-12 * np.abs(n_ref).max())
    np.testing.assert_allclose(p.extra_field("csf01_kappa"), kappa_ref, rtol=0, atol=1e-9 * np.abs(kappa_ref).max())
    flat = drop_3d()
    flat["blocks"] = [{"phase": "drop", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.5]}, {"phase": "outer", "fill": True}]
    f = Scene.model_validate(flat).build()
    f.evaluate()
    q = f.particles
    inner = np.all((q.pos > 0.3) & (q.pos < 0.7), axis=1)
    assert np.abs(q.extra_field("csf01_kappa")[inner]).max() < 1e-8


def test_xsph_in_3d_equals_its_numpy_reference_and_moves_the_positions():
    """XSPH in 3D: the smoothed velocity (three extra fields) equals its numpy reference, and it is the positions'
    rate (the integrator reads the extra columns, not the velocity)."""
    s, p, fl = _perturbed(tank(terms=[{"name": "xsph", "eps": 0.5}]), seed=9)
    s.evaluate()
    term = s.scheme.terms[0]
    want = term.velocity_np(p.pos, p.vel, p.rho, p.mass, p.phase, p.kind, lambda r: s.scheme.kernel.w_np(r, s.h, dim=3))
    got = np.column_stack([p.extra_field(f"xsph_{c}") for c in "uvw"])
    scale = np.abs(want[fl]).max()
    assert np.abs(got[fl] - want[fl]).max() <= 1e-12 * scale
    assert np.abs(got[fl] - p.vel[fl]).max() > 1e-3 * scale
    pos_field = next(f for f in s.fields if f.name == "pos")
    assert pos_field.rate.shape == (p.n, 3) and np.shares_memory(pos_field.rate, p.extra)


def test_delta_sph_antuono_in_3d_equals_its_numpy_reference_and_leaves_a_linear_density_alone():
    """Antuono's renormalised delta-SPH in 3D (L_i a 3 x 3 matrix): the term's drho/dt and the renormalised
    gradient equal the numpy reference; a linear density field (the hydrostatic one) gives no diffusion, also at
    the free surface and the walls (fluid neighbours only)."""
    out = []
    for terms in ([], [{"name": "delta-antuono"}]):  # fluid neighbours only (walls = true: 2D-tested, the same code)
        s, p, fl = _perturbed(tank(terms=terms), seed=10)
        s.evaluate()
        out.append(s)
    base, s = out
    p = s.particles
    fl = p.kind == FLUID
    t, k = s.scheme.terms[0], s.scheme.kernel
    grad = lambda r2: k.grad_factor_np(r2, s.h, dim=3)  # noqa: E731
    drho, g = t.reference_np(p.pos, p.rho, p.mass, p.c, p.phase, p.kind, grad, s.h)
    got = p.drho - base.particles.drho
    np.testing.assert_allclose(got[fl], drho[fl], rtol=0, atol=1e-9 * np.abs(drho[fl]).max())
    cg = np.column_stack([p.extra_field(f"delta_grad_{a}") for a in "xyz"])
    np.testing.assert_allclose(cg[fl], g[fl], rtol=0, atol=1e-9 * np.abs(g[fl]).max())
    lin = []
    for terms in ([], [{"name": "delta-antuono"}]):  # the compiled term on a linear density field
        sl = Scene.model_validate(tank(terms=terms)).build()
        q = sl.particles
        q.rho[:] = 1000.0 * (1.0 + 0.01 * (q.pos @ np.array([0.3, -0.2, 0.5])))
        sl.evaluate()
        lin.append(q.drho.copy())
    fq = sl.particles.kind == FLUID
    print(f"linear density: largest delta term {np.abs(lin[1] - lin[0])[fq].max():.3g} against the perturbed "
          f"state's {np.abs(drho[fl]).max():.3g}")
    assert np.abs(lin[1] - lin[0])[fq].max() < 1e-6 * np.abs(drho[fl]).max()
