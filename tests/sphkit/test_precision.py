"""``scheme.precision``: the rates pass in float32 reads float32 copies of the particle fields and gives the
terms float32 geometry; its rates stay within float32 rounding of the float64 pass, the state stays float64,
and an unknown precision is refused by name."""

import numpy as np
import pytest
from pydantic import ValidationError

from sphkit.particles import FLUID
from sphkit.scene import load_scene


def _rates(precision, state=None):
    s = load_scene("dam-break", {"dx": 0.06, "scheme.precision": precision}).build()
    if state is None:
        rng = np.random.default_rng(3)  # a disordered state: the lattice moved and set in motion
        p = s.particles
        fl = p.kind == FLUID
        p.pos[fl] += rng.normal(0, 0.1 * s.dx, (fl.sum(), 2))
        p.vel[fl] = rng.normal(0, 0.5, (fl.sum(), 2))
        p.rho[fl] *= 1 + rng.normal(0, 1e-3, fl.sum())
        state = p.state()
    else:
        s.particles.load(state)
    s.evaluate()
    p = s.particles
    return s, state, p.acc[p.kind == FLUID].copy(), p.drho[p.kind == FLUID].copy()


def test_float32_rates_within_float32_rounding_of_float64():
    s64, state, acc64, drho64 = _rates("float64")
    s32, _, acc32, drho32 = _rates("float32", state)
    assert "precision='float32'" in repr(s32.scheme)
    ea = np.abs(acc32 - acc64).max() / np.abs(acc64).max()
    ed = np.abs(drho32 - drho64).max() / np.abs(drho64).max()
    print(f"float32 against float64: acc {ea:.2e}, drho {ed:.2e} of the largest")
    assert 0 < ea < 1e-5 and 0 < ed < 1e-5  # not zero: the pass did run in float32
    for name in ("vel", "rho", "p", "acc", "drho"):  # the state and the rates stay float64
        assert getattr(s32.particles, name).dtype == np.float64


def test_unknown_precision_is_refused_by_name():
    with pytest.raises(ValidationError) as e:
        load_scene("dam-break", {"dx": 0.06, "scheme.precision": "float16"})
    msg = str(e.value)
    assert "precision" in msg and "float64" in msg and "float32" in msg
