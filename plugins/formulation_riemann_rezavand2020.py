"""Two-phase Riemann-SPH continuity and momentum (Rezavand, Zhang & Hu 2020; Zhang, Hu & Adams 2017).

Rezavand, Zhang & Hu 2020, J. Comput. Phys. 402, 109092 (arXiv 1903.09216), section 3; the low-dissipation
limiter of Zhang, Hu & Adams 2017, J. Comput. Phys. 335, 605, Eq. 19. For each pair a one-dimensional Riemann
problem is solved along n_ij = (x_j - x_i)/r_ij with the left state i and the right state j (each with its own
phase's density, pressure and sound speed), by the linearised (acoustic) solution:
    U_L = v_i . n, U_R = v_j . n, Z = rho c,
    U* = (Z_L U_L + Z_R U_R + P_L - P_R) / (Z_L + Z_R)
    P* = (Z_L P_R + Z_R P_L + Z_L Z_R beta (U_L - U_R)) / (Z_L + Z_R)
    beta = min(eta max(U_L - U_R, 0) / c_bar, 1),  c_bar = (Z_L + Z_R) / (rho_L + rho_R),  eta = 3
and the rates are
    drho_i/dt = 2 rho_i sum_j (U_L - U*) (n . grad_i W_ij) V_j
    dv_i/dt  = -2 sum_j P* grad_i W_ij V_j / rho_i
(with U* = (U_L + U_R)/2 and P* = (P_L + P_R)/2 they are Cao et al.'s Eqs 8-9). P*_ij = P*_ji, so momentum is
conserved across the interface, and a heavy particle next to a light one sees the light phase's pressure.
With ``pressure_jump = false`` U* drops the (P_L - P_R) term: the continuity equation is then Eq. 8's (the
Riemann dissipation acts on the momentum only); the jump term acts as a density diffusion that is not
hydrostatic-consistent at a free surface (docs/methods.md, "Riemann-SPH").

Walls (``wall_state = "mirror"``, Zhang et al. 2017 section 3.3 in its two-phase use by Rezavand et al.): a wall
or body particle is the mirror of the fluid particle i across it: i's own phase, pressure
P_w = P_i + rho_i max((a_w - g) . (x_i - x_w), 0) (``wall_head = "clipped"``, as Zhang et al. and SPHinXsys: no
suction from a wall above the fluid; ``"full"``: the head both ways, P_w = P_i + rho_i (a_w - g) . (x_i - x_w), for
a body that floats: clipped, the bottom of a floating hull feels the pressure of the fluid particle below it, not
that of its face, too much lift by rho g dx/2 and more), density from i's phase's EOS at P_w, velocity 2 v_w - v_i,
volume m_w / rho_w of the wall particle. Each phase thus sees a wall state of its own EOS (no water density next
to air), and no walls pass is needed (boundary ``mirror``). The continuity term takes U* along n_ij (the mean of
U_L and the mirrored U_R: Eq. 8 with the mirrored velocity). P* is solved along the wall normal m_i, as Zhang et
al. solve it along the wall's normal: here m_i is i's direction into the solid, the unit vector of
sum_w V_w grad_i W_iw over its wall and body neighbours (the gradient of the solid's colour at i, exact for a flat
wall whatever the fluid around). It is summed in the rates pass by a term that only writes i's extra fields
(``pure = False``: left out of the body reaction's reversed term) and read in the next evaluation (the particle
pass ``riemann-normals`` moves it over): the normal lags one evaluation, and no neighbour loop is added. In the
first evaluation of a run, and for a particle that has just come near a wall, m_i = 0 and P* there is the mean. Solved along n_ij instead, the limiter would also damp motion along the wall (a drag: the dam break's
front reached the wall at t* 3.47 instead of the experiment's 2.49 at h_w/dx = 20). With ``"boundary"`` the wall
particle's own pressure and density (set by a boundary model such as ``dummy-adami``) and the wall phase's sound
speed are the right state, along n_ij.
Contributions: the ``pressure`` pass (each phase's EOS) and one term of the rates pass.
"""

from typing import Literal

import numpy as np
from pydantic import Field

from sphkit.executor import make_phase_select
from sphkit.interfaces import Formulation
from sphkit.jit import jit
from sphkit.particles import BODY, FLUID, WALL
from sphkit.passes import RATES, Contribution, PassSpec
from sphkit.vec import vaccumulate_from, vdot, vneg, vrow, vrow_from, vscale, vsub, vzero

