"""The floating cube: the scene starts at Archimedes' equilibrium (the cube's centre at the still level, no water
inside it, its mass half the water it would hold); the metrics read a settled draft from z_G (a run heaving about
a point 1 mm high drafts 1 mm less); the dry run prints the cost and runs nothing."""

import subprocess
import sys

import numpy as np
import pytest

from sphkit.particles import BODY, FLUID


def test_the_cube_starts_at_archimedes_equilibrium_with_no_water_inside(tmp_path):
    from sphkit_plugins.cases import floating_box as fb

    with pytest.raises(ValueError, match=r"--dx 0.03: .*allowed: 0.02 / k"):
        fb.scene_for(0.03, tmp_path / "run")
    scene = fb.scene_for(0.02, tmp_path / "run", end_time=0.01)
    assert scene.dim == 3
    body = scene.make_bodies()[0]
    assert body.mass == pytest.approx(0.5 * fb.RHO_W * fb.EDGE ** 3)
    assert body.center[2] - fb.EDGE / 2 == pytest.approx(fb.DEPTH - fb.draft())  # the bottom at d below the level
    p, _ = scene.make_particles(3, scene.make_eos())
    c = np.asarray(body.center)
    inside = np.all(np.abs(p.pos - c) < fb.EDGE / 2, axis=1)
    assert not (inside & (p.kind == FLUID)).any()
    assert (p.kind == BODY).sum() > 0
    # the still level: the water's volume plus the submerged part of the cube fill the tank to DEPTH
    vol = (p.kind == FLUID).sum() * scene.dx ** 3
    assert (vol + fb.EDGE ** 2 * fb.draft()) / fb.TANK ** 2 == pytest.approx(fb.DEPTH, rel=1e-9)


def test_the_metrics_read_the_settled_draft_from_the_heave(tmp_path):
    from sphkit_plugins.cases import floating_box as fb

    t = np.linspace(0.0, 2.0, 1001)
    z = fb.z_equilibrium() + 0.001 + 0.0005 * np.sin(2 * np.pi * t / 0.25)  # four periods in the window
    fz = np.full_like(t, 1.05 * fb.RHO_B * fb.EDGE ** 3 * 9.81)
    d = tmp_path / "run"
    d.mkdir()
    np.savetxt(d / "bodies.csv", np.column_stack([t, 0 * t, z, fz]), delimiter=",", header="time,body,z,Fz",
               comments="")
    m = fb.metrics(d)
    assert m["draft_m"] == pytest.approx(fb.draft() - 0.001, abs=2e-6)
    assert m["draft_err"] == pytest.approx(-0.001 / fb.draft(), abs=1e-4)
    assert m["heave_amplitude_m"] == pytest.approx(0.0005, rel=1e-3)
    assert m["Fz_over_weight_t0"] == pytest.approx(1.05)
    assert not m["target_met"]  # 1 mm of a 60 mm draft: 1.7%


def test_the_dry_run_prints_the_cost_and_runs_nothing(tmp_path):
    out = subprocess.run([sys.executable, "-m", "sphkit.cli", "validate", "floating-box", "--dx", "0.02", "0.01",
                          "--dry-run", "--out", str(tmp_path / "v")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("plan: adami dx =") == 2 and "particle-steps" in out.stdout
    assert not (tmp_path / "v").exists()
