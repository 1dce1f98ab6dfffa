"""Cell-linked list neighbour search in 2D (x, z) or 3D (x, y, z), compiled with numba.

Cells are squares (cubes) of side radius / reach (reach = 2 by default: 5 x 5 cells of half the
support hold 100 dx^2 of candidates against 144 dx^2 for 3 x 3 cells of the full support),
numbered row-major (``c = (cz * ncy + cy) * ncx + cx``; in 2D ``ncy = 1``, ``c = cz * ncx + cx``) so that
the cells of one row along x are contiguous in the cell-sorted order: a pair loop scans each neighbouring
row as one range. The last axis is the vertical one. Particles outside the grid are clamped into its edge
cells (the distance check stays exact; the health checks report them).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .jit import jit
from .particles import NKINDS

GridData = namedtuple("GridData", ["start", "order", "cell", "x0", "z0", "inv", "ncx", "ncz", "r2max", "reach", "y0",
                                   "ncy", "kstart"])


_k = {}


def _bin_kernel(dim: int):
    """The binning loop of a ``dim``-D grid (the dimension a compile-time constant: the 2D loop has no y)."""
    three = dim == 3
    last = dim - 1  # the vertical axis: z

    @jit
    def bin_particles(pos, kind, x0, y0, z0, inv, ncx, ncy, ncz, cell, start, order, cursor, kstart):
        n = pos.shape[0]
        nc = ncx * ncy * ncz
        for c in range(nc + 1):
            start[c] = 0
            for k in range(kstart.shape[1]):
                kstart[c, k] = 0
        for i in range(n):
            cx = int(np.floor((pos[i, 0] - x0) * inv))
            cz = int(np.floor((pos[i, last] - z0) * inv))
            cx = min(max(cx, 0), ncx - 1)
            cz = min(max(cz, 0), ncz - 1)
            if three:
                cy = min(max(int(np.floor((pos[i, 1] - y0) * inv)), 0), ncy - 1)
                c = (cz * ncy + cy) * ncx + cx
            else:
                c = cz * ncx + cx
            cell[i] = c
            start[c + 1] += 1
            if kind[i] < 0:  # kind not given: the particle counts as every kind (no row is ever skipped)
                for k in range(kstart.shape[1]):
                    kstart[c + 1, k] += 1
            else:
                kstart[c + 1, kind[i]] += 1
        for c in range(nc):
            start[c + 1] += start[c]
            for k in range(kstart.shape[1]):
                kstart[c + 1, k] += kstart[c, k]
        for c in range(nc):
            cursor[c] = start[c]
        for i in range(n):
            c = cell[i]
            order[cursor[c]] = i
            cursor[c] += 1

    return bin_particles


def _kernels():
    if not _k:
        @jit
        def all_pairs(pos, g):
            # every ordered pair (i, j), i != j, closer than sqrt(r2max); a test and debugging aid, in 2D or 3D
            n = pos.shape[0]
            dim = pos.shape[1]
            count = 0
            for sweep in range(2):
                if sweep == 1:
                    out = np.empty((count, 2), np.int64)
                    count = 0
                for i in range(n):
                    ci = g.cell[i]
                    cx0 = ci % g.ncx
                    cy0 = (ci // g.ncx) % g.ncy
                    cz0 = ci // (g.ncx * g.ncy)
                    lo_x = max(cx0 - g.reach, 0)
                    hi_x = min(cx0 + g.reach, g.ncx - 1)
                    for cz in range(max(cz0 - g.reach, 0), min(cz0 + g.reach + 1, g.ncz)):
                        for cy in range(max(cy0 - g.reach, 0), min(cy0 + g.reach + 1, g.ncy)):
                            row = (cz * g.ncy + cy) * g.ncx
                            for k in range(g.start[row + lo_x], g.start[row + hi_x + 1]):
                                j = g.order[k]
                                if j == i:
                                    continue
                                r2 = 0.0
                                for a in range(dim):
                                    d = pos[i, a] - pos[j, a]
                                    r2 += d * d
                                if r2 < g.r2max:
                                    if sweep == 1:
                                        out[count, 0] = i
                                        out[count, 1] = j
                                    count += 1
            return out

        _k[2] = _bin_kernel(2)
        _k[3] = _bin_kernel(3)
        _k["pairs"] = all_pairs
    return _k


class CellGrid:
    """A uniform grid of cells over a box, re-binned every evaluation; the box's ``lo`` and ``hi`` have one entry
    per dimension (x, z) or (x, y, z)."""

    def __init__(self, lo, hi, radius: float, n: int, reach: int = 2):
        """Cells of side radius / reach; a particle's neighbours lie within ``reach`` cells."""
        lo = np.asarray(lo, float)
        hi = np.asarray(hi, float)
        if lo.shape != hi.shape or lo.shape[0] not in (2, 3):
            raise ValueError(f"grid box: lo {lo.tolist()} and hi {hi.tolist()} must both have 2 or 3 coordinates")
        if radius <= 0:
            raise ValueError("neighbour radius must be > 0")
        if reach < 1:
            raise ValueError("reach must be >= 1")
        self.dim = lo.shape[0]
        self.radius = float(radius)
        self.reach = int(reach)
        size = self.radius / self.reach

        def cells(a):
            return max(1, int(np.ceil((hi[a] - lo[a]) / size)))

        self.x0, self.z0 = float(lo[0]), float(lo[-1])
        self.ncx, self.ncz = cells(0), cells(self.dim - 1)
        self.y0, self.ncy = (float(lo[1]), cells(1)) if self.dim == 3 else (0.0, 1)
        self.inv = 1.0 / size
        nc = self.ncx * self.ncy * self.ncz
        self.start = np.zeros(nc + 1, np.int64)
        self.kstart = np.zeros((nc + 1, NKINDS), np.int32)  # counts: half the bytes of int64
        self.cursor = np.zeros(nc, np.int64)
        self.resize(n)

    def resize(self, n):
        self.cell = np.zeros(n, np.int64)
        self.order = np.arange(n, dtype=np.int64)
        self._anykind = np.full(n, -1, np.int64)

    def bin(self, pos, kind=None):
        """Bin ``pos``; with ``kind`` (each particle's kind) the grid also counts each kind per cell
        (``kstart``: the counts of the cells before c, the pair loops skip a row holding no source)."""
        if pos.shape[1] != self.dim:
            raise ValueError(f"positions of {pos.shape[1]} coordinates binned on a {self.dim}D grid")
        if kind is None:
            if len(self._anykind) != len(pos):
                self._anykind = np.full(len(pos), -1, np.int64)
            kind = self._anykind
        _kernels()[self.dim](pos, kind, self.x0, self.y0, self.z0, self.inv, self.ncx, self.ncy, self.ncz, self.cell,
                          self.start, self.order, self.cursor, self.kstart)

    def data(self) -> GridData:
        """The grid for the compiled loops: cell offsets ``start``, the cell-sorted ``order``, each particle's
        ``cell``, the geometry, and ``kstart`` (nc + 1, NKINDS), the particles of each kind before each cell."""
        return GridData(self.start, self.order, self.cell, self.x0, self.z0, self.inv, self.ncx, self.ncz,
                        self.radius**2, self.reach, self.y0, self.ncy, self.kstart)

    def pairs(self, pos):
        """All ordered pairs closer than the radius (after :meth:`bin`)."""
        return _kernels()["pairs"](pos, self.data())