from .pair_terms import pressure_from_eos


#: m_i (unnormalised) read in this evaluation, and the solid's colour gradient summed in it for the next one (2D)
FIELDS = ("riemann_wall_nx", "riemann_wall_nz", "riemann_wall_gx", "riemann_wall_gz")
FIELDS_3D = ("riemann_wall_nx", "riemann_wall_ny", "riemann_wall_nz", "riemann_wall_gx", "riemann_wall_gy",
             "riemann_wall_gz")


def fields_for(dim: int) -> tuple:
    """The extra fields of the mirrored walls in a ``dim``-D scene: m_i's components, then the colour gradient's."""
    return FIELDS if dim == 2 else FIELDS_3D
NORMALS = PassSpec("riemann-normals", "particle", targets=(FLUID,), stage="pre-rates", timer="rates")


def riemann_np(rho_l, p_l, c_l, u_l, rho_r, p_r, c_r, u_r, eta, jump=True):
    """(U*, P*) of the acoustic two-state Riemann problem (numpy reference; any broadcastable arrays)."""
    zl, zr = rho_l * c_l, rho_r * c_r
    du = u_l - u_r
    cbar = (zl + zr) / (rho_l + rho_r)
    beta = np.minimum(eta * np.maximum(du, 0.0) / cbar, 1.0)
    pstar = (zl * p_r + zr * p_l + zl * zr * beta * du) / (zl + zr)
    ustar = (zl * u_l + zr * u_r + (p_l - p_r if jump else 0.0)) / (zl + zr)
    return ustar, pstar


