"""delta-SPH density diffusion with the renormalised density gradient (Antuono et al. 2010; Marrone et al. 2011).

Antuono, Colagrossi, Marrone & Molteni 2010, Comput. Phys. Commun. 181, 532; the delta-SPH of Marrone et al.
2011, Comput. Methods Appl. Mech. Eng. 200, 1526 (delta = 0.1):
    drho_i/dt += delta h c0 sum_j psi_ij . grad_i W_ij V_j
    psi_ij = 2 (rho_j - rho_i) (x_j - x_i) / |x_j - x_i|^2 - (<grad rho>^L_i + <grad rho>^L_j)
    <grad rho>^L_i = sum_j (rho_j - rho_i) L_i grad_i W_ij V_j,   L_i = [sum_j (x_j - x_i) (x) grad_i W_ij V_j]^-1
The renormalised gradient is exact for a linear density field on any stencil, so a hydrostatic density field
gives psi_ij . grad_i W_ij = 0 pair by pair (also at the free surface and next to walls): only the noise is
diffused. One pre-pass, ``delta-renormalisation``: its three sums are L_i, and its pair term also adds the
raw gradient sum_j (rho_j - rho_i) grad_i W_ij V_j into i's own two extra fields (zeroed by the particle pass
``delta-clear`` before it); its writer inverts L_i (kept as L_i^-1 in three extra fields) and renormalises the
gradient in place. Then the term in the rates pass reads both particles' gradients. (One pair pass for both
sums: a pair pass costs mostly its neighbour scan.)
Multi-phase: every sum runs within one phase (Hammani et al. 2020, Comput. Methods Appl. Mech. Eng. 368), and
over fluid particles only unless ``walls`` is set: then wall and body particles of the wall phase count as
neighbours with the density the boundary model gives them (Adami's extrapolated state stands in for the ghost
particles of Antuono et al.). Where det L_i (L of a full lattice stencil is ~ the identity) is below ``min_det``
(a particle with a few neighbours: a splash), the gradient is the plain SPH one (L_i = I).
"""

import numpy as np
from pydantic import Field

from sphkit.jit import jit
from sphkit.particles import BODY, FLUID, WALL
from sphkit.passes import RATES, Contribution, PassSpec
from sphkit.vec import vaccumulate_from, vadd, vcomponents, vdot, vrow_from, vscale, vzero

from .density_diffusion_molteni2009 import DensityDiffusion

FIELDS = ("delta_Linv_xx", "delta_Linv_xz", "delta_Linv_zz", "delta_grad_x", "delta_grad_z")
#: in 3D: the six entries of the symmetric L_i^-1 (the moments' sums before the inversion), the gradient's three
FIELDS_3D = ("delta_Linv_xx", "delta_Linv_xy", "delta_Linv_xz", "delta_Linv_yy", "delta_Linv_yz", "delta_Linv_zz",
             "delta_grad_x", "delta_grad_y", "delta_grad_z")


def _pre_passes(walls):
    clear = PassSpec("delta-clear", "particle", targets=(FLUID,), stage="pre-rates", timer="diffusion")
    sums = PassSpec("delta-renormalisation", "pair", targets=(FLUID,),
                    sources=(FLUID, WALL, BODY) if walls else (FLUID,), stage="pre-rates", timer="diffusion")
    return clear, sums


