"""Transport-velocity correction of the light phase: a position shift towards a uniform particle distribution
(Adami, Hu & Adams 2013, J. Comput. Phys. 255, 292, the transport velocity; in the position-correction form of
Zhang, Rezavand & Hu 2021, J. Comput. Phys. 429, 110028, section 2.3, as Rezavand, Zhang & Hu 2020 apply it
to the light phase of water-air flows).

After every step, each fluid particle i of a corrected phase moves by
    delta x_i = -2 alpha h^2 sum_j V_j grad_i W_ij        (every neighbour: both phases, walls and bodies)
which vanishes on a uniform lattice and pushes a particle out of a cluster (the tensile instability of a
light phase under tension, and light particles entering gaps of the heavy phase). alpha = 0.2 as Zhang et al.
At a free surface (a phase with nothing beyond it: the top of an open air layer, the sea without air) the
truncated sum points out of the fluid and would push the surface particles off it: a particle whose divergence
of position, div r = -sum_j V_j r_ij . grad_i W_ij (2 inside a 2D fluid), is below ``free_surface`` is not moved.
div r < 1.5 flags the surface particles themselves (Lind et al. 2012, J. Comput. Phys. 231, 1499; SPHinXsys's
surface indicator, which also leaves the surface particles' neighbours alone); the default 1.9 leaves the top two
rows alone in one pass (their div r 1.2 and 1.7 for the renormalised Gaussian at h = 1.33 dx, the third row's
1.97; at a wall that stands above the surface, 1.5 and 1.8), which a threshold of 1.5 would push up the wall.
In 3D div r = 3 inside and the threshold is ``free_surface`` x 3/2 (2.85 by default; SPHinXsys scales its
indicator with the dimension likewise): with Wendland C2 at h = 1.33 dx the top rows' div r are 2.02, 2.87 and
2.94 (the interior's, the kernel's lattice sum 1.8% short of 3), so it leaves the top row alone and moves the second.
The shift is |delta x_i| ~ alpha h (1 - completeness of i's stencil): near a wall the stencil is completed by
the wall particles, so a light particle is not pulled into the wall. The velocity is left alone (a correction of
the transport, not of the momentum).
Two step passes: ``transport-sums`` (the pair sums at the positions after the step; the shift kept in two extra
fields) and ``transport-shift``. (Taking the sums inside the rates pass instead, as a term writing i's extra
fields, made that pass 9 times slower: 102 against 11 ms per evaluation, sinking box l/25, 1 thread; the store in
the inner loop of every pair defeats the compiled loop. Nor does it pay to narrow the loop's targets to the
corrected phase, dropping water-water pairs before their kernel gradient: with air only corrected in the dam break
at dx = 0.0125 m, 39,600 particles, 2 threads, the pass took 14.6-14.8 ms against 13.9-14.4 ms over every fluid
target, three alternating rounds of 20 calls; the neighbour scan, not the term, is its cost. The validation
scenes correct both phases.)
"""

from pydantic import Field

from sphkit.interfaces import Term
from sphkit.jit import jit
from sphkit.particles import BODY, FLUID, WALL
from sphkit.passes import Contribution, PassSpec
from sphkit.vec import vdot, vscale, vset_from, vzero

FIELDS = ("transport_dx", "transport_dz")  #: the shift of the last step (2D)
FIELDS_3D = ("transport_dx", "transport_dy", "transport_dz")


class TransportCorrectionZhang2021(Term):
    """The light phase's position correction of Zhang, Rezavand & Hu (2021)."""

    name = "transport-correction"
    reference = "Adami, Hu & Adams 2013; Zhang, Rezavand & Hu 2021, J Comput Phys 429 (Eq. 14); Rezavand et al. 2020"
    role = "particle shifting (transport velocity)"
    alpha: float = Field(0.2, gt=0.0, le=1.0, description="shift coefficient alpha of delta x = -2 alpha h^2 "
                                                           "sum V_j grad W [-] (Zhang et al. 2021: 0.2)")
    phases: list[int] | None = Field(None, description="phase indices corrected; default: every phase lighter "
                                                       "than the heaviest")
    every: int = Field(1, ge=1, description="after every this many steps")
    free_surface: float = Field(1.9, ge=0.0, le=2.0, description="a particle whose div r is below this is at a "
                                "free surface and is not moved (the top two rows in 2D; 0: move every one); "
                                "given for 2D, where div r = 2 inside: a 3D scene compares div r with it times 3/2")

    def extra_fields(self, dim=2):
        return FIELDS if dim == 2 else FIELDS_3D

    def make(self, ctx):
        rho0 = [e.rho0 for e in ctx.phases]
        chosen = self.phases if self.phases is not None else [k for k, r in enumerate(rho0) if r < max(rho0)]
        bad = [k for k in chosen if not 0 <= k < len(rho0)]
        if bad:
            raise ValueError(f"transport-correction.phases: {bad} is not a phase index (0..{len(rho0) - 1})")
        mask = 0
        for k in chosen:
            mask |= 1 << int(k)
        dim = int(ctx.dim)
        fields = self.extra_fields(dim)
        k0 = ctx.field_index(fields[0])  # the shift's components in dim contiguous columns
        scale = -2.0 * float(self.alpha) * ctx.h * ctx.h
        every = int(self.every)
        surface = float(self.free_surface) * dim / 2.0  # div r = dim inside a fluid
        sums = PassSpec("transport-sums", "pair", targets=(FLUID,), sources=(FLUID, WALL, BODY), stage="post-rates",
                        symmetric=True, when="step", every=every, timer="transport")
        shift = PassSpec("transport-shift", "particle", targets=(FLUID,), stage="shift", when="step", every=every,
                         timer="transport")

        @jit
        def pair(i, j, rv, r, r2, gw, d):
            if not (mask >> d.phase[i]) & 1:
                return 0.0, vzero(rv)
            v = d.mass[j] / d.rho[j]
            return -v * vdot(rv, gw), vscale(v, gw)  # i's div r; the sum of V_j grad W

        @jit
        def store(i, s0, sv, d):
            if s0 < surface:  # on a free surface: left where it is
                vset_from(d.extra, i, k0, vzero(sv))
            else:
                vset_from(d.extra, i, k0, vscale(scale, sv))

        @jit
        def move(i, d):
            for k in range(dim):
                d.pos[i, k] += d.extra[i, k0 + k]

        # cost: its pair pass 37.7 ms/step against the paper's rates pass 94.0 (h_w/dx = 120, docs/performance.md)
        return [Contribution(sums, pair=pair, finalize=store, label=self.name, reads=("pos", "mass", "rho", "phase"),
                             writes=fields, cost=-0.6),
                Contribution(shift, particle=move, label=self.name, reads=fields, writes=("pos",))]

    def shift_np(self, pos, rho, mass, phase, kind, grad_np, h, phases):
        """delta x (n, dim) of every particle, all pairs in numpy (tests); ``phases`` the corrected indices."""
        import numpy as np

        r = pos[:, None, :] - pos[None, :, :]
        r2 = (r ** 2).sum(-1)
        ok = (r2 > 0) & (kind[:, None] == FLUID) & np.isin(phase, phases)[:, None]
        gw = np.where(ok, grad_np(np.where(r2 > 0, r2, 1.0)), 0.0)[..., None] * r
        vol = (mass / rho)[None, :]
        div_r = -(vol * (r * gw).sum(-1)).sum(1)
        shift = -2.0 * self.alpha * h * h * (vol[..., None] * gw).sum(1)
        shift[div_r < self.free_surface * pos.shape[1] / 2.0] = 0.0
        return shift