class RiemannRezavand2020(Formulation):
    """Riemann-SPH for two phases of one or several sound speeds (Rezavand et al. 2020)."""

    name = "riemann"
    reference = "Rezavand, Zhang & Hu 2020, J Comput Phys 402, 109092; Zhang, Hu & Adams 2017 (limiter, walls)"
    role = "continuity and pressure gradient (Riemann solver)"
    eta: float = Field(3.0, ge=0.0, description="low-dissipation limiter: beta = min(eta max(U_L - U_R, 0) / "
                                                "c_bar, 1) [-] (Zhang et al. 2017: 3; 0: no dissipation)")
    pressure_jump: bool = Field(False, description="U* carries (P_L - P_R)/(Z_L + Z_R), the full Riemann solution; "
                                                   "false (default): the impedance-weighted mean of U_L and U_R")
    wall_head: Literal["clipped", "full"] = Field("clipped", description="the mirrored wall's hydrostatic head: "
                                                  "clipped at 0 (Zhang et al. 2017; no suction from a wall above the "
                                                  "fluid) or full (floating bodies)")
    wall_state: Literal["mirror", "boundary"] = Field(
        "mirror", description="the right state of a wall/body neighbour: 'mirror' (fluid particle i mirrored, its "
                              "own phase; no walls pass) or 'boundary' (the boundary model's wall pressure/density)")

    @property
    def needs_wall_state(self) -> bool:
        return self.wall_state == "boundary"

    def make_riemann(self):
        """Jitted ``riemann(rho_l, p_l, c_l, u_l, rho_r, p_r, c_r, u_r) -> (U*, P*)``."""
        eta = float(self.eta)
        jump = 1.0 if self.pressure_jump else 0.0

        @jit
        def riemann(rho_l, p_l, c_l, u_l, rho_r, p_r, c_r, u_r):
            zl = rho_l * c_l
            zr = rho_r * c_r
            du = u_l - u_r
            cbar = (zl + zr) / (rho_l + rho_r)
            beta = eta * du / cbar if du > 0.0 else 0.0
            if beta > 1.0:
                beta = 1.0
            inv = 1.0 / (zl + zr)
            pstar = (zl * p_r + zr * p_l + zl * zr * beta * du) * inv
            ustar = (zl * u_l + zr * u_r + jump * (p_l - p_r)) * inv
            return ustar, pstar

        return riemann

    def extra_fields(self, dim=2):
        return fields_for(dim) if self.wall_state == "mirror" else ()

    def make(self, ctx):
        riemann = self.make_riemann()
        riemann_mean = self.model_copy(update={"eta": 0.0}).make_riemann()
        density_of = make_phase_select([e.make()[1] for e in ctx.phases])
        dim = int(ctx.dim)
        three = dim == 3  # a compile-time constant: the 2D code has no y
        g = tuple(map(float, ctx.gravity))
        c_wall = float(ctx.c_ref)
        mirror = self.wall_state == "mirror"
        full_head = self.wall_head == "full"
        fields = fields_for(dim)
        # m_i in the first dim columns, the colour gradient in the next dim (contiguous: sphkit.context)
        km, kg = (ctx.field_index(fields[0]), ctx.field_index(fields[dim])) if mirror else (0, 0)

        @jit
        def shift_normals(i, d):  # the last evaluation's colour gradient becomes this one's wall normal
            e = d.extra
            for k in range(dim):
                e[i, km + k] = e[i, kg + k]
                e[i, kg + k] = 0.0

        @jit
        def colour(i, j, rv, r, r2, gw, d):  # into i's own fields only; adds nothing to the rates
            vaccumulate_from(d.extra, i, kg, vscale(d.mass[j] / d.rho[j], gw))
            return 0.0, vzero(rv)

        @jit
        def unit(rv, r):  # n = (x_j - x_i) / r
            if three:
                return (-rv[0] / r, -rv[1] / r, -rv[2] / r)
            return (-rv[0] / r, -rv[1] / r)

        @jit
        def term(i, j, rv, r, r2, gw, d):
            nv = unit(rv, r)
            rho_i = d.rho[i]
            p_i = d.p[i]
            c_i = d.c[i]
            u_l = vdot(vrow(d.vel, i, rv), nv)
            u_j = vdot(vrow(d.vel, j, rv), nv)
            v_j = d.mass[j] / d.rho[j]
            ngw = vdot(nv, gw)
            if d.kind[j] == FLUID or not mirror:
                if d.kind[j] == FLUID:
                    rho_j, p_j, c_j = d.rho[j], d.p[j], d.c[j]
                else:
                    rho_j, p_j, c_j = d.rho[j], d.p[j], c_wall
                ustar, pstar = riemann(rho_i, p_i, c_i, u_l, rho_j, p_j, c_j, u_j)
            else:
                head = vdot(vsub(vrow(d.bacc, j, rv), g), rv)  # (a_w - g) . (x_i - x_w)
                p_j = p_i + rho_i * head if (head > 0.0 or full_head) else p_i
                rho_j = density_of(d.phase[i], p_j)
                ustar, _ = riemann_mean(rho_i, p_i, c_i, u_l, rho_j, p_j, c_i, 2.0 * u_j - u_l)
                m = vrow_from(d.extra, i, km, rv)
                mm = np.sqrt(vdot(m, m))
                if mm > 0.0:
                    um = vdot(vsub(vrow(d.vel, i, rv), vrow(d.vel, j, rv)), m) / mm
                    _, pstar = riemann(rho_i, p_i, c_i, um, rho_j, p_j, c_i, -um)
                else:
                    _, pstar = riemann_mean(rho_i, p_i, c_i, 0.0, rho_j, p_j, c_i, 0.0)
            s = -2.0 * pstar * v_j / rho_i
            return 2.0 * rho_i * (u_l - ustar) * ngw * v_j, vscale(s, gw)

        @jit
        def term_both(a, b, rv, r, r2, gw, d):  # one Riemann problem for both directions
            if d.kind[a] != FLUID or d.kind[b] != FLUID:
                a0, av = term(a, b, rv, r, r2, gw, d)
                b0, bv = term(b, a, vneg(rv), r, r2, vneg(gw), d)
                return a0, av, b0, bv
            nv = unit(rv, r)
            rho_a = d.rho[a]
            rho_b = d.rho[b]
            u_a = vdot(vrow(d.vel, a, rv), nv)
            u_b = vdot(vrow(d.vel, b, rv), nv)
            v_a = d.mass[a] / rho_a
            v_b = d.mass[b] / rho_b
            ngw = vdot(nv, gw)  # the same seen from b: (-n) . (-grad W)
            # seen from b the problem is mirrored: U*_ba = -U*_ab, P*_ba = P*_ab (the same operations, exactly)
            ustar, pstar = riemann(rho_a, d.p[a], d.c[a], u_a, rho_b, d.p[b], d.c[b], u_b)
            sa = -2.0 * pstar * v_b / rho_a
            sb = -2.0 * pstar * v_a / rho_b
            return (2.0 * rho_a * (u_a - ustar) * ngw * v_b, vscale(sa, gw),
                    2.0 * rho_b * (-u_b + ustar) * ngw * v_a, vneg(vscale(sb, gw)))

        out = [pressure_from_eos(ctx),
               # cost: its rates pass 124.5 ms/step against the paper's 94.0 (h_w/dx = 120, docs/performance.md)
               Contribution(RATES, pair=term, pair_both=term_both, label=f"{self.name}: continuity and pressure gradient",
                            reads=("vel", "rho", "p", "c", "mass", "phase", "bacc") + (fields[:dim] if mirror else ()),
                            writes=("drho", "acc"), read_sources=(FLUID,) if mirror else None, cost=0.32)]
        if mirror:
            out += [Contribution(NORMALS, particle=shift_normals, label=self.name, writes=fields),
                    Contribution(RATES, pair=colour, sources=(WALL, BODY), pure=False,
                                 label=f"{self.name}: wall normal", reads=("mass", "rho"), updates=fields[dim:])]
        return out

    def rates_np(self, pos, vel, rho, p, mass, c, phase, kind, bacc, grad_np, gravity, phases, c_wall=None,
                 wall_normal=None):
        """(drho/dt, acceleration (n, 2), the solid colour gradient (n, 2)) of the term for every fluid particle,
        all pairs in numpy (tests); ``grad_np(r2)`` is (dW/dr)/r, ``phases`` the EOS objects by phase index,
        ``wall_normal`` (n, 2) the m_i the mirrored pairs read (the previous evaluation's colour gradient); the third
        result is the colour gradient of this state (the next evaluation's m_i)."""
        r = pos[:, None, :] - pos[None, :, :]
        r2 = (r ** 2).sum(-1)
        ok = (r2 > 0) & (kind[:, None] == FLUID)
        rr = np.sqrt(np.where(r2 > 0, r2, 1.0))
        gw = np.where(ok, grad_np(np.where(r2 > 0, r2, 1.0)), 0.0)[..., None] * r
        n = -r / rr[..., None]
        u_l = (vel[:, None, :] * n).sum(-1)
        u_j = (vel[None, :, :] * n).sum(-1)
        fl_j = np.broadcast_to((kind == FLUID)[None, :], r2.shape)
        rho_i = np.broadcast_to(rho[:, None], r2.shape)
        p_i = np.broadcast_to(p[:, None], r2.shape)
        c_i = np.broadcast_to(c[:, None], r2.shape)
        v_j = (mass / rho)[None, :]
        ngw = (n * gw).sum(-1)
        if self.wall_state == "mirror":
            head = ((bacc[None, :, :] - np.asarray(gravity)) * r).sum(-1)
            p_w = p_i + rho_i * (head if self.wall_head == "full" else np.maximum(head, 0.0))
            rho_w = np.empty_like(p_w)
            for k, e in enumerate(phases):
                rho_w[phase == k] = e.density_np(p_w[phase == k])
            us_f, ps_f = riemann_np(rho_i, p_i, c_i, u_l, rho[None, :], p[None, :], c[None, :], u_j, self.eta,
                                    self.pressure_jump)
            us_w, _ = riemann_np(rho_i, p_i, c_i, u_l, rho_w, p_w, c_i, 2.0 * u_j - u_l, 0.0, self.pressure_jump)
            solid = ok & ~fl_j
            colour = ((np.where(solid, 1.0, 0.0) * v_j)[..., None] * gw).sum(1)
            m = np.zeros_like(pos) if wall_normal is None else np.asarray(wall_normal, float)
            mm = np.linalg.norm(m, axis=1)
            mhat = m / np.where(mm > 0, mm, 1.0)[:, None]
            um = ((vel[:, None, :] - vel[None, :, :]) * mhat[:, None, :]).sum(-1)
            _, ps_w = riemann_np(rho_i, p_i, c_i, um, rho_w, p_w, c_i, -um, self.eta, self.pressure_jump)
            ustar, pstar = np.where(fl_j, us_f, us_w), np.where(fl_j, ps_f, ps_w)
        else:
            c_j = np.where(fl_j, c[None, :], c_wall)
            ustar, pstar = riemann_np(rho_i, p_i, c_i, u_l, rho[None, :], p[None, :], c_j, u_j, self.eta,
                                      self.pressure_jump)
            colour = np.zeros_like(pos)
        drho = np.where(ok, 2.0 * rho_i * (u_l - ustar) * ngw * v_j, 0.0).sum(1)
        acc = (np.where(ok, -2.0 * pstar * v_j / rho_i, 0.0)[..., None] * gw).sum(1)
        return drho, acc, colour
