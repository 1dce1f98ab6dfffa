"""Free-surface gauges, the front, and snapshots at exactly the requested output times."""

import numpy as np

from sphkit.diagnostics import front_position, water_level
from sphkit.output import between, keep_state
from sphkit.particles import Particles
from sphkit.runner import run_scene
from sphkit.scene import Scene

TANK = dict(
    name="tank", dx=0.02, end_time=0.02, domain={"min": [0, 0], "max": [0.6, 0.4]},
    phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 14.0}}},
    blocks=[{"phase": "water", "min": [0.0, 0.0], "max": [0.3, 0.2]}],
)


def _lattice(x0, x1, z0, z1, dx):
    x, z = np.meshgrid(np.arange(x0 + dx / 2, x1, dx), np.arange(z0 + dx / 2, z1, dx))
    return np.column_stack([x.ravel(), z.ravel()])


def test_water_level_is_the_column_top_and_ignores_spray_and_dry_gauges():
    dx = 0.01
    pos = _lattice(0.0, 0.5, 0.0, 0.2, dx)
    assert abs(water_level(pos, 0.25, dx) - 0.2) < 1e-12
    spray = np.vstack([pos, [[0.25, 0.35], [0.251, 0.36]]])  # droplets far above the surface
    assert abs(water_level(spray, 0.25, dx) - 0.2) < 1e-12
    assert np.isnan(water_level(pos, 0.8, dx))


def test_front_is_the_leading_edge_not_a_lone_droplet():
    dx = 0.01
    pos = _lattice(0.0, 0.5, 0.0, 0.1, dx)
    assert abs(front_position(pos, dx) - 0.495) < 1e-12
    drop = np.vstack([pos, [[0.9, 0.05]]])
    assert abs(front_position(drop, dx) - 0.495) < 1e-12
    assert abs(front_position(pos, dx, direction=-1) - 0.005) < 1e-12


def test_between_interpolates_by_particle_id_across_a_resort():
    p = Particles(4)
    p.pos[:] = np.arange(8.0).reshape(4, 2)
    before = keep_state(p)
    p.permute(np.array([2, 0, 3, 1]))  # a re-sort between the two steps
    p.pos += 1.0
    mid = between(before, p, 0.25)
    np.testing.assert_allclose(mid.pos, p.pos - 0.75)
    np.testing.assert_array_equal(mid.ids, p.ids)


def test_gauges_front_and_snapshots_at_exact_output_times(tmp_path):
    scene = Scene.model_validate({**TANK, "gauges": [{"name": "G1", "x": 0.1}, {"name": "dry", "x": 0.55}],
                                  "output": {"dir": str(tmp_path), "every": 0.0047, "probe_every": 0.002,
                                             "front": True}})
    st = run_scene(scene, progress=False)
    assert st["ok"]
    dt = st["dt"]
    assert abs(0.0047 / dt - round(0.0047 / dt)) > 0.05  # the output interval is not a whole number of steps
    import xml.etree.ElementTree as ET

    times = [float(e.get("timestep")) for e in ET.parse(tmp_path / "particles.pvd").iter("DataSet")]
    want = [k * 0.0047 for k in range(int(0.02 / 0.0047) + 1)]
    np.testing.assert_allclose(times[: len(want)], want, rtol=0, atol=1e-12)
    g = np.genfromtxt(tmp_path / "gauges.csv", delimiter=",", names=True)
    assert abs(g["G1"][0] - 0.2) < 1e-9 and np.all(np.abs(g["G1"] - 0.2) < 0.02)
    assert np.isnan(g["dry"]).all()
    f = np.genfromtxt(tmp_path / "front.csv", delimiter=",", names=True)
    assert abs(f["x_front"][0] - 0.29) < 1e-9 and f["x_front"][-1] >= f["x_front"][0]
