"""Three dimensions: the scene's dimension from its domain, the 3D lattice and walls, the 3D pair loops against
numpy and against each other, methods of the plane refused by name, a tank at rest in 3D, a short 3D run with
its output."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphkit.particles import FLUID, WALL
from sphkit.scene import Scene, load_scene


def tank(dx=0.025, size=(0.2, 0.1, 0.15), water=(0.2, 0.1, 0.1), **scheme):
    """A closed-top 3D tank with a water block on its floor (a dict for Scene.model_validate)."""
    return {"name": "tank-3d", "dx": dx, "end_time": 0.05, "cfl": 0.2,
            "domain": {"min": [0.0, 0.0, 0.0], "max": list(size)},
            "walls": {"sides": ["left", "right", "front", "back", "bottom"]},
            "phases": {"water": {"eos": {"name": "tait", "rho0": 1000.0, "gamma": 7.0, "sound_speed": 15.0}}},
            "blocks": [{"phase": "water", "min": [0.0, 0.0, 0.0], "max": list(water)}],
            "scheme": {"kernel": "wendland-c2", "filter": "none", **scheme},
            "output": {"dir": "unused", "vtu": False}}


def test_the_domain_sets_the_dimension_and_every_vector_follows_it():
    s = Scene.model_validate(tank())
    assert s.dim == 3 and s.gravity == (0.0, 0.0, -9.81)
    p, _ = s.make_particles(3, s.make_eos())
    assert p.pos.shape[1] == 3 and p.sums.shape[1] == 4
    fl = p.kind == FLUID
    assert fl.sum() == 8 * 4 * 4  # 0.2 x 0.1 x 0.1 m at dx = 0.025
    # walls: the domain grown by 3 layers on five sides, minus the domain
    assert (p.kind == WALL).sum() == (8 + 6) * (4 + 6) * (6 + 3) - 8 * 4 * 6
    assert np.allclose(p.mass[fl], p.rho[fl] * 0.025 ** 3)
    with pytest.raises(ValueError, match=r"blocks\[0\].min.*2 coordinates, the domain 3"):
        Scene.model_validate({**tank(), "blocks": [{"phase": "water", "min": [0, 0], "max": [0.1, 0.1]}]})
    with pytest.raises(ValueError, match=r"gravity"):
        Scene.model_validate({**tank(), "gravity": [0.0, -9.81]})
    two_d = {**tank(), "domain": {"min": [0, 0], "max": [0.2, 0.15]},
             "blocks": [{"phase": "water", "min": [0, 0], "max": [0.2, 0.1]}]}
    with pytest.raises(ValueError, match=r"walls.sides.*front.*allowed in 2D"):
        Scene.model_validate(two_d)


@pytest.mark.parametrize("method", [{"scheme.terms": [{"name": "contact-spring-dashpot", "stiffness": 1e4}]}])
def test_a_method_of_the_plane_is_refused_in_3d_by_name(method):
    data = tank()
    for k, v in method.items():
        data["scheme"][k.split(".")[1]] = v
    with pytest.raises(ValueError, match=r"a 3D scene: '[a-z-]+' \(\w+\) work in 2D scenes only"):
        Scene.model_validate(data).build()


def _perturbed(data, seed=0):
    s = Scene.model_validate(data).build()
    rng = np.random.default_rng(seed)
    p = s.particles
    fl = p.kind == FLUID
    p.vel[fl] += 0.1 * rng.standard_normal((fl.sum(), 3))
    p.pos[fl] += 0.05 * s.dx * rng.standard_normal((fl.sum(), 3))
    p.rho[fl] *= 1.0 + 0.002 * rng.standard_normal(fl.sum())
    return s, p, fl


@pytest.mark.parametrize("viscosity", [{"name": "monaghan-artificial", "alpha": 0.1},
                                       {"name": "laminar-morris", "nu": 1e-3}])
def test_3d_rates_equal_the_numpy_terms_summed_over_all_pairs(viscosity):
    """drho/dt and a of every fluid particle from the compiled 3D rates pass (banded half stencil, both
    directions) equal the formulation's and viscosity's numpy references summed over every pair within the
    support (cKDTree), plus gravity, with the walls' pressure from the walls pass."""
    s, p, fl, = _perturbed(tank(viscosity=viscosity))
    s.evaluate()
    sch, h = s.scheme, s.h
    pairs = cKDTree(p.pos).query_pairs(s.ctx.radius, output_type="ndarray")
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    keep = fl[i]
    i, j = i[keep], j[keep]
    rv = p.pos[i] - p.pos[j]
    r = np.linalg.norm(rv, axis=1)
    gw = (sch.kernel.dwdr_np(r, h, dim=3) / r)[:, None] * rv
    dv = p.vel[i] - p.vel[j]
    drho = sch.formulation.continuity_np(p.rho[i], p.rho[j], p.mass[i], p.mass[j], dv, gw)
    acc = sch.formulation.momentum_np(p.p[i], p.p[j], p.rho[i], p.rho[j], p.mass[i], p.mass[j], gw)
    visc = sch.viscosity.accel_np(h, dv, rv, r * r, gw, p.rho[i], p.rho[j], p.c[i], p.c[j], p.mass[i], p.mass[j],
                                  **({"c_ref": s.ctx.c_ref} if viscosity["name"] == "monaghan-artificial" else {}))
    acc = acc + visc
    want_drho = np.bincount(i, drho, p.n)[fl]
    want_acc = np.stack([np.bincount(i, acc[:, a], p.n) for a in range(3)], axis=1)[fl] + np.array(s.gravity)
    np.testing.assert_allclose(p.drho[fl], want_drho, rtol=0, atol=1e-10 * np.abs(want_drho).max())
    np.testing.assert_allclose(p.acc[fl], want_acc, rtol=0, atol=1e-10 * np.abs(want_acc).max())


