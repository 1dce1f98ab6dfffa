"""Compose two schemes in Python and compare them on a tank at rest.

The paper's scheme (renormalised Gaussian, Tait, volume formulation, Monaghan viscosity, Adami walls,
Shepard filter) against a swap of two parts (Wendland C2 kernel, delta-SPH in place of the filter), on the same
particles; prints each one's floor pressure against the hydrostatic rho g H and its cost.

    python examples/compose_scheme.py [--end-time 0.3]
"""

import argparse
import time

import numpy as np

from sphkit import Scheme, get_registry
from sphkit.particles import FLUID, WALL, Particles


def tank(dx=0.01, width=0.4, depth=0.2, layers=3):
    """A tank of water at rest: fluid lattice and three layers of wall particles on the floor and the sides."""
    x, z = np.meshgrid(np.arange(dx / 2, width, dx), np.arange(dx / 2, depth, dx))
    fluid = np.column_stack([x.ravel(), z.ravel()])
    xw, zw = np.meshgrid(np.arange(-layers * dx + dx / 2, width + layers * dx, dx),
                         np.arange(-layers * dx + dx / 2, depth + 2 * dx, dx))
    w = np.column_stack([xw.ravel(), zw.ravel()])
    walls = w[(w[:, 0] < 0) | (w[:, 0] > width) | (w[:, 1] < 0)]
    return fluid, walls


def run(scheme, end_time, dx=0.01, depth=0.2):
    water = get_registry().create("eos", {"name": "tait", "rho0": 1000.0, "gamma": 7.0, "sound_speed": 15.0})
    fluid, walls = tank(dx, depth=depth)
    g = 9.81
    rho = water.density_np(1000.0 * g * (depth - fluid[:, 1]))  # hydrostatic start
    p = Particles.from_blocks([
        dict(pos=fluid, kind=np.full(len(fluid), FLUID), phase=np.zeros(len(fluid), int), rho=rho, mass=rho * dx**2),
        dict(pos=walls, kind=np.full(len(walls), WALL), phase=np.zeros(len(walls), int),
             rho=np.full(len(walls), 1000.0), mass=np.full(len(walls), 1000.0 * dx**2)),
    ])
    solver = scheme.build(p, [water], dx=dx, gravity=(0.0, -g))
    t0 = time.perf_counter()
    solver.run(end_time)
    wall = time.perf_counter() - t0
    floor = (p.kind == FLUID) & (p.pos[:, 1] < 1.5 * dx)
    ratio = p.p[floor].mean() / (1000.0 * g * (depth - p.pos[floor, 1].mean()))
    return ratio, p.n, solver.step_count, wall, solver.pipeline.describe()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--end-time", type=float, default=0.3)
    args = ap.parse_args()
    schemes = {
        "the paper's": Scheme(),
        "Wendland C2 + delta-SPH": Scheme(kernel={"name": "wendland-c2", "h_over_dx": 2.0}, filter="none",
                                          terms=[{"name": "delta-antuono"}]),
    }
    for label, scheme in schemes.items():
        ratio, n, steps, wall, passes = run(scheme, args.end_time)
        print(f"{label}: floor p / rho g (H - z) = {ratio:.4f}; {n} particles x {steps} steps, {wall:.1f} s")
        for line in passes:
            print(f"    {line}")


if __name__ == "__main__":
    main()
