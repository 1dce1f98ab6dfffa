"""Where the time of a pair goes: the hand-fused multi-phase fluid pass (benchmarks/handfused.py) with the
kernel's exp swapped for cheaper stand-ins, timed in CPU time (so other processes on the machine do not
count). Not a scheme: the stand-ins are there to measure, and "polynomial" is not even a kernel (its
accelerations are wrong).

    NUMBA_NUM_THREADS=1 python -m benchmarks.pair_cost [resolution]

exp: exp(-q^2) (the renormalised Gaussian as built); table: a 4,096-entry table with linear
interpolation; polynomial: the cost without any transcendental.
"""

import sys
import tempfile
import time

import numpy as np
from numba import njit

from benchmarks.handfused import make_handfused, run_handfused
from sphkit.jit import FASTMATH
from sphkit.validation import dam_break as db


def stand_ins(h):
    sig = 1.0 / (np.pi * (1.0 - 10.0 * np.exp(-9.0))) / h**2
    fac, inv_h2 = -2.0 * sig / h**2, 1.0 / h**2
    nt = 4096
    tab, scale = fac * np.exp(-np.linspace(0.0, 9.0, nt + 1)), nt / 9.0

    @njit(fastmath=FASTMATH, error_model="numpy")
    def table(r2):
        x = r2 * inv_h2 * scale
        k = int(x)
        return tab[k] + (x - k) * (tab[k + 1] - tab[k])

    @njit(fastmath=FASTMATH, error_model="numpy")
    def polynomial(r2):
        q2 = r2 * inv_h2
        return fac * (1.0 - q2 * (1.0 - 0.5 * q2))

    return {"exp": None, "table": table, "polynomial": polynomial}


def main(res_dx):
    s = db.scene_for("multi", res_dx, 3.0, tempfile.mkdtemp()).build()
    for _ in range(20):
        s.step()
    p, g = s.particles, s.grid
    g.bin(p.pos)
    npairs = len(g.pairs(p.pos)) // 2
    print(f"{p.n} particles, {npairs} unordered pairs within 3h")
    alpha = s.scheme.viscosity.alpha_for(s.h, s.phases[s.wall_phase].c0)
    free_slip = s.scheme.viscosity.walls == "free-slip"
    base = None
    for name, factor in stand_ins(s.h).items():
        fn = make_handfused(s.h, alpha, s.gravity, free_slip=free_slip, grad_factor=factor)
        run_handfused(s, fn)
        out = p.acc.copy()
        base = out if base is None else base
        best = np.inf
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(10):
                run_handfused(s, fn)
            best = min(best, (time.process_time() - t0) / 10)
        print(f"{name:10s}: {best * 1e3:.2f} ms/pass, {best / npairs * 1e9:.1f} ns/pair, "
              f"max|dacc| vs exp {np.abs(out - base).max():.3g}", flush=True)
    t0 = time.process_time()
    for _ in range(10):
        s.c.fluid_pass(p.data(), g.data())
    print(f"composed fluid pass: {(time.process_time() - t0) / 10 * 1e3:.2f} ms/pass")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
