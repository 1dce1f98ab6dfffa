"""Load a scene file, override a field, run it, and read what it wrote.

    python examples/run_scene.py [--end-time 0.6] [--out out/low-dam-break]
"""

import argparse
from pathlib import Path

import numpy as np

from sphkit.runner import run_scene
from sphkit.scene import load_scene

HERE = Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--end-time", type=float, default=0.6)
    ap.add_argument("--out", default="out/low-dam-break")
    args = ap.parse_args()
    scene = load_scene(HERE / "sloshing_gate.yaml", {"end_time": args.end_time, "output.dir": args.out})
    n, steps = scene.cost()
    print(f"{scene.name}: {n} particles x {steps} steps = {n * steps:.3g} particle-steps")
    stats = run_scene(scene, progress=False)
    print(f"ran {stats['steps']} steps in {stats['wall_s']:.1f} s ({stats['particle_steps_per_s'] / 1e6:.2f} M "
          f"particle-steps/s), ok = {stats['ok']}")
    out = Path(args.out)
    front = np.genfromtxt(out / "front.csv", delimiter=",", names=True)
    gauges = np.genfromtxt(out / "gauges.csv", delimiter=",", names=True)
    probes = np.genfromtxt(out / "probes.csv", delimiter=",", names=True)
    print(f"front: x = {front['x_front'][0]:.3f} m at t = 0, {front['x_front'][-1]:.3f} m at t = {front['t'][-1]:.3f} s")
    for name in gauges.dtype.names[1:]:
        wet = gauges[name][np.isfinite(gauges[name])]
        print(f"gauge {name}: " + (f"level {wet.min():.3f}..{wet.max():.3f} m" if wet.size else "dry throughout"))
    wet = probes["wall"][np.isfinite(probes["wall"])]
    print("wall pressure: " + (f"largest {wet.max():.0f} Pa" if wet.size else "dry throughout (the front has not arrived)"))


if __name__ == "__main__":
    main()
