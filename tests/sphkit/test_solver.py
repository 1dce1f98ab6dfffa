"""The solver's time step: ``dt_rule = "speed"`` takes cfl h / max(c_i + |v_i|) before each step, so a collapsing
column takes shorter steps as it speeds up, and the run ends at its end time; a fixed dt cannot be given with it."""

import numpy as np
import pytest

from sphkit.particles import FLUID
from sphkit.scene import Scene

COLUMN = dict(
    name="column", dx=0.02, end_time=0.12, cfl=0.2, domain={"min": [0, 0], "max": [0.4, 0.4]},
    phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 14.0}}},
    blocks=[{"phase": "water", "min": [0.0, 0.0], "max": [0.2, 0.3]}],
)


def test_speed_rule_takes_cfl_h_over_the_fastest_wave_before_each_step():
    s = Scene.model_validate({**COLUMN, "dt_rule": "speed"}).build()
    fixed = Scene.model_validate(COLUMN).build().dt
    p = s.particles
    fl = p.kind == FLUID
    want, got = [], []

    def before(solver):  # the dt the next step must take, from the state now (numpy)
        wave = (14.0 + np.hypot(p.vel[fl, 0], p.vel[fl, 1])).max()
        want.append(min(0.2 * s.h / wave, 0.25 * np.sqrt(s.h / 9.81)))

    before(s)
    s.run(s.time + 0.12, callback=lambda solver: (got.append(solver.dt), before(solver)))
    want.pop()  # the state after the last step has no step of its own
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert got[0] == pytest.approx(fixed, rel=1e-12)  # at rest: the fixed rule's step
    assert got[-1] < 0.95 * fixed  # the column's front runs at ~1 m/s of c = 14 m/s
    assert 0.12 <= s.time < 0.12 + got[-1] * (1 + 1e-9)
    assert s.step_count == len(got) > int(np.ceil(0.12 / fixed))  # more steps than the fixed rule takes


def test_a_given_dt_is_refused_with_the_speed_rule():
    with pytest.raises(ValueError, match="dt = 0.0001 s is given with dt_rule = 'speed'.*dt_rule = 'fixed'"):
        Scene.model_validate({**COLUMN, "dt": 1e-4, "dt_rule": "speed"})
    with pytest.raises(ValueError, match="dt_rule"):
        Scene.model_validate({**COLUMN, "dt_rule": "adaptive"})
