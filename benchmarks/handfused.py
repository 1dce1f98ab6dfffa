"""A hand-fused reference: the paper's multi-phase fluid pass (Eqs 8, 9, 11 with the renormalised
Gaussian) written once as a single numba kernel, against which the composed scheme is timed."""

import numpy as np
from numba import njit, prange

from sphkit.jit import FASTMATH


def make_handfused(h, alpha, gravity):
    E9 = float(np.exp(-9.0))
    sig = 1.0 / (np.pi * (1.0 - 10.0 * E9)) / h**2
    sigd = sig / h
    inv_h = 1.0 / h
    ah, eps2 = alpha * h, (0.01 * h) ** 2
    r2max = (3.0 * h) ** 2
    gx, gz = float(gravity[0]), float(gravity[1])

    @njit(parallel=True, fastmath=FASTMATH, error_model="numpy")
    def fluid_pass(pos, vel, rho, p, mass, c, kind, drho, acc, start, order, cell, ncx, ncz, reach):
        n = pos.shape[0]
        for i in prange(n):
            if kind[i] != 0:
                continue
            xi, zi = pos[i, 0], pos[i, 1]
            ui, wi = vel[i, 0], vel[i, 1]
            rho_i, p_i, c_i = rho[i], p[i], c[i]
            inv_rho_i = 1.0 / rho_i
            ci = cell[i]
            cz0 = ci // ncx
            cx0 = ci - cz0 * ncx
            lo_x = max(cx0 - reach, 0)
            hi_x = min(cx0 + reach, ncx - 1)
            sd = 0.0
            sx = 0.0
            sz = 0.0
            for cz in range(max(cz0 - reach, 0), min(cz0 + reach + 1, ncz)):
                row = cz * ncx
                for k in range(start[row + lo_x], start[row + hi_x + 1]):
                    j = order[k]
                    rx = xi - pos[j, 0]
                    rz = zi - pos[j, 1]
                    r2 = rx * rx + rz * rz
                    if r2 >= r2max or r2 == 0.0:
                        continue
                    r = np.sqrt(r2)
                    q = r * inv_h
                    f = sigd * (-2.0 * q * np.exp(-q * q)) / r
                    gwx = f * rx
                    gwz = f * rz
                    dvx = ui - vel[j, 0]
                    dvz = wi - vel[j, 1]
                    vj = mass[j] / rho[j]
                    sd += rho_i * (dvx * gwx + dvz * gwz) * vj
                    vr = dvx * rx + dvz * rz
                    s = -(p_i + p[j]) * inv_rho_i * vj + ah * mass[j] * (c_i + c[j]) / (rho_i + rho[j]) * vr / (r2 + eps2)
                    sx += s * gwx
                    sz += s * gwz
            drho[i] = sd
            acc[i, 0] = sx + gx
            acc[i, 1] = sz + gz

    return fluid_pass


def run_handfused(solver, fn):
    p, g = solver.particles, solver.grid
    fn(p.pos, p.vel, p.rho, p.p, p.mass, p.c, p.kind, p.drho, p.acc, g.start, g.order, g.cell, g.ncx, g.ncz, g.reach)
