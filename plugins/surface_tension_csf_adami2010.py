"""Surface tension as a continuum surface force (Brackbill, Kothe & Zemach 1992) in the SPH form of Adami, Hu &
Adams 2010 (J. Comput. Phys. 229, 5011): colour gradient, reproducing-divergence curvature, force.

For the phase pair (a, b) with coefficient sigma, the colour is c = 1 on phase a and 0 on phase b; every sum
runs over fluid particles of the two phases (walls and other phases take no part):
    n_i = sum_j (c_j - c_i) grad_i W_ij V_j                                  (colour gradient, into phase a)
    kappa_i = d sum_j phi_ij (n^_i - n^_j) . grad_i W_ij V_j / sum_j phi_ij r_ij |grad_i W_ij| V_j   (Eq. 20,
              as kappa = -div n^; phi_ij = 1 where both normals are reliable, |n| > min_normal / h)
    a_i += sigma kappa_i n_i / rho_i                                          (Eq. 16, F = sigma kappa grad c)
A drop of phase a of radius R then carries the Laplace jump p_a - p_b = sigma / R (2D; 2 sigma / R for a sphere,
where the lattice sphere of R = 5 dx reads the |n|-weighted curvature 0.995 x 2 / R:
tests/sphkit/test_three_d_methods.py). The reliability threshold is low (1e-4 / h): the normalised divergence
restricted to a narrower band is biased high on a circle (the |n|-weighted curvature of the lattice circle reads
1.051 / R at R/dx = 20 and 1.058 / R at 40 with Morris's 0.01 / h, 1.019 and 1.023 with 1e-4 / h, where the whole
colour-gradient band takes part). Two pre-passes on the
pipeline (``csf-normal-a-b`` and ``csf-curvature-a-b``, the normal and the curvature kept in dim + 1 extra fields
named after the pair, written to VTU as any extra field) and a per-particle term of the rates pass.
"""

import numpy as np
from pydantic import Field, field_validator

from sphkit.interfaces import Term
from sphkit.jit import jit
from sphkit.particles import FLUID
from sphkit.passes import RATES, Contribution, PassSpec
from sphkit.vec import vcomponents, vdot, vrow_from, vscale, vset_from, vsub, vzero


