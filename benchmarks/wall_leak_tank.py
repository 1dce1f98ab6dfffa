"""Why water goes through the floor with the paper's filter in two-phase runs: a tank at rest, measured.

Two measurements on a water column (H = 0.2 m, H/dx = 20) under air in a closed tank (the dam break's
EOS, one B for both phases, free-slip walls):

1. One filter application on the hydrostatic state: the change of the density of the water rows next to the
   floor, in units of the hydrostatic density step of one row (rho0 g dx / c0^2), for each filter.
2. A run of ``--time`` seconds per variant (filter x cfl): how far the bottom row of water sinks (its mean z,
   followed by particle id, in dx), the filter applications per second, the sinking per application, and the
   deepest water particle below the floor face.

    python -m benchmarks.wall_leak_tank [--time 0.3] [--dx 0.01]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sphkit.particles import FLUID
from sphkit.scene import Scene

H, W, G = 0.2, 0.4, 9.81


def tank(dx, filt, cfl, two_phase=True):
    c0 = 10 * np.sqrt(G * H)
    p0 = 100.0
    phases = {"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": c0, "background_pressure": p0}}}
    blocks = [{"phase": "water", "min": [0, 0], "max": [W, H]}]
    if two_phase:
        phases["air"] = {"stiffness_from": "water",
                         "eos": {"name": "tait", "rho0": 1.29, "gamma": 1.4, "chi": 0.5, "background_pressure": p0}}
        blocks.append({"phase": "air", "fill": True})
    scheme = {"viscosity": {"name": "monaghan-artificial", "alpha": 0.03, "walls": "free-slip"}, "filter": filt,
              "kernel": {"name": "renormalized-gaussian", "table_points": 4096}}
    return Scene.model_validate(dict(dx=dx, end_time=1.0, cfl=cfl, domain={"min": [0, 0], "max": [W, 1.5 * H]},
                                     phases=phases, blocks=blocks, walls={"sides": ["left", "right", "bottom", "top"]},
                                     scheme=scheme)).build()


def one_application(dx, filt):
    """Density change of the first four water rows above the floor by one application of ``filt``, in units of
    one row's hydrostatic density step."""
    s = tank(dx, filt, 0.1)
    s.evaluate()  # the wall state the filter may read
    p = s.particles
    water = (p.kind == FLUID) & (p.phase == 0)
    before = p.rho.copy()
    s.apply_filter()
    step = 1000.0 * G * dx / s.phases[0].c0 ** 2  # rho0 g dx / c0^2
    rows = []
    for k in range(4):
        m = water & (np.abs(p.pos[:, 1] - (k + 0.5) * dx) < 0.25 * dx) & (p.pos[:, 0] > 4 * dx) & (p.pos[:, 0] < W - 4 * dx)
        rows.append(float(np.mean(p.rho[m] - before[m]) / step))
    return rows


def sink(dx, filt, cfl, T, two_phase=True):
    s = tank(dx, filt, cfl, two_phase)
    p = s.particles
    water = (p.kind == FLUID) & (p.phase == 0)
    bottom_ids = np.sort(p.ids[water & (p.pos[:, 1] < dx)])
    t0 = time.perf_counter()
    deepest = 0.0
    for _ in range(s.n_steps(T)):
        s.step()
        if s.step_count % 50 == 0:
            w = (p.kind == FLUID) & (p.phase == 0)
            deepest = max(deepest, float(-p.pos[w, 1].min() / dx))
    order = np.argsort(p.ids)
    z = p.pos[order[bottom_ids], 1]
    every = s.scheme.filter.every if getattr(s.scheme.filter, "every", 0) else 0
    per_s = (1.0 / (every * s.dt)) if every else 0.0
    drift = float((z.mean() - 0.5 * dx) / dx)
    return dict(steps=s.step_count, dt=s.dt, wall=time.perf_counter() - t0, drift_dx=drift, per_s=per_s,
                per_app=drift / (per_s * T) if per_s else float("nan"), deepest_dx=max(deepest, 0.0))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time", type=float, default=0.3)
    ap.add_argument("--dx", type=float, default=0.01)
    args = ap.parse_args()
    filters = {"shepard (fluid only, the paper's)": {"name": "shepard", "every": 20},
               "shepard, include_walls": {"name": "shepard", "every": 20, "include_walls": True},
               "mls": {"name": "mls", "every": 20}}
    print("1. one application on the hydrostatic state: density change of rows 1-4 above the floor "
          "[one row's hydrostatic step]")
    for label, f in filters.items():
        print(f"   {label:36s} " + "  ".join(f"{v:+.3f}" for v in one_application(args.dx, f)))
    print(f"2. the bottom water row over {args.time} s (two phases unless marked)")
    print(f"   {'variant':44s} {'cfl':>4s} {'steps':>7s} {'apps/s':>8s} {'sink [dx]':>10s} {'per app':>9s} "
          f"{'deepest':>8s} {'wall s':>7s}")
    runs = [("none", "none", 0.2, True), ("shepard every 20", filters["shepard (fluid only, the paper's)"], 0.1, True),
            ("shepard every 20", filters["shepard (fluid only, the paper's)"], 0.2, True),
            ("shepard every 20", filters["shepard (fluid only, the paper's)"], 0.4, True),
            ("shepard every 125", {"name": "shepard", "every": 125}, 0.2, True),
            ("shepard every 20, include_walls", filters["shepard, include_walls"], 0.2, True),
            ("mls every 20", filters["mls"], 0.2, True),
            ("shepard every 20, single phase", filters["shepard (fluid only, the paper's)"], 0.2, False)]
    for label, f, cfl, two in runs:
        r = sink(args.dx, f, cfl, args.time, two)
        print(f"   {label:44s} {cfl:4.1f} {r['steps']:7d} {r['per_s']:8.0f} {r['drift_dx']:+10.3f} "
              f"{r['per_app']:+9.5f} {r['deepest_dx']:8.2f} {r['wall']:7.1f}")


if __name__ == "__main__":
    main()
