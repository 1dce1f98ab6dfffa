"""Where the time of a pair goes: the hand-fused multi-phase fluid pass (benchmarks/handfused.py's loop)
with the kernel's exp and the divisions swapped for cheaper stand-ins, timed in CPU time (so other
processes on the machine do not count). Not a scheme: the stand-ins are there to measure, and mode 2 is
not even a kernel (its accelerations are wrong).

    NUMBA_NUM_THREADS=1 python benchmarks/pair_cost.py [resolution]

exp_mode 0: exp(-q^2) (the renormalised Gaussian as built); 1: a 4,096-entry table with linear
interpolation; 2: a polynomial (the cost without any transcendental). recip: per-particle 1/rho and
m/rho computed once per pass instead of divisions per pair.
"""
import sys
import time

import numba
import numpy as np
from numba import njit, prange
from sphkit.jit import FASTMATH
from sphkit.validation import dam_break as db


def make(h, alpha, gravity, exp_mode, recip):
    E9 = float(np.exp(-9.0)); sig = 1.0 / (np.pi * (1.0 - 10.0 * E9)) / h**2
    fac = -2.0 * sig / h**2; inv_h2 = 1.0 / h**2
    ah, eps2 = alpha * h, (0.01 * h) ** 2; r2max = (3.0 * h) ** 2
    NT = 4096; tab = fac*np.exp(-np.linspace(0, 9.0, NT+1)); scale = NT/9.0
    @njit(parallel=True, fastmath=FASTMATH, error_model="numpy", boundscheck=False)
    def fp(pos, vel, rho, p, mass, c, kind, drho, acc, start, order, ncx, ncz, reach, invr, vol):
        n = pos.shape[0]
        for i in prange(n):
            drho[i] = 0.0; acc[i, 0] = 0.0; acc[i, 1] = 0.0
            invr[i] = 1.0 / rho[i]; vol[i] = mass[i] * invr[i]
        nb = (ncz + reach - 1) // reach
        nt = numba.get_num_threads()
        for parity in range(2):
            nbp = (nb - parity + 1) // 2
            for slot in prange(nt):
                for bb in range(slot, nbp, nt):
                    band = 2 * bb + parity
                    for cz in range(band * reach, min(band * reach + reach, ncz)):
                        for cx in range(ncx):
                            cc = cz * ncx + cx
                            lo_x = max(cx - reach, 0); hi_x = min(cx + reach, ncx - 1)
                            for ka in range(start[cc], start[cc + 1]):
                                a = order[ka]
                                fa = kind[a] == 0
                                xa = pos[a, 0]; za = pos[a, 1]; ua = vel[a, 0]; wa = vel[a, 1]
                                rho_a = rho[a]; p_a = p[a]; c_a = c[a]; m_a = mass[a]
                                if recip:
                                    v_a = vol[a]; ir_a = invr[a]
                                else:
                                    v_a = m_a / rho_a; ir_a = 1.0
                                sd = 0.0; sx = 0.0; sz = 0.0
                                for dz in range(reach + 1):
                                    rowz = cz + dz
                                    if rowz >= ncz:
                                        break
                                    row = rowz * ncx
                                    k0 = ka + 1 if dz == 0 else start[row + lo_x]
                                    for kb in range(k0, start[row + hi_x + 1]):
                                        b = order[kb]
                                        fb = kind[b] == 0
                                        if not (fa or fb):
                                            continue
                                        rx = xa - pos[b, 0]; rz = za - pos[b, 1]
                                        r2 = rx * rx + rz * rz
                                        if r2 >= r2max or r2 == 0.0:
                                            continue
                                        if exp_mode == 0:
                                            f = fac * np.exp(-r2 * inv_h2)
                                        elif exp_mode == 1:
                                            x = r2 * inv_h2 * scale
                                            k = int(x); t = x - k
                                            f = tab[k] + t * (tab[k + 1] - tab[k])
                                        else:
                                            f = fac * (1.0 - r2 * inv_h2 * (1.0 - r2 * inv_h2 * 0.5))
                                        gwx = f * rx; gwz = f * rz
                                        dvx = ua - vel[b, 0]; dvz = wa - vel[b, 1]
                                        rho_b = rho[b]; m_b = mass[b]
                                        if recip:
                                            v_b = vol[b]; ir_b = invr[b]
                                        else:
                                            v_b = m_b / rho_b
                                        dvg = dvx * gwx + dvz * gwz
                                        pp = p_a + p[b]
                                        vis = ah * (c_a + c[b]) * (dvx * rx + dvz * rz) / ((rho_a + rho_b) * (r2 + eps2))
                                        if fa:
                                            sd += rho_a * dvg * v_b
                                            if recip:
                                                s = -pp * ir_a * v_b + vis * m_b
                                            else:
                                                s = -pp / rho_a * v_b + vis * m_b
                                            sx += s * gwx; sz += s * gwz
                                        if fb:
                                            drho[b] += rho_b * dvg * v_a
                                            if recip:
                                                s = pp * ir_b * v_a - vis * m_a
                                            else:
                                                s = pp / rho_b * v_a - vis * m_a
                                            acc[b, 0] += s * gwx; acc[b, 1] += s * gwz
                                if fa:
                                    drho[a] += sd; acc[a, 0] += sx; acc[a, 1] += sz
    return fp

def main(res_dx):
    import tempfile

    sc = db.scene_for("multi", res_dx, 3.0, tempfile.mkdtemp())
    s = sc.build()
    for _ in range(20): s.step()
    p, g = s.particles, s.grid
    g.bin(p.pos)
    invr = np.empty(p.n); vol = np.empty(p.n)
    npairs = len(g.pairs(p.pos)) // 2
    print(f"{p.n} particles, {npairs} unordered pairs within 3h")
    res = {}
    for mode, rec in [(0, False), (0, True), (1, False), (1, True), (2, True)]:
        fn = make(s.h, 0.03, s.gravity, mode, rec)
        args = (p.pos, p.vel, p.rho, p.p, p.mass, p.c, p.kind, p.drho, p.acc, g.start, g.order, g.ncx, g.ncz, g.reach, invr, vol)
        fn(*args)
        out = p.acc.copy()
        best = 1e9
        for rep in range(5):
            t0 = time.process_time()
            for _ in range(10): fn(*args)
            best = min(best, (time.process_time() - t0) / 10)
        res[(mode, rec)] = out
        print(f"exp_mode {mode} recip {rec}: {best*1e3:.2f} ms/pass, {best / npairs * 1e9:.1f} ns/pair, max|dacc| vs base {np.abs(out - res[(0, False)]).max():.3g}", flush=True)
    t0 = time.process_time()
    for _ in range(10): s.c.fluid_pass(p.data(), g.data())
    print(f"composed fluid pass: {(time.process_time()-t0)/10*1e3:.2f} ms/pass")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
