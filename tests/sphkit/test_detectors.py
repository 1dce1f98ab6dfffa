"""Failure detectors: each failure built on purpose, each caught and classified."""

import numpy as np
import pytest

from sphkit.detectors import (ClumpingDetector, EnergyDetector, FragmentationDetector, PenetrationDetector,
                              classify, make_detectors)
from sphkit.particles import FLUID
from sphkit.runner import Run, run_scene
from sphkit.scene import Scene
from sphkit.solver import SimulationError

DX = 0.02
TANK = dict(
    name="tank", dx=DX, end_time=0.02, domain={"min": [0, 0], "max": [0.4, 0.4]},
    phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 14.0}}},
    blocks=[{"phase": "water", "min": [0.0, 0.0], "max": [0.4, 0.2]}],
)
TWO = {**TANK, "phases": {**TANK["phases"], "air": {"stiffness_from": "water", "eos": {
    "name": "tait", "rho0": 1.29, "gamma": 1.4}}},
    "blocks": TANK["blocks"] + [{"phase": "air", "fill": True}], "walls": {"sides": ["left", "right", "bottom", "top"]}}


def _run(scene_dict):
    scene = Scene.model_validate(scene_dict)
    solver = scene.build()
    return Run(scene, solver, None, None)


def _fluid(run, phase=0):
    p = run.solver.particles
    return np.nonzero((p.kind == FLUID) & (p.phase == phase))[0]


def _penetrate(run):
    i = _fluid(run)[0]
    run.solver.particles.pos[i] = (0.2, -2.5 * DX)  # 2.5 dx below the floor face


def _enclose(run):
    p = run.solver.particles
    water = _fluid(run, 0)
    x, z = p.pos[water, 0], p.pos[water, 1]
    lone = (np.round(x / DX - 0.5) % 3 == 0) & (np.round(z / DX - 0.5) % 3 == 0) & (z < 0.16) & (x > 0.05) & (x < 0.35)
    assert lone.sum() >= 8
    p.phase[water[lone]] = 1  # air particles scattered through the water bulk, one by one


def _clump(run):
    p = run.solver.particles
    a, b = _fluid(run)[40:42]
    p.pos[b] = p.pos[a] + (0.05 * DX, 0.0)


def _blow_up(run):
    p = run.solver.particles
    p.vel[_fluid(run)] = (30.0, 0.0)  # kinetic energy far above the column's potential energy


# (detector, scene, how to make the failure)
CASES = [
    (lambda: PenetrationDetector(depth=1.0), TANK, _penetrate),
    (lambda: FragmentationDetector(fraction=0.02), TWO, _enclose),
    (lambda: ClumpingDetector(fraction=0.2), TANK, _clump),
    (lambda: EnergyDetector(bound=1.0), TANK, _blow_up),
]


@pytest.mark.parametrize("make, scene, spoil", CASES, ids=["penetration", "fragmentation", "clumping", "energy"])
def test_each_detector_sees_its_failure_and_nothing_in_a_healthy_state(make, scene, spoil):
    run = _run(scene)
    det = make()
    det.start(run)
    assert det.detect(run) is None  # the state at rest passes
    spoil(run)
    msg = det.detect(run)
    assert msg, det.check
    run.solver.step_count = det.every  # due now
    with pytest.raises(SimulationError, match=f"health check '{det.check}' failed at step"):
        det.after_step(run)


def test_a_phase_interface_is_not_fragmentation():
    run = _run(TWO)
    p = run.solver.particles
    fl = p.kind == FLUID
    counts = FragmentationDetector().enclosed_counts(p.pos[fl], p.phase[fl], DX)
    assert counts == {0: 0, 1: 0}


@pytest.mark.parametrize("check, spoil", [
    ("nonfinite", lambda p: p.p.__setitem__(5, np.nan)),
    ("outside", lambda p: p.pos.__setitem__(5, (50.0, 0.1))),
    ("density", lambda p: p.rho.__setitem__(5, 2000.0)),
])
def test_the_solver_checks_classify(check, spoil, tmp_path):
    run = _run(TANK)
    spoil(run.solver.particles)
    with pytest.raises(SimulationError) as e:
        run.solver.check()
    c = classify({"ok": False, "error": str(e.value)})
    assert c["status"] == "failed" and c["failure"] == check and c["failure_step"] == 0


def test_a_run_stopped_by_a_detector_is_classified_with_its_time(tmp_path):
    scene = Scene.model_validate({**TANK, "output": {"dir": str(tmp_path)}})
    st = run_scene(scene, progress=False, observers=[ClumpingDetector(fraction=1.001, every=5)])  # the lattice itself
    c = classify(st)
    assert st["ok"] is False and c["failure"] == "clumping" and c["failure_step"] == 5
    assert c["failure_t"] == pytest.approx(5 * st["dt"])
    assert classify({"ok": True})["status"] == "stable"


def test_unknown_detector_names_the_known_ones():
    with pytest.raises(ValueError, match="known: penetration, fragmentation, clumping, energy"):
        make_detectors({"tensile": {}})
