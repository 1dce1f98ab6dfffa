"""The executors that own the loops (SPHinXsys' idea): plugins give per-pair and
per-particle functions, the executor gives the ``prange`` loop over particles and
the neighbour scan. Fusing happens here at build time: each call returns a new
compiled loop with the plugin functions inlined, so swapping a plugin changes
compiled code, never a branch in the loop.
"""

from __future__ import annotations

import numpy as np

from numba import prange

from .jit import pjit
from .particles import BODY, FLUID, WALL


def kind_mask(*kinds) -> int:
    m = 0
    for k in kinds:
        m |= 1 << int(k)
    return m


_ALL_KINDS = kind_mask(FLUID, WALL, BODY)


def make_interaction(pair, finalize, targets: int, sources: int, include_self: bool = False):
    """A loop over particles i of kind in ``targets``; for each, sum ``pair(i, j, rx, rz, r, d)``
    over neighbours j of kind in ``sources`` within the grid radius, then ``finalize(i, s0, s1, s2, d)``.
    The pair i == j is passed (with r = 0) only when ``include_self``."""
    tmask, smask, self_too = int(targets), int(sources), bool(include_self)
    any_source = smask == _ALL_KINDS  # compile-time constant: no per-neighbour kind test

    @pjit
    def run(d, g):
        n = d.pos.shape[0]
        for i in prange(n):
            if not ((tmask >> d.kind[i]) & 1):
                continue
            xi = d.pos[i, 0]
            zi = d.pos[i, 1]
            ci = g.cell[i]
            cz0 = ci // g.ncx
            cx0 = ci - cz0 * g.ncx
            lo_x = max(cx0 - g.reach, 0)
            hi_x = min(cx0 + g.reach, g.ncx - 1)
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for cz in range(max(cz0 - g.reach, 0), min(cz0 + g.reach + 1, g.ncz)):
                row = cz * g.ncx
                for k in range(g.start[row + lo_x], g.start[row + hi_x + 1]):
                    j = g.order[k]
                    if not any_source and not ((smask >> d.kind[j]) & 1):
                        continue
                    if j == i:
                        if self_too:
                            a0, a1, a2 = pair(i, j, 0.0, 0.0, 0.0, d)
                            s0 += a0
                            s1 += a1
                            s2 += a2
                        continue
                    rx = xi - d.pos[j, 0]
                    rz = zi - d.pos[j, 1]
                    r2 = rx * rx + rz * rz
                    if r2 >= g.r2max or r2 == 0.0:
                        continue
                    a0, a1, a2 = pair(i, j, rx, rz, np.sqrt(r2), d)
                    s0 += a0
                    s1 += a1
                    s2 += a2
            finalize(i, s0, s1, s2, d)

    return run


def make_particle_pass(fn, targets: int):
    """A loop ``fn(i, d)`` over particles of kind in ``targets``."""
    tmask = int(targets)

    @pjit
    def run(d):
        n = d.pos.shape[0]
        for i in prange(n):
            if (tmask >> d.kind[i]) & 1:
                fn(i, d)

    return run


def make_phase_select(fns):
    """Compose per-phase scalar functions ``f(x)`` into one ``f(phase, x)`` (phase an int)."""
    from .jit import jit

    if len(fns) == 1:
        f0 = fns[0]

        @jit
        def sel1(phase, x):
            return f0(x)

        return sel1
    head, rest = fns[0], make_phase_select(fns[1:])

    @jit
    def sel(phase, x):
        if phase == 0:
            return head(x)
        return rest(phase - 1, x)

    return sel
