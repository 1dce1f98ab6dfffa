"""The executors that own the loops (SPHinXsys' idea): plugins give per-pair and
per-particle functions, the executor gives the ``prange`` loop over particles and
the neighbour scan. Fusing happens here at build time: each call returns a new
compiled loop with the plugin functions inlined, so swapping a plugin changes
compiled code, never a branch in the loop.

Each pair loop comes in two forms (:data:`LOOP_FORMS`, a compile-time constant of the loop, so each form
is its own machine code), which sum the same terms in the same order:

``buffer``
    a particle's neighbours are found first: a scan of the candidate cells writes each candidate's index,
    r_ij and r^2 into a buffer and advances the count by the cut-off test as a number (no branch), then the
    terms run over the buffer;
``branch``
    the terms run inside the scan, behind a branch on the cut-off test.

About half the candidates lie outside the support. On a lattice the branch predicts perfectly and the
branching form saves the buffer's stores and loads; in a developed flow the test is a coin toss per
candidate and the buffered form avoids the mispredictions (docs/performance.md measures both,
``python -m benchmarks.developed_flow``). ``scheme.loop = "auto"`` lets the run time both on its own
particles and keep the faster (:class:`sphkit.passes.LoopChoice`).

Both loops read the grid's count of each particle kind per cell (``kstart``) and do not scan a row of cells that
holds none of the kinds a particle's partners must have: the gathering loop's sources; in the symmetric loop, for a
particle that is a source only (a wall particle of the rates pass), the targets. In a closed 3D tank the wall
particles far from the water then cost a few row counts each, not a stencil scan; the sums are unchanged (the
rows skipped hold no term).
"""

from __future__ import annotations

import numba
import numpy as np

from numba import prange

from .jit import jit, pjit
from .particles import BODY, FLUID, NKINDS, WALL
from .vec import vaccumulate_from, vadd, vcomponents, vneg, vzero


def kind_mask(*kinds) -> int:
    m = 0
    for k in kinds:
        m |= 1 << int(k)
    return m


ALL_KINDS = (FLUID, WALL, BODY)
_ALL_KINDS = kind_mask(*ALL_KINDS)



@jit
def _max_count(start):
    """The most particles in one cell of a grid's ``start`` offsets."""
    most = 0
    for c in range(start.shape[0] - 1):
        most = max(most, start[c + 1] - start[c])
    return most


#: the gather loop's particles are dealt out in this many chunks (each with its own neighbour buffers)
_CHUNKS = 128
#: the forms of a pair loop (the module docstring)
LOOP_FORMS = ("buffer", "branch")


def _check_dim(dim):
    if dim not in (2, 3):
        raise ValueError(f"dimension {dim!r}; allowed: 2, 3")
    return dim


def _check_form(form):
    if form not in LOOP_FORMS:
        raise ValueError(f"loop form {form!r}; allowed: {', '.join(map(repr, LOOP_FORMS))}")
    return form == "buffer"


