"""Probes: kernel-weighted interpolation of a particle quantity at fixed points."""

from __future__ import annotations

import numpy as np

from .jit import jit
from .particles import FLUID

QUANTITIES = ("pressure", "density", "velocity_x", "velocity_z")


def make_sampler(w, radius):
    """Jitted ``sample(points, d, qty, phase) -> values``: sum_j q_j V_j W / sum_j V_j W over
    fluid particles (of ``phase``, or all when phase < 0); NaN where no particle is in reach."""
    r2max = radius * radius

    @jit
    def sample(points, d, qty, phase):
        out = np.empty(points.shape[0])
        for k in range(points.shape[0]):
            num = 0.0
            den = 0.0
            for j in range(d.pos.shape[0]):
                if d.kind[j] != 0 or (phase >= 0 and d.phase[j] != phase):
                    continue
                rx = points[k, 0] - d.pos[j, 0]
                rz = points[k, 1] - d.pos[j, 1]
                r2 = rx * rx + rz * rz
                if r2 >= r2max:
                    continue
                vw = d.mass[j] / d.rho[j] * w(np.sqrt(r2))
                if qty == 0:
                    q = d.p[j]
                elif qty == 1:
                    q = d.rho[j]
                elif qty == 2:
                    q = d.vel[j, 0]
                else:
                    q = d.vel[j, 1]
                num += vw * q
                den += vw
            out[k] = num / den if den > 0.0 else np.nan
        return out

    return sample


class ProbeSet:
    """Several point probes sampled together and written as one CSV (time in the first column)."""

    def __init__(self, specs, solver):
        self.specs = list(specs)
        self.names = [s["name"] for s in self.specs]
        self.points = np.array([s["position"] for s in self.specs], float).reshape(-1, 2)
        self.qty = [QUANTITIES.index(s.get("quantity", "pressure")) for s in self.specs]
        self.phase = [s.get("phase_index", -1) for s in self.specs]
        self.sampler = make_sampler(solver.c.w, solver.scheme.kernel.support * solver.h)
        self.rows = []

    def sample(self, solver):
        d = solver.particles.data()
        vals = [float(self.sampler(self.points[k:k + 1], d, self.qty[k], self.phase[k])[0])
                for k in range(len(self.specs))]
        self.rows.append([solver.time] + vals)
        return vals

    def write_csv(self, path):
        from .output import atomic_write_text

        lines = ["time," + ",".join(self.names)]
        lines += [",".join(f"{v:.10g}" for v in row) for row in self.rows]
        atomic_write_text(path, "\n".join(lines) + "\n")
