"""XSPH: the particles move with a velocity smoothed over their neighbours (Monaghan 1989, J. Comput. Phys. 82,
1-15, "On the problem of penetration in particle methods").

    dx_i/dt = v_i + eps sum_j (m_j / rho_ij) (v_j - v_i) W_ij,   rho_ij = (rho_i + rho_j) / 2,

with eps = 0.5 in Monaghan's runs. The momentum equation is unchanged: only the positions' rate is, so the particles
of a shearing flow are kept from passing through one another (the penetration of the paper's title). The term
declares two extra fields for the smoothed velocity and has the integrator advance the positions with them
(``integrates``); its pair pass writes them in every rate evaluation. By default the sum runs over the fluid
neighbours of i's own phase (``same_phase``): across an interface of two phases it would drag the light phase
with the heavy one.
"""

import numpy as np
from pydantic import Field

from sphkit.interfaces import Term
from sphkit.jit import jit
from sphkit.particles import FLUID
from sphkit.passes import Contribution, PassSpec
from sphkit.vec import vadd, vrow, vscale, vset_from, vsub

#: the smoothed velocity (x, z), the positions' rate; in 3D (x, y, z)
FIELDS = ("xsph_u", "xsph_w")
FIELDS_3D = ("xsph_u", "xsph_v", "xsph_w")
XSPH = PassSpec("xsph", "pair", targets=(FLUID,), sources=(FLUID,), stage="post-rates", symmetric=True,
                gradient=False, timer="rates")


class XSPHMonaghan1989(Term):
    """Positions advanced with the XSPH velocity, v + eps sum_j m_j / rho_ij (v_j - v_i) W_ij."""

    name = "xsph"
    reference = "Monaghan 1989, J Comput Phys 82, 1-15 (XSPH)"
    role = "position update"
    eps: float = Field(0.5, ge=0.0, le=1.0, description="the share eps of the neighbours' mean relative velocity "
                                                        "added to a particle's own [-] (Monaghan's runs: 0.5)")
    same_phase: bool = Field(True, description="smooth over neighbours of the particle's own phase only")

    def extra_fields(self, dim=2):
        return FIELDS if dim == 2 else FIELDS_3D

    def integrates(self, dim=2):
        return {"pos": self.extra_fields(dim)}

    def make(self, ctx):
        w = ctx.w
        eps = float(self.eps)
        fields = self.extra_fields(ctx.dim)
        ku = ctx.field_index(fields[0])  # the velocity in dim contiguous columns

        @jit
        def pair(i, j, rv, r, r2, gw, d):
            f = 2.0 * d.mass[j] / (d.rho[i] + d.rho[j]) * w(r)
            return 0.0, vscale(f, vsub(vrow(d.vel, j, rv), vrow(d.vel, i, rv)))

        @jit
        def finalize(i, s0, sv, d):
            vset_from(d.extra, i, ku, vadd(vrow(d.vel, i, sv), vscale(eps, sv)))

        return [Contribution(XSPH, pair=pair, finalize=finalize, pairs="same-phase" if self.same_phase else "all",
                             label=self.name, reads=("vel", "rho", "mass"), writes=fields)]

    def velocity_np(self, pos, vel, rho, mass, phase, kind, w_np):
        """The XSPH velocity (n, dim) of every fluid particle, in numpy over all pairs (tests); zero elsewhere."""
        r = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1))
        fl = kind == FLUID
        pair = fl[:, None] & fl[None, :] & ~np.eye(len(pos), dtype=bool)
        if self.same_phase:
            pair &= phase[:, None] == phase[None, :]
        f = np.where(pair, 2.0 * mass[None, :] / (rho[:, None] + rho[None, :]) * w_np(r), 0.0)
        dv = vel[None, :, :] - vel[:, None, :]
        out = vel + self.eps * (f[..., None] * dv).sum(1)
        return np.where(fl[:, None], out, 0.0)