def make_interaction(pair, finalize, targets: int, sources: int, include_self: bool = False, form: str = "buffer",
                     dim: int = 2):
    """A loop over particles i of kind in ``targets``; for each, sum ``pair(i, j, r_ij, r, d) -> (a0, a)``
    over neighbours j of kind in ``sources`` within the grid radius, then ``finalize(i, s0, s, d)``; r_ij and the
    vector parts are tuples of ``dim`` numbers (:mod:`sphkit.vec`). The pair i == j is passed (with r = 0) only
    when ``include_self``. ``form``: one of :data:`LOOP_FORMS`."""
    tmask, smask, self_too = int(targets), int(sources), bool(include_self)
    buffered = _check_form(form)
    three = _check_dim(dim) == 3  # compile-time constants: the 2D loop has no y
    last = dim - 1
    like = (0.0,) * dim
    any_source = smask == _ALL_KINDS  # compile-time constant: no per-neighbour kind test
    span = 2 if three else 1  # the stencil's extent in cells is (2 reach + 1)^dim

    @pjit
    def run(d, g):
        n = d.pos.shape[0]
        ncy = g.ncy if three else 1
        cap = (2 * g.reach + 1) ** (span + 1) * _max_count(g.start) if buffered else 1  # candidates of one particle
        chunk = (n + _CHUNKS - 1) // _CHUNKS
        for t in prange(_CHUNKS):
            # the neighbours of one particle first, then the terms in a loop free of the cut-off branch
            nbr = np.empty(cap, np.int64)
            nrx = np.empty(cap)
            nry = np.empty(cap if three else 1)
            nrz = np.empty(cap)
            nr2 = np.empty(cap)
            for i in range(t * chunk, min(n, t * chunk + chunk)):
                if not ((tmask >> d.kind[i]) & 1):
                    continue
                xi = d.pos[i, 0]
                yi = d.pos[i, 1] if three else 0.0
                zi = d.pos[i, last]
                ci = g.cell[i]
                if three:
                    layer = g.ncx * g.ncy
                    cz0 = ci // layer
                    cy0 = (ci - cz0 * layer) // g.ncx
                    cx0 = ci - cz0 * layer - cy0 * g.ncx
                else:
                    cz0 = ci // g.ncx
                    cy0 = 0
                    cx0 = ci - cz0 * g.ncx
                lo_x = max(cx0 - g.reach, 0)
                hi_x = min(cx0 + g.reach, g.ncx - 1)
                m = 0
                s0 = 0.0
                sv = vzero(like)
                # in 2D one row per layer: the bounds are compile-time constants and the loop over y vanishes
                y_lo = max(cy0 - g.reach, 0) if three else 0
                y_hi = min(cy0 + g.reach + 1, g.ncy) if three else 1
                for cz in range(max(cz0 - g.reach, 0), min(cz0 + g.reach + 1, g.ncz)):
                    for cy in range(y_lo, y_hi):
                        row = (cz * ncy + cy) * g.ncx
                        if not any_source:  # a row with no source particle is not scanned (a dry wall's rows)
                            held = 0
                            for kk in range(NKINDS):
                                if (smask >> kk) & 1:
                                    held += g.kstart[row + hi_x + 1, kk] - g.kstart[row + lo_x, kk]
                            if held == 0:
                                continue
                        for k in range(g.start[row + lo_x], g.start[row + hi_x + 1]):
                            j = g.order[k]
                            if not any_source and not ((smask >> d.kind[j]) & 1):
                                continue  # kinds come in patches (a wall's rows): a branch that predicts well
                            rx = xi - d.pos[j, 0]
                            rz = zi - d.pos[j, last]
                            if three:
                                ry = yi - d.pos[j, 1]
                                r2 = rx * rx + ry * ry + rz * rz
                            else:
                                ry = 0.0
                                r2 = rx * rx + rz * rz
                            # a coincident pair (r = 0) is skipped, the pair i == i kept with include_self
                            inside = (r2 < g.r2max) & (((j != i) & (r2 > 0.0)) | ((j == i) & self_too))
                            if buffered:
                                nbr[m] = j
                                nrx[m] = rx
                                if three:
                                    nry[m] = ry
                                nrz[m] = rz
                                nr2[m] = r2
                                m += inside  # the cut-off without a branch
                            elif inside:
                                a0, av = pair(i, j, vcomponents(rx, ry, rz, like), np.sqrt(r2), d)
                                s0 += a0
                                sv = vadd(sv, av)
                for q in range(m):
                    j = nbr[q]
                    ry = nry[q] if three else 0.0
                    a0, av = pair(i, j, vcomponents(nrx[q], ry, nrz[q], like), np.sqrt(nr2[q]), d)
                    s0 += a0
                    sv = vadd(sv, av)
                finalize(i, s0, sv, d)

    return run


