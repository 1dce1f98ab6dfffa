"""Cell-linked list neighbour search (2D), compiled with numba.

Cells are squares of side radius / reach (reach = 2 by default: 5 x 5 cells of half the
support hold 100 dx^2 of candidates against 144 dx^2 for 3 x 3 cells of the full support),
numbered row-major (``c = cz * ncx + cx``) so that the cells of one row are contiguous in
the cell-sorted order: a pair loop scans each neighbouring row as one range.
Particles outside the grid are clamped into its edge cells (the distance check
stays exact; the health checks report them).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .jit import jit

GridData = namedtuple("GridData", ["start", "order", "cell", "x0", "z0", "inv", "ncx", "ncz", "r2max", "reach"])

_k = {}


def _kernels():
    if not _k:
        @jit
        def bin_particles(pos, x0, z0, inv, ncx, ncz, cell, start, order, cursor):
            n = pos.shape[0]
            nc = ncx * ncz
            for c in range(nc + 1):
                start[c] = 0
            for i in range(n):
                cx = int(np.floor((pos[i, 0] - x0) * inv))
                cz = int(np.floor((pos[i, 1] - z0) * inv))
                cx = min(max(cx, 0), ncx - 1)
                cz = min(max(cz, 0), ncz - 1)
                c = cz * ncx + cx
                cell[i] = c
                start[c + 1] += 1
            for c in range(nc):
                start[c + 1] += start[c]
            for c in range(nc):
                cursor[c] = start[c]
            for i in range(n):
                c = cell[i]
                order[cursor[c]] = i
                cursor[c] += 1

        @jit
        def all_pairs(pos, g):
            # every ordered pair (i, j), i != j, closer than sqrt(r2max); a test and debugging aid
            n = pos.shape[0]
            count = 0
            for sweep in range(2):
                if sweep == 1:
                    out = np.empty((count, 2), np.int64)
                    count = 0
                for i in range(n):
                    ci = g.cell[i]
                    cz0 = ci // g.ncx
                    cx0 = ci - cz0 * g.ncx
                    lo_x = max(cx0 - g.reach, 0)
                    hi_x = min(cx0 + g.reach, g.ncx - 1)
                    for cz in range(max(cz0 - g.reach, 0), min(cz0 + g.reach + 1, g.ncz)):
                        for k in range(g.start[cz * g.ncx + lo_x], g.start[cz * g.ncx + hi_x + 1]):
                            j = g.order[k]
                            if j == i:
                                continue
                            rx = pos[i, 0] - pos[j, 0]
                            rz = pos[i, 1] - pos[j, 1]
                            if rx * rx + rz * rz < g.r2max:
                                if sweep == 1:
                                    out[count, 0] = i
                                    out[count, 1] = j
                                count += 1
            return out

        _k["bin"] = bin_particles
        _k["pairs"] = all_pairs
    return _k


class CellGrid:
    """A uniform grid of cells over a box, re-binned every evaluation."""

    def __init__(self, lo, hi, radius: float, n: int, reach: int = 2):
        """Cells of side radius / reach; a particle's neighbours lie within ``reach`` cells."""
        lo = np.asarray(lo, float)
        hi = np.asarray(hi, float)
        if radius <= 0:
            raise ValueError("neighbour radius must be > 0")
        if reach < 1:
            raise ValueError("reach must be >= 1")
        self.radius = float(radius)
        self.reach = int(reach)
        size = self.radius / self.reach
        self.x0, self.z0 = float(lo[0]), float(lo[1])
        self.ncx = max(1, int(np.ceil((hi[0] - lo[0]) / size)))
        self.ncz = max(1, int(np.ceil((hi[1] - lo[1]) / size)))
        self.inv = 1.0 / size
        nc = self.ncx * self.ncz
        self.start = np.zeros(nc + 1, np.int64)
        self.cursor = np.zeros(nc, np.int64)
        self.resize(n)

    def resize(self, n):
        self.cell = np.zeros(n, np.int64)
        self.order = np.arange(n, dtype=np.int64)

    def bin(self, pos):
        _kernels()["bin"](pos, self.x0, self.z0, self.inv, self.ncx, self.ncz, self.cell, self.start,
                          self.order, self.cursor)

    def data(self) -> GridData:
        return GridData(self.start, self.order, self.cell, self.x0, self.z0, self.inv, self.ncx, self.ncz,
                        self.radius**2, self.reach)

    def pairs(self, pos):
        """All ordered pairs closer than the radius (after :meth:`bin`)."""
        return _kernels()["pairs"](pos, self.data())
