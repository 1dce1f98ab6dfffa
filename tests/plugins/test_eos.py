"""Equations of state: inverse, sound speed, internal energy, cohesion sign, compiled == numpy."""

import numpy as np
import pytest

from sphkit.plugins import get_registry

CASES = [
    ("tait", dict(rho0=1000.0, gamma=7.0, sound_speed=42.0)),
    ("tait", dict(rho0=1000.0, gamma=7.0, sound_speed=42.0, background_pressure=500.0)),
    ("tait", dict(rho0=1.29, gamma=1.4, stiffness=252000.0, background_pressure=500.0, chi=0.5)),
    ("linear", dict(rho0=1000.0, sound_speed=20.0, background_pressure=100.0)),
]


@pytest.fixture(params=CASES, ids=lambda c: f"{c[0]}-{'-'.join(f'{k}{v}' for k, v in c[1].items())}")
def eos(request):
    name, kw = request.param
    return get_registry().create("eos", {"name": name, **kw})


def test_round_trip(eos):
    rho = eos.rho0 * np.linspace(0.97, 1.05, 41)
    np.testing.assert_allclose(eos.density_np(eos.pressure_np(rho)), rho, rtol=1e-12)


def test_sound_speed_is_sqrt_dp_drho(eos):
    rho = eos.rho0 * np.linspace(0.98, 1.03, 11)
    e = 1e-6 * eos.rho0
    fd = (eos.pressure_np(rho + e) - eos.pressure_np(rho - e)) / (2 * e)
    np.testing.assert_allclose(eos.sound_speed_np(rho), np.sqrt(fd), rtol=1e-6)


def test_internal_energy_derivative_is_p_over_rho2(eos):
    rho = eos.rho0 * np.linspace(0.98, 1.03, 11)
    e = 1e-6 * eos.rho0
    fd = (eos.internal_energy_np(rho + e) - eos.internal_energy_np(rho - e)) / (2 * e)
    np.testing.assert_allclose(fd, eos.pressure_np(rho) / rho**2, rtol=1e-5, atol=1e-9 * eos.B / eos.rho0**2)


def test_internal_energy_matches_quadrature(eos):
    from scipy.integrate import quad

    a, b = 0.99 * eos.rho0, 1.02 * eos.rho0
    val, _ = quad(lambda r: float(eos.pressure_np(r)) / r**2, a, b)
    de = eos.internal_energy_np(b) - eos.internal_energy_np(a)
    assert abs(de - val) < 1e-9 * max(abs(val), 1e-12) + 1e-12


def test_compiled_equals_numpy(eos):
    pressure, density = eos.make()
    rho = eos.rho0 * np.linspace(0.97, 1.05, 17)
    np.testing.assert_allclose([pressure(r) for r in rho], eos.pressure_np(rho), rtol=1e-13, atol=1e-9)
    p = eos.pressure_np(rho)
    np.testing.assert_allclose([density(x) for x in p], eos.density_np(p), rtol=1e-12)


def test_background_pressure_at_rest():
    e = get_registry().create("eos", {"name": "tait", "rho0": 1000.0, "sound_speed": 40.0,
                                      "background_pressure": 500.0})
    assert e.pressure_np(1000.0) == pytest.approx(500.0)


def test_cohesion_lowers_pressure():
    reg = get_registry()
    kw = dict(name="tait", rho0=1.29, gamma=1.4, stiffness=2.5e5, background_pressure=500.0)
    plain = reg.create("eos", kw)
    coh = reg.create("eos", {**kw, "chi": 0.5})
    rho = np.linspace(1.25, 1.35, 7)
    np.testing.assert_allclose(plain.pressure_np(rho) - coh.pressure_np(rho), 0.5 * rho**2, rtol=1e-9)
    assert np.all(coh.pressure_np(rho) < plain.pressure_np(rho))


def test_one_stiffness_for_both_phases():
    reg = get_registry()
    water = reg.create("eos", dict(name="tait", rho0=1000.0, gamma=7.0, sound_speed=42.02))
    air = reg.create("eos", dict(name="tait", rho0=1.29, gamma=1.4, stiffness=1.0)).with_stiffness(water.B)
    assert air.B == water.B
    # c_a / c_w = sqrt(gamma_a rho_w0 / (gamma_w rho_a0)) ~ 12.45 (NOTES.md)
    assert air.c0 / water.c0 == pytest.approx(np.sqrt(1.4 * 1000 / (7 * 1.29)), rel=1e-12)


def test_bad_parameters_are_refused():
    from pydantic import ValidationError

    reg = get_registry()
    with pytest.raises(ValidationError, match="rho0"):
        reg.create("eos", dict(name="tait", rho0=-1.0, sound_speed=10.0))
    with pytest.raises(ValidationError, match="exactly one of sound_speed"):
        reg.create("eos", dict(name="tait", rho0=1.0))
    with pytest.raises(ValidationError, match="gama"):
        reg.create("eos", dict(name="tait", rho0=1.0, sound_speed=1.0, gama=7))