def test_3d_symmetric_pass_equals_the_gather_pass_in_either_form():
    s, p, fl = _perturbed(tank(), seed=3)
    d, g = s.prepare()
    s.pipeline["rates"].gather(d, g)
    acc, drho = p.acc[fl].copy(), p.drho[fl].copy()
    for form in ("buffer", "branch"):
        s.pipeline.set_loop(form)
        p.acc[fl] = np.nan
        s.pipeline["rates"](d, g)
        np.testing.assert_allclose(p.acc[fl], acc, rtol=0, atol=1e-11 * np.abs(acc).max())
        np.testing.assert_allclose(p.drho[fl], drho, rtol=0, atol=1e-11 * np.abs(drho).max())


def test_mls_in_3d_equals_its_numpy_reference_and_keeps_a_linear_field():
    s, p, fl = _perturbed(tank(filter={"name": "mls", "every": 5}), seed=4)
    pos, mass, rho, phase = p.pos[fl].copy(), p.mass[fl].copy(), p.rho[fl].copy(), p.phase[fl].copy()
    s.apply_filter()
    k = s.scheme.kernel
    ref = s.scheme.filter.reference_np(pos, mass, rho, phase, lambda r: k.w_np(r, s.h, dim=3), s.h)
    np.testing.assert_allclose(p.rho[fl], ref, rtol=1e-12)
    assert np.abs(p.rho[fl] / rho - 1).max() > 1e-4
    # a linear density on the lattice: first order, exact at the floor, the walls, their edges and corners (the
    # default threshold in 3D, 5e-5, is below a lattice corner's det A, 1.0e-4 with Wendland C2)
    s = Scene.model_validate(tank(dx=0.02, filter={"name": "mls", "every": 5})).build()
    p = s.particles
    fl = p.kind == FLUID
    exact = 1000.0 * (1.0 + 0.01 * (0.1 - p.pos[:, 2]) / 0.1 + 0.003 * p.pos[:, 1] / 0.1)
    p.rho[fl] = exact[fl]
    s.apply_filter()
    err = np.abs(p.rho[fl] / exact[fl] - 1.0)
    print(f"MLS in 3D, a linear field: max |error| {err.max():.2e} over {fl.sum()} particles")
    assert err.max() < 1e-10


def test_water_at_rest_in_a_3d_tank_stays_at_rest_with_its_hydrostatic_pressure():
    """0.1 m of water at rest (dx = 0.025 m, Wendland C2, the default MLS filter) for 0.3 s: no particle beyond
    half a dx of a face, speeds small against sqrt(g H), and the pressure at the floor within 10% of rho g H."""
    from sphkit.diagnostics import wall_penetration

    data = tank(filter={"name": "mls", "every": 20})
    data["end_time"] = 0.3
    data["probes"] = [{"name": "floor", "position": [0.1, 0.05, 0.0125], "phase": "water"}]
    scene = Scene.model_validate(data)
    s = scene.build()
    while s.time < scene.end_time:
        s.step()
    p = s.particles
    fl = p.kind == FLUID
    n, deepest = wall_penetration(p, scene.domain, scene.walls.sides, s.dx)
    vmax = float(np.linalg.norm(p.vel[fl], axis=1).max())
    d = p.data()
    from sphkit.probes import make_sampler

    got = make_sampler(s.ctx.w, s.ctx.radius)(np.array([[0.1, 0.05, 0.0125]]), d, 0, -1)[0]
    want = 1000.0 * 9.81 * (0.1 - 0.0125)
    print(f"3D tank at rest: {s.step_count} steps, deepest {deepest:.3f} dx, |v|max {vmax:.3g} m/s, "
          f"p(floor) {got:.1f} Pa against rho g (H - z) = {want:.1f} Pa")
    assert n == 0 and deepest < 0.5
    assert vmax < 0.05 * np.sqrt(9.81 * 0.1)
    assert abs(got / want - 1.0) < 0.10


def test_a_short_3d_run_writes_3d_snapshots_probes_and_a_picture(tmp_path):
    import meshio

    from sphkit.runner import run_scene

    scene = load_scene("quickstart-3d", {"dx": 0.05, "end_time": 0.02, "output.every": 0.01,
                                         "output.dir": str(tmp_path / "q3"), "output.probe_every": 0.005})
    stats = run_scene(scene, progress=False)
    assert stats["ok"], stats
    out = tmp_path / "q3"
    vtus = sorted(out.glob("*.vtu"))
    assert len(vtus) >= 2
    m = meshio.read(vtus[-1])
    assert m.points.shape[1] == 3 and np.ptp(m.points[:, 1]) > 0.1  # the tank's width is there
    assert (out / "snapshot.png").stat().st_size > 1000
    rows = (out / "probes.csv").read_text().splitlines()
    assert rows[0] == "time,P1" and len(rows) >= 4


def two_phase_tank(dx=0.025):
    """A closed 3D tank, water on its floor and air above, with the Riemann scheme and mirrored walls."""
    data = tank(dx=dx, size=(0.2, 0.1, 0.2), water=(0.2, 0.1, 0.1), formulation={"name": "riemann"},
                boundary={"name": "mirror", "layers": 3}, viscosity="none")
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
    data["scheme"]["terms"] = [{"name": "transport-correction", "phases": [0, 1]}]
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