def make_symmetric_interaction(pair, pair_both, finalize, targets: int, sources: int, form: str = "buffer",
                               dim: int = 2):
    """Like :func:`make_interaction` (same ``pair`` and ``finalize``, same sums up to rounding),
    but each unordered pair is found once, over a half stencil, and both directions are
    evaluated there: ``pair_both(a, b, r_ab, r, d) -> (a0, a, b0, b)`` when each is a
    target and the other a source (it shares what the two directions have in common: the kernel
    gradient, the distance), else ``pair(a, b, ...)`` or ``pair(b, a, -r_ab, ...)``. The
    neighbour scan is halved.

    The half stencil of a particle in cell (cx, cy, cz): the later particles of its own row's cells, the rows
    cy + 1 .. cy + reach of its layer, and every row of the layers cz + 1 .. cz + reach (in 2D, one row per
    layer). Threads: cell layers are taken in bands of ``reach`` layers; a band writes to its own layers and
    the ``reach`` layers above, so the even bands run in parallel, then the odd ones, and no
    two threads touch the same particle. Bands are dealt to the threads round-robin (a static
    contiguous split would give one thread all the water of a single-phase tank), and the
    order of every sum is fixed by the grid alone: the result does not depend on the number
    of threads. ``d.sums`` (n x (1 + dim)) is the scratch for the sums. ``form``: one of :data:`LOOP_FORMS`.
    """
    tmask, smask = int(targets), int(sources)
    any_source = smask == _ALL_KINDS
    buffered = _check_form(form)
    three = _check_dim(dim) == 3
    last = dim - 1
    like = (0.0,) * dim
    span = 2 if three else 1

    @pjit
    def zero(d):
        sums = d.sums
        for i in prange(d.pos.shape[0]):
            for k in range(dim + 1):
                sums[i, k] = 0.0

    @pjit
    def finish(d):
        sums = d.sums
        for i in prange(d.pos.shape[0]):
            if (tmask >> d.kind[i]) & 1:
                if three:
                    finalize(i, sums[i, 0], (sums[i, 1], sums[i, 2], sums[i, 3]), d)
                else:
                    finalize(i, sums[i, 0], (sums[i, 1], sums[i, 2]), d)

    @pjit
    def run(d, g, nt):
        sums = d.sums
        reach = g.reach
        ncx = g.ncx
        ncy = g.ncy if three else 1  # a compile-time 1 in 2D: the loops over y vanish
        ncz = g.ncz
        nb = (ncz + reach - 1) // reach
        # candidates of one particle: (reach + 1) (2 reach + 1)^(dim - 1) cells
        cap = (reach + 1) * (2 * reach + 1) ** span * _max_count(g.start) if buffered else 1
        for parity in range(2):
            nbp = (nb - parity + 1) // 2
            for slot in prange(nt):  # band b goes to slot b % nt: balanced where fluid fills only part
                # the neighbours of one particle, found first: the pair terms then run in a loop with no
                # unpredictable branch (in a disordered flow the cut-off test is a coin toss per candidate)
                nbr = np.empty(cap, np.int64)
                nrx = np.empty(cap)
                nry = np.empty(cap if three else 1)
                nrz = np.empty(cap)
                nr2 = np.empty(cap)
                for b in range(slot, nbp, nt):
                    band = 2 * b + parity
                    for cz in range(band * reach, min(band * reach + reach, ncz)):
                        for cy in range(ncy):
                            for cx in range(ncx):
                                c = (cz * ncy + cy) * ncx + cx
                                lo_x = max(cx - reach, 0)
                                hi_x = min(cx + reach, ncx - 1)
                                for ka in range(g.start[c], g.start[c + 1]):
                                    a = g.order[ka]
                                    ta = (tmask >> d.kind[a]) & 1
                                    sa = any_source or ((smask >> d.kind[a]) & 1)
                                    if not (ta or sa):
                                        continue
                                    # the kinds a partner of a must have to count (a wall that is a source only
                                    # needs targets): a row holding none of them is not scanned (a dry wall's rows)
                                    need = (smask if ta else 0) | (tmask if sa else 0)
                                    sparse = need != _ALL_KINDS
                                    xa = d.pos[a, 0]
                                    ya = d.pos[a, 1] if three else 0.0
                                    za = d.pos[a, last]
                                    m = 0
                                    s0 = 0.0
                                    sv = vzero(like)
                                    for dz in range(reach + 1):
                                        rowz = cz + dz
                                        if rowz >= ncz:
                                            break
                                        # the rows of this layer: in 2D the one; in 3D cy .. cy + reach of the own
                                        # layer and cy - reach .. cy + reach of the layers above
                                        y_lo = max(cy - reach, 0) if (three and dz > 0) else cy
                                        y_hi = min(cy + reach, ncy - 1) if three else cy
                                        for rowy in range(y_lo, y_hi + 1):
                                            row = (rowz * ncy + rowy) * ncx
                                            if sparse:
                                                held = 0
                                                for kk in range(NKINDS):
                                                    if (need >> kk) & 1:
                                                        held += g.kstart[row + hi_x + 1, kk] - g.kstart[row + lo_x, kk]
                                                if held == 0:
                                                    continue
                                            k0 = ka + 1 if (dz == 0 and rowy == cy) else g.start[row + lo_x]
                                            for kb in range(k0, g.start[row + hi_x + 1]):
                                                b2 = g.order[kb]
                                                rx = xa - d.pos[b2, 0]
                                                rz = za - d.pos[b2, last]
                                                if three:
                                                    ry = ya - d.pos[b2, 1]
                                                    r2 = rx * rx + ry * ry + rz * rz
                                                else:
                                                    ry = 0.0
                                                    r2 = rx * rx + rz * rz
                                                if any_source:
                                                    inside = (r2 < g.r2max) & (r2 > 0.0)
                                                else:
                                                    tb = (tmask >> d.kind[b2]) & 1
                                                    sb = (smask >> d.kind[b2]) & 1
                                                    inside = (r2 < g.r2max) & (r2 > 0.0) & (((ta & sb) | (tb & sa)) != 0)
                                                if buffered:
                                                    nbr[m] = b2
                                                    nrx[m] = rx
                                                    if three:
                                                        nry[m] = ry
                                                    nrz[m] = rz
                                                    nr2[m] = r2
                                                    m += inside
                                                elif inside:
                                                    # the buffer loop's body below, written out again: as one helper
                                                    # called from both places LLVM left the terms out of line (the
                                                    # rates pass 4-6x slower); written here, numba prunes the form
                                                    # not compiled
                                                    r = np.sqrt(r2)
                                                    rv = vcomponents(rx, ry, rz, like)
                                                    tb = (tmask >> d.kind[b2]) & 1
                                                    sb = any_source or ((smask >> d.kind[b2]) & 1)
                                                    use_a = ta and sb
                                                    use_b = tb and sa
                                                    if use_a and use_b:
                                                        a0, av, b0, bv = pair_both(a, b2, rv, r, d)
                                                        s0 += a0
                                                        sv = vadd(sv, av)
                                                        sums[b2, 0] += b0
                                                        vaccumulate_from(sums, b2, 1, bv)
                                                    elif use_a:
                                                        a0, av = pair(a, b2, rv, r, d)
                                                        s0 += a0
                                                        sv = vadd(sv, av)
                                                    elif use_b:
                                                        b0, bv = pair(b2, a, vneg(rv), r, d)
                                                        sums[b2, 0] += b0
                                                        vaccumulate_from(sums, b2, 1, bv)
                                    for q in range(m):
                                        b2 = nbr[q]
                                        ry = nry[q] if three else 0.0
                                        rv = vcomponents(nrx[q], ry, nrz[q], like)
                                        r = np.sqrt(nr2[q])
                                        tb = (tmask >> d.kind[b2]) & 1
                                        sb = any_source or ((smask >> d.kind[b2]) & 1)
                                        use_a = ta and sb
                                        use_b = tb and sa
                                        if use_a and use_b:
                                            a0, av, b0, bv = pair_both(a, b2, rv, r, d)
                                            s0 += a0
                                            sv = vadd(sv, av)
                                            sums[b2, 0] += b0
                                            vaccumulate_from(sums, b2, 1, bv)
                                        elif use_a:
                                            a0, av = pair(a, b2, rv, r, d)
                                            s0 += a0
                                            sv = vadd(sv, av)
                                        elif use_b:
                                            b0, bv = pair(b2, a, vneg(rv), r, d)
                                            sums[b2, 0] += b0
                                            vaccumulate_from(sums, b2, 1, bv)
                                    sums[a, 0] += s0
                                    vaccumulate_from(sums, a, 1, sv)

    return _Banded(zero, run, finish)


class _Banded:
    """Zeroes the sums, runs the banded loop over ``numba.get_num_threads()`` slots (passed in: read
    inside the compiled loop it would keep the loop out of the disk cache), then finalizes."""

    def __init__(self, zero, fn, finish):
        self.zero, self.fn, self.finish = zero, fn, finish

    def __call__(self, d, g):
        self.zero(d)
        self.fn(d, g, numba.get_num_threads())
        self.finish(d)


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
