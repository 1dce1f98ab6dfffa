"""Why a developed flow ran slower per pair than the lattice: the paper's rates pass timed on the same
particles in states that differ in one thing at a time.

    NUMBA_NUM_THREADS=1 python -m benchmarks.developed_flow VTU [resolution] [variant]

VTU: a snapshot of the dam break (variant: ``multi``, the default, or ``single``) at the same resolution (any
scheme: only positions, velocities and densities are taken, matched by particle id), e.g. a ``sphkit validate
dam-break`` run's snapshot at t* = 3. States, each re-sorted by cell as the solver does, unless said:

lattice              the scene at t = 0;
lattice + velocity   the lattice with the snapshot's velocities (the branch of the viscosity on v.r);
developed            the snapshot's positions, velocities and densities;
developed, unsorted  the same, in the lattice's array order (the memory order a run has between re-sorts
                     is in between);
developed, shuffled cells  the developed state with the particles of each cell in random order.

For each: ms per rates pass (CPU time, best of 5 x 10), unordered pairs within the support, candidate pairs
scanned, ns per pair, the walls pass and one whole evaluation (neighbours, pressures, walls, rates). Measures
and prints; asserts nothing.
"""

from __future__ import annotations

import sys
import tempfile

import numpy as np

from benchmarks import best_cpu_time
from sphkit_plugins.cases import dam_break as db


def _candidates(g):
    """Candidate pairs the banded loop scans: each unordered pair of the half stencil once."""
    r = g.reach
    c = np.diff(g.start).reshape(g.ncz, g.ncx).astype(np.int64)
    pad = np.zeros((g.ncz + r, g.ncx + 2 * r), np.int64)
    pad[: g.ncz, r: r + g.ncx] = c
    total = int((c * (c - 1) // 2).sum())  # within a cell
    for dz in range(r + 1):
        for dx_ in range(-r, r + 1):
            if dz == 0 and dx_ <= 0:
                continue
            total += int((c * pad[dz: dz + g.ncz, r + dx_: r + dx_ + g.ncx]).sum())
    return total


def main(vtu, res=40, variant="multi", overrides=None):
    import meshio

    s = db.scene_for(variant, res, 3.0, tempfile.mkdtemp(), overrides).build()
    p = s.particles
    lattice = p.state()
    m = meshio.read(vtu)
    ids = np.asarray(m.point_data["id"]).astype(np.int64)
    if len(ids) != p.n:
        raise SystemExit(f"{vtu}: {len(ids)} particles, the scene at h_w/dx = {res} has {p.n}")
    by_id = np.empty(p.n, np.int64)
    by_id[ids] = np.arange(p.n)
    snap_pos = np.asarray(m.points)[:, :2]
    snap_vel = np.asarray(m.point_data["velocity"])[:, :2]
    snap_rho = np.asarray(m.point_data["density"])

    def set_state(pos=False, vel=False, rho=False, sort=True, shuffle=False):
        p.load(lattice)
        k = by_id[p.ids]
        fl = p.kind == 0
        if pos:
            p.pos[fl] = snap_pos[k[fl]]
        if vel:
            p.vel[fl] = snap_vel[k[fl]]
        if rho:
            p.rho[fl] = snap_rho[k[fl]]
        if sort:
            s.sort()
        if shuffle:
            s.grid.bin(p.pos, p.kind)
            order = s.grid.order.copy()
            rng = np.random.default_rng(1)
            for c in range(len(s.grid.start) - 1):
                a, b = s.grid.start[c], s.grid.start[c + 1]
                if b - a > 1:
                    order[a:b] = rng.permutation(order[a:b])
            p.permute(order)
        d, g = s.prepare()
        return d, g

    states = [("lattice", {}), ("lattice + velocity", {"vel": True}),
              ("developed", {"pos": True, "vel": True, "rho": True}),
              ("developed, zero velocity", {"pos": True, "rho": True}),
              ("developed, unsorted", {"pos": True, "vel": True, "rho": True, "sort": False}),
              ("developed, shuffled cells", {"pos": True, "vel": True, "rho": True, "shuffle": True})]
    base = None
    print(f"{variant}: {p.n} particles, h_w/dx = {res}; {vtu}")
    print(f"{'state':28s} {'ms/pass':>8s} {'pairs':>9s} {'candidates':>10s} {'ns/pair':>8s} {'ns/cand':>8s}"
          f" {'rel. per pair':>13s} {'walls ms':>8s} {'evaluation ms':>13s}")
    for label, kw in states:
        d, g = set_state(**kw)
        rates = s.pipeline["rates"]
        rates(d, g)
        t = best_cpu_time(lambda: rates(d, g))
        walls = s.pipeline["walls"]
        tw = best_cpu_time(lambda: walls(d, g))
        te = best_cpu_time(s.evaluate, reps=3, inner=5)
        pairs = len(s.grid.pairs(p.pos)) // 2
        cand = _candidates(g)
        per = t / pairs * 1e9
        base = base or per
        print(f"{label:28s} {t * 1e3:8.2f} {pairs:9d} {cand:10d} {per:8.2f} {t / cand * 1e9:8.2f} "
              f"{per / base:13.3f} {tw * 1e3:8.2f} {te * 1e3:13.2f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 40, sys.argv[3] if len(sys.argv) > 3 else "multi")
