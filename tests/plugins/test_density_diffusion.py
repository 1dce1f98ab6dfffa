"""delta-SPH density diffusion (Molteni & Colagrossi 2009; Antuono et al. 2010): the compiled term against its
numpy reference, what it conserves, what it leaves alone (a linear density field), and a tank at rest."""

import numpy as np
import pytest

from sphkit.particles import FLUID
from sphkit.scene import load_scene

TERMS = ["delta-molteni", "delta-antuono"]


def _pair(term, seed=4, dx=0.06):
    """Two solvers of the two-phase dam break, without and with ``term`` (a name or a spec), in the same
    perturbed state."""
    out = []
    for terms in ([], [term if isinstance(term, dict) else {"name": term}]):
        s = load_scene("dam-break", {"dx": dx, "scheme.filter": "none", "scheme.terms": terms}).build()
        p = s.particles
        rng = np.random.default_rng(seed)
        fl = p.kind == FLUID
        p.rho[fl] *= 1 + rng.normal(0, 0.01, fl.sum())
        p.pos[fl] += rng.normal(0, 0.05 * dx, (fl.sum(), 2))
        s.evaluate()
        out.append(s)
    return out


@pytest.mark.parametrize("term", TERMS + [{"name": "delta-antuono", "walls": True}], ids=str)
def test_compiled_term_equals_numpy_reference(term):
    base, s = _pair(term)
    p = s.particles
    assert np.array_equal(base.particles.pos, p.pos)
    got = p.drho - base.particles.drho
    t = s.scheme.terms[0]
    k = s.scheme.kernel
    ref = t.reference_np(p.pos, p.rho, p.mass, p.c, p.phase, p.kind, lambda r2: k.grad_factor_np(r2, s.h), s.h)
    ref = ref[0] if isinstance(ref, tuple) else ref
    fl = p.kind == FLUID
    scale = np.abs(ref[fl]).max()
    assert scale > 0
    np.testing.assert_allclose(got[fl], ref[fl], rtol=0, atol=1e-9 * scale)
    if t.name == "delta-antuono":
        grad = np.column_stack([p.extra_field("delta_grad_x"), p.extra_field("delta_grad_z")])
        ref_grad = t.reference_np(p.pos, p.rho, p.mass, p.c, p.phase, p.kind,
                                  lambda r2: k.grad_factor_np(r2, s.h), s.h)[1]
        np.testing.assert_allclose(grad[fl], ref_grad[fl], rtol=0, atol=1e-9 * np.abs(ref_grad[fl]).max())


@pytest.mark.parametrize("term", TERMS)
def test_diffusion_conserves_volume_weighted_density_within_each_phase(term):
    """psi_ij is symmetric and grad_j W_ji = -grad_i W_ij: sum_i V_i D_i = 0 over each phase."""
    base, s = _pair(term)
    p = s.particles
    D = p.drho - base.particles.drho
    for ph in (0, 1):
        m = (p.kind == FLUID) & (p.phase == ph)
        total = np.sum(p.mass[m] / p.rho[m] * D[m])
        assert abs(total) < 1e-10 * np.sum(np.abs(p.mass[m] / p.rho[m] * D[m]))


def test_renormalised_term_leaves_a_linear_density_field_alone():
    """A linear (hydrostatic-like) density field: Antuono's term vanishes everywhere, also at the free surface
    and the walls, where Molteni's does not (its one-sided sums diffuse the gradient)."""
    res = {}
    for term in TERMS:
        out = []
        for terms in ([], [{"name": term}]):
            s = load_scene("dam-break-single", {"dx": 0.04, "scheme.terms": terms}).build()
            p = s.particles
            fl = p.kind == FLUID
            p.rho[fl] = 1000.0 * (1.0 + 0.01 * (0.6 - p.pos[fl, 1]) + 0.003 * p.pos[fl, 0])
            s.evaluate()
            out.append(s)
        p = out[1].particles
        fl = p.kind == FLUID
        c0 = out[1].ctx.c0[0]
        res[term] = np.abs(p.drho[fl] - out[0].particles.drho[fl]).max() / (0.1 * out[1].h * c0 * 10.0)
    print(res)
    assert res["delta-antuono"] < 1e-9
    assert res["delta-molteni"] > 1e-3


def test_tank_at_rest_keeps_its_floor_pressure_with_antuono():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_walls import run_and_sample

    from sphkit.scene import Scene

    H, W, G = 0.2, 0.4, 9.81
    s = Scene.model_validate(dict(
        dx=0.02, end_time=1.0, domain={"min": [0, 0], "max": [W, H]},
        phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 10 * np.sqrt(G * H)}}},
        blocks=[{"phase": "water", "min": [0, 0], "max": [W, H]}],
        scheme={"viscosity": {"name": "monaghan-artificial", "alpha": 0.1}, "filter": "none",
                "terms": [{"name": "delta-antuono"}]})).build()
    ratio = run_and_sample(s, 0.5, 0.1)
    print(f"delta-antuono: floor pressure / (sum m g / W) = {ratio:.4f}")
    assert abs(ratio - 1) < 0.01