class SurfaceTensionCSF(Term):
    """CSF surface tension between two phases (Adami et al. 2010)."""

    name = "surface-tension-csf"
    reference = "Brackbill, Kothe & Zemach 1992; Adami, Hu & Adams 2010, J Comput Phys 229 (Eqs 16, 20)"
    role = "surface tension"
    sigma: float = Field(gt=0.0, description="surface tension coefficient of the phase pair [N/m]")
    phases: tuple[int, int] = Field((0, 1), description="the phase pair (a, b): colour 1 on a, 0 on b")
    min_normal: float = Field(1e-4, gt=0.0, description="a normal is reliable where |n| h exceeds this [-] (the "
                                                        "colour gradient peaks at ~0.55; Morris 2000 used 0.01)")

    @field_validator("phases")
    @classmethod
    def _two(cls, v):
        if v[0] == v[1]:
            raise ValueError(f"phases {tuple(v)}: two different phase indices")
        return v

    def _fields(self, dim=2):
        a, b = self.phases
        return tuple(f"csf{a}{b}_{n}" for n in (("nx", "nz") if dim == 2 else ("nx", "ny", "nz")) + ("kappa",))

    def extra_fields(self, dim=2):
        return self._fields(dim)

    def make(self, ctx):
        a, b = (int(k) for k in self.phases)
        if max(a, b) >= len(ctx.phases):
            raise ValueError(f"surface-tension-csf.phases: {self.phases} names a phase the scene lacks "
                             f"(0..{len(ctx.phases) - 1})")
        ndim = int(ctx.dim)
        three = ndim == 3  # a compile-time constant
        f = self._fields(ndim)
        kn, kk = ctx.field_index(f[0]), ctx.field_index(f[-1])  # n in ndim contiguous columns, then kappa
        like = (0.0,) * ndim
        sigma = float(self.sigma)
        n_min = float(self.min_normal) / ctx.h
        dim = float(ndim)
        normal = PassSpec(f"csf-normal-{a}-{b}", "pair", targets=(FLUID,), sources=(FLUID,), stage="pre-rates",
                          timer="rates")
        curvature = PassSpec(f"csf-curvature-{a}-{b}", "pair", targets=(FLUID,), sources=(FLUID,), stage="pre-rates",
                             timer="rates")

        @jit
        def colour_grad(i, j, rv, r, r2, gw, d):
            pi, pj = d.phase[i], d.phase[j]
            if (pi != a and pi != b) or (pj != a and pj != b) or pi == pj:
                return 0.0, vzero(rv)
            dc = (1.0 if pj == a else 0.0) - (1.0 if pi == a else 0.0)
            v = d.mass[j] / d.rho[j]
            return 0.0, vscale(dc * v, gw)

        @jit
        def store_normal(i, s0, sv, d):
            vset_from(d.extra, i, kn, sv)

        @jit
        def hat(n, m):  # n / |n|
            if three:
                return (n[0] / m, n[1] / m, n[2] / m)
            return (n[0] / m, n[1] / m)

        @jit
        def div_terms(i, j, rv, r, r2, gw, d):
            pi, pj = d.phase[i], d.phase[j]
            if (pi != a and pi != b) or (pj != a and pj != b):
                return 0.0, vzero(rv)
            ni = vrow_from(d.extra, i, kn, rv)
            nj = vrow_from(d.extra, j, kn, rv)
            mi = np.sqrt(vdot(ni, ni))
            mj = np.sqrt(vdot(nj, nj))
            if mi <= n_min or mj <= n_min:
                return 0.0, vzero(rv)
            v = d.mass[j] / d.rho[j]
            num = vdot(vsub(hat(ni, mi), hat(nj, mj)), gw) * v
            den = r * np.sqrt(vdot(gw, gw)) * v
            return num, vcomponents(den, 0.0, 0.0, rv)

        @jit
        def store_curvature(i, s0, sv, d):
            s1 = sv[0]
            d.extra[i, kk] = dim * s0 / s1 if s1 > 0.0 else 0.0

        @jit
        def force(i, d):
            n = vrow_from(d.extra, i, kn, like)
            if vdot(n, n) <= n_min * n_min:
                return 0.0, vzero(like)
            s = sigma * d.extra[i, kk] / d.rho[i]
            return 0.0, vscale(s, n)

        return [Contribution(normal, pair=colour_grad, finalize=store_normal, label=self.name,
                             reads=("phase", "mass", "rho"), writes=f[:-1]),
                Contribution(curvature, pair=div_terms, finalize=store_curvature, label=self.name,
                             reads=("phase", "mass", "rho") + f[:-1], writes=f[-1:]),
                Contribution(RATES, particle=force, label=self.name, reads=f + ("rho",), writes=("acc",))]

    def reference_np(self, pos, rho, mass, phase, kind, grad_np, h, dim=2):
        """(n (n, dim), kappa (n,), acceleration (n, dim)) for every particle, all pairs in numpy (tests)."""
        a, b = self.phases
        r = pos[:, None, :] - pos[None, :, :]
        r2 = (r ** 2).sum(-1)
        inpair = (kind == FLUID) & np.isin(phase, (a, b))
        ok = (r2 > 0) & inpair[:, None] & inpair[None, :]
        gw = np.where(ok, grad_np(np.where(r2 > 0, r2, 1.0)), 0.0)[..., None] * r
        c = (phase == a).astype(float)
        V = (mass / rho)[None, :]
        n = (((c[None, :] - c[:, None]) * V)[..., None] * gw).sum(1)
        mag = np.linalg.norm(n, axis=1)
        good = mag > self.min_normal / h
        nh = n / np.where(good, mag, 1.0)[:, None]
        phi = ok & good[:, None] & good[None, :]
        num = (np.where(phi, 1.0, 0.0) * ((nh[:, None, :] - nh[None, :, :]) * gw).sum(-1) * V).sum(1)
        den = (np.where(phi, 1.0, 0.0) * np.sqrt(r2) * np.linalg.norm(gw, axis=-1) * V).sum(1)
        kappa = np.where(den > 0, dim * num / np.where(den > 0, den, 1.0), 0.0)
        acc = np.where(good[:, None], self.sigma * kappa[:, None] * n / rho[:, None], 0.0)
        return n, kappa, acc
