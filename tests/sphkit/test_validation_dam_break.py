"""The dam-break validation at its coarsest: the front's impact on the downstream wall.

Single-phase, h_w/dx = 20 (1,499 particles, ~7,800 steps to t* = 3.0), the paper's scheme with
free-slip walls (the built-in scene). Onset = first crossing of p/(rho g h_w) = 0.1 at P1.
Tolerance: 0.15 in t* around the experiment's 2.49 (SOURCE.md). At this resolution the front is
two to three particles thick; with no-slip walls (the artificial viscosity against the floor) the
same run arrives at t* = 2.99, outside the tolerance.
"""

import numpy as np

from sphkit.validation import dam_break as db


def test_coarse_dam_break_onset_and_pressure_after_impact(tmp_path):
    stats = db.run_variant("single", 20, 3.0, tmp_path / "single")
    assert stats["ok"]
    rows = np.genfromtxt(tmp_path / "single" / "probe_P1.csv", delimiter=",", skip_header=1)
    t, p = rows[:, 0], rows[:, 1]
    m = db.metrics(t, p)
    print(f"onset t* = {m['onset']:.3f} (experiment {db.EXP_ONSET}); first peak {m.get('peak1')}")
    assert abs(m["onset"] - db.EXP_ONSET) < 0.15
    after = (t > m["onset"] + 0.1) & (t <= 3.0)
    assert np.nanmean(p[after]) > 0.05  # water stays on the wall (pressure positive after impact)
    assert np.all(np.isnan(p[t < 2.0]) | (np.abs(p[t < 2.0]) < 1e-12))  # nothing at the probe before the front


def test_interrupted_run_continues_from_its_checkpoint(tmp_path, monkeypatch):
    """A run stopped by a signal writes its checkpoint; the same call continues it, and the result equals
    that of an uninterrupted run (probe series and energy budget)."""
    import os
    import signal

    import pytest

    from sphkit.solver import Solver

    whole = db.run_variant("single", 10, 1.0, tmp_path / "whole")
    step = Solver.step

    def step_then_interrupt(self):
        step(self)
        if self.step_count == 400:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(Solver, "step", step_then_interrupt)
    with pytest.raises(KeyboardInterrupt, match="continues it"):
        db.run_variant("single", 10, 1.0, tmp_path / "cut")
    assert (tmp_path / "cut" / "checkpoint.npz").exists() and not (tmp_path / "cut" / "stats.json").exists()
    monkeypatch.setattr(Solver, "step", step)
    cut = db.run_variant("single", 10, 1.0, tmp_path / "cut")
    assert cut["steps"] == whole["steps"] and not (tmp_path / "cut" / "checkpoint.npz").exists()
    for name in ("probe_P1.csv", "energy.csv"):
        a = np.genfromtxt(tmp_path / "whole" / name, delimiter=",", skip_header=1)
        b = np.genfromtxt(tmp_path / "cut" / name, delimiter=",", skip_header=1)
        np.testing.assert_array_equal(a, b)