class DensityDiffusionAntuono2010(DensityDiffusion):
    """delta-SPH: density diffusion that leaves a hydrostatic field alone."""

    name = "delta-antuono"
    reference = "Antuono et al. 2010, Comput Phys Commun 181; Marrone et al. 2011 (delta = 0.1); Hammani et al. 2020"
    min_det: float = Field(1e-2, gt=0.0, lt=1.0, description="below this det L_i (a full stencil: ~1) the density "
                                                             "gradient is not renormalised [-]")
    walls: bool = Field(False, description="count wall and body particles (with the boundary model's density) in "
                                           "every sum; false: fluid neighbours only")

    def extra_fields(self, dim=2):
        return FIELDS if dim == 2 else FIELDS_3D

    def make_pair(self, h):
        """The rates-pass pair term given both particles' renormalised gradients g_i, g_j."""
        dh = float(self.delta) * float(h)

        @jit
        def diffusion(c_i, rho_i, rho_j, m_j, rv, r2, gw, gi, gj):  # vectors of the scene's dimension
            psi_gw = -2.0 * (rho_j - rho_i) * vdot(rv, gw) / r2 - vdot(vadd(gi, gj), gw)
            return dh * c_i * psi_gw * (m_j / rho_j)

        return diffusion

    def make(self, ctx):
        dim = int(ctx.dim)
        three = dim == 3  # a compile-time constant: the 2D code is the plane's
        fields = self.extra_fields(dim)
        nl = len(fields) - dim  # L^-1's entries, then the gradient's dim
        kl, kg = ctx.field_index(fields[0]), ctx.field_index(fields[nl])
        walls = bool(self.walls)
        clear, sums = _pre_passes(walls)
        min_det = float(self.min_det)
        diffusion = self.make_pair(ctx.h)

        @jit
        def zero(i, d):
            for k in range(dim):
                d.extra[i, kg + k] = 0.0
            if three:  # the moments are summed into L's fields
                for k in range(nl):
                    d.extra[i, kl + k] = 0.0

        @jit
        def moments(i, j, rv, r, r2, gw, d):
            v = d.mass[j] / d.rho[j]
            s = (d.rho[j] - d.rho[i]) * v  # the raw gradient, into i's own fields (race-free: a gathering pass)
            e = d.extra
            vaccumulate_from(e, i, kg, vscale(s, gw))
            # (x_j - x_i) (x) grad_i W_ij V_j, symmetric for a radial kernel
            if three:
                rx, ry, rz = rv
                gx, gy, gz = gw
                e[i, kl] += -rx * gx * v
                e[i, kl + 1] += -0.5 * (rx * gy + ry * gx) * v
                e[i, kl + 2] += -0.5 * (rx * gz + rz * gx) * v
                e[i, kl + 3] += -ry * gy * v
                e[i, kl + 4] += -0.5 * (ry * gz + rz * gy) * v
                e[i, kl + 5] += -rz * gz * v
                return 0.0, vzero(rv)
            rx, rz = rv[0], rv[-1]
            gwx, gwz = gw[0], gw[-1]
            return -rx * gwx * v, vcomponents(-0.5 * (rx * gwz + rz * gwx) * v, 0.0, -rz * gwz * v, rv)

        @jit
        def renormalise(i, a, bc, d):
            e = d.extra
            if three:
                lxx, lxy, lxz, lyy, lyz, lzz = (e[i, kl], e[i, kl + 1], e[i, kl + 2], e[i, kl + 3], e[i, kl + 4],
                                                e[i, kl + 5])
                cxx = lyy * lzz - lyz * lyz  # the cofactors of the symmetric L
                cxy = lxz * lyz - lxy * lzz
                cxz = lxy * lyz - lxz * lyy
                det = lxx * cxx + lxy * cxy + lxz * cxz
                if det > min_det:
                    ixx, ixy, ixz = cxx / det, cxy / det, cxz / det
                    iyy = (lxx * lzz - lxz * lxz) / det
                    iyz = (lxy * lxz - lxx * lyz) / det
                    izz = (lxx * lyy - lxy * lxy) / det
                else:
                    ixx, ixy, ixz, iyy, iyz, izz = 1.0, 0.0, 0.0, 1.0, 0.0, 1.0
                e[i, kl], e[i, kl + 1], e[i, kl + 2] = ixx, ixy, ixz
                e[i, kl + 3], e[i, kl + 4], e[i, kl + 5] = iyy, iyz, izz
                gx, gy, gz = e[i, kg], e[i, kg + 1], e[i, kg + 2]
                e[i, kg] = ixx * gx + ixy * gy + ixz * gz
                e[i, kg + 1] = ixy * gx + iyy * gy + iyz * gz
                e[i, kg + 2] = ixz * gx + iyz * gy + izz * gz
                return
            b, c = bc[0], bc[-1]
            det = a * c - b * b
            if det > min_det:
                lxx, lxz, lzz = c / det, -b / det, a / det
            else:
                lxx, lxz, lzz = 1.0, 0.0, 1.0
            e[i, kl] = lxx
            e[i, kl + 1] = lxz
            e[i, kl + 2] = lzz
            gx = e[i, kg]
            gz = e[i, kg + 1]
            e[i, kg] = lxx * gx + lxz * gz
            e[i, kg + 1] = lxz * gx + lzz * gz

        @jit
        def term(i, j, rv, r, r2, gw, d):
            e = d.extra
            gi = vrow_from(e, i, kg, rv)
            if walls and d.kind[j] != FLUID:  # a wall particle has no gradient of its own: i's stands in
                return diffusion(d.c[i], d.rho[i], d.rho[j], d.mass[j], rv, r2, gw, gi, gi), vzero(rv)
            return diffusion(d.c[i], d.rho[i], d.rho[j], d.mass[j], rv, r2, gw, gi, vrow_from(e, j, kg, rv)), vzero(rv)

        n = self.name
        src = None if walls else (FLUID,)
        return [Contribution(clear, particle=zero, label=n, writes=fields[nl:] + (fields[:nl] if three else ())),
                Contribution(sums, pair=moments, finalize=renormalise, pairs="same-phase", label=n,
                             reads=("mass", "rho"), writes=() if three else fields[:nl],
                             updates=(fields if three else fields[nl:])),
                # a wall neighbour's gradient is i's own: the gradients read are the fluid's
                # cost: the delta-SPH rates pass 22.7 ms/step against the paper's ~17 (h_w/dx = 40, 1 thread;
                # docs/performance.md, "delta-SPH"): a third of a rates pass more
                Contribution(RATES, pair=term, sources=src, pairs="same-phase", label=n,
                             reads=("rho", "mass", "c") + fields[nl:], writes=("drho",), read_sources=(FLUID,),
                             cost=0.34)]

    def reference_np(self, pos, rho, mass, c, phase, kind, grad_np, h):
        """(drho/dt of the term, renormalised gradient (n, dim)) for every particle, all pairs in numpy (tests)."""
        r, r2, ok, gw = self.pairs_np(pos, phase, kind, grad_np, self.walls)
        V = (mass / rho)[None, :]
        L = np.einsum("ija,ijb->iab", -r * (V * ok)[..., None], gw)
        L = 0.5 * (L + L.transpose(0, 2, 1))
        det = np.linalg.det(L)
        eye = np.eye(pos.shape[1])
        Linv = np.where((det > self.min_det)[:, None, None], np.linalg.inv(np.where(
            (det > self.min_det)[:, None, None], L, eye)), eye)
        raw = (((rho[None, :] - rho[:, None]) * V * ok)[..., None] * gw).sum(1)
        grad = np.einsum("iab,ib->ia", Linv, raw)
        with np.errstate(invalid="ignore", divide="ignore"):
            psi_gw = (-2.0 * (rho[None, :] - rho[:, None]) * (r * gw).sum(-1) / r2
                      - ((grad[:, None, :] + np.where((kind == FLUID)[None, :, None], grad[None, :, :],
                                                      grad[:, None, :])) * gw).sum(-1))
        t = self.delta * h * c[:, None] * psi_gw * V
        return np.where(ok, t, 0.0).sum(1), grad
