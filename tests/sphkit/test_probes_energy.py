"""Probes average over their patch; the energy budget is conserved in a closed box."""

import numpy as np
import pytest

from sphkit.diagnostics import EnergyMonitor
from sphkit.probes import ProbeSet, patch_points
from sphkit.scene import Scene

H, W, G = 0.3, 0.3, 9.81


def test_patch_points_span_the_patch():
    pts = patch_points((1.0, 0.5), size=0.09, tangent=(0, 2), points=9)
    assert pts.shape == (9, 2) and np.allclose(pts[:, 0], 1.0)
    assert pts[:, 1].min() == pytest.approx(0.5 - 0.04) and pts[:, 1].max() == pytest.approx(0.5 + 0.04)
    assert np.mean(pts[:, 1]) == pytest.approx(0.5)


def test_wall_patch_probe_reads_hydrostatic_pressure():
    """A 90 mm-like patch on the side wall of a tank at rest reads rho g (H - z) within 2%."""
    sc = Scene.model_validate(dict(
        dx=0.01, end_time=1.0, domain={"min": [0, 0], "max": [W, H]},
        phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 20.0}}},
        blocks=[{"phase": "water", "min": [0, 0], "max": [W, H]}],
        probes=[{"name": f"z{z}", "position": [W, z], "size": 0.045, "phase": "water"} for z in (0.08, 0.15, 0.2)]))
    s = sc.build()
    probes = ProbeSet(sc.probe_specs(), s)
    vals = np.array(probes.values(s))
    expect = 1000.0 * G * (H - np.array([0.08, 0.15, 0.2]))
    np.testing.assert_allclose(vals, expect, rtol=0.02)
    # and a point probe outside the fluid reads NaN (no particle in reach)
    far = ProbeSet([{"name": "x", "position": [5.0, 5.0], "phase_index": 0}], s)
    assert np.isnan(far.values(s)[0])


def _vortex_case(boundary, walls, p0):
    sides = ["left", "right", "bottom", "top"] if walls else []
    sc = Scene.model_validate(dict(
        dx=0.01, end_time=1.0, gravity=[0.0, 0.0], domain={"min": [0, 0], "max": [0.2, 0.2]},
        walls={"sides": sides},
        phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 10.0, "background_pressure": p0}}},
        blocks=[{"phase": "water", "min": [0, 0], "max": [0.2, 0.2]}],
        scheme={"viscosity": "none", "filter": "none", "boundary": boundary}))
    s = sc.build()
    p = s.particles
    fl = p.kind == 0
    x, z = p.pos[fl, 0], p.pos[fl, 1]
    # a smooth vortex whose normal velocity vanishes on the box
    p.vel[fl, 0] = 0.2 * np.sin(np.pi * x / 0.2) * np.cos(np.pi * z / 0.2)
    p.vel[fl, 1] = -0.2 * np.cos(np.pi * x / 0.2) * np.sin(np.pi * z / 0.2)
    s.evaluate()
    return s


def _drift(s, steps):
    mon = EnergyMonitor(s, ["water"])
    e0 = mon.sample(s)["E_total"]
    drift = []
    for _ in range(steps):
        s.step()
        if s.step_count % 100 == 0:
            drift.append((mon.sample(s)["E_total"] - e0) / mon.ek0)
    return np.array(drift)


def test_energy_conserved_by_the_scheme_without_walls():
    """Eqs 8-9 conserve E_k + E_internal exactly in semi-discrete form: a free vortex patch
    (no walls, no gravity, no viscosity, P0 = 0) keeps its energy to integration error."""
    d = _drift(_vortex_case("dummy-adami", walls=False, p0=0.0), 1200)  # 0.16 s
    print("free patch, energy drift / E_k0:", np.round(d, 5))
    assert np.max(np.abs(d)) < 2e-3


def test_energy_conserved_in_closed_box_dynamic_walls():
    """A closed box without gravity or viscosity: with dynamic boundary particles the energy
    drifts less than 0.5% of E_k0 over 0.16 s (measured 0.13%). Adami dummy walls exchange
    energy with the fluid (their pressure is extrapolated, not evolved): 0.25% at 0.06 s growing
    to 4.6% at 0.16 s in the same case (docs/validation.md)."""
    d = _drift(_vortex_case("dynamic-crespo", walls=True, p0=50.0), 1200)
    print("closed box (DBC), energy drift / E_k0:", np.round(d, 5))
    assert np.max(np.abs(d)) < 5e-3
