"""The Scheme builder: one Kernel, a Formulation, a Viscosity, a BoundaryModel, a
DensityFilter and an Integrator (found by name in the registry), fused with an
EquationOfState per phase into the compiled passes of a :class:`~sphkit.solver.Solver`.

Compiled passes are cached per (methods, parameters, h, gravity) in this process,
so building the same scheme twice compiles once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .executor import kind_mask, make_interaction, make_particle_pass, make_phase_select, make_symmetric_interaction
from .particles import BODY, FLUID, WALL

DEFAULTS = dict(
    kernel="renormalized-gaussian",
    formulation="volume",
    viscosity={"name": "monaghan-artificial", "alpha": 0.03},
    boundary="dummy-adami",
    filter={"name": "shepard", "every": 20},
    integrator="predictor-corrector",
)
ROLES = {"kernel": "kernel", "formulation": "formulation", "viscosity": "viscosity", "boundary": "boundary",
         "filter": "filter", "integrator": "integrator"}

_CACHE: dict = {}


def time_step(h: float, c_max: float, gravity, cfl: float) -> float:
    """The constant time step: cfl h / c_max, and at most 0.25 sqrt(h / |g|)."""
    dt = cfl * h / c_max
    g = float(np.hypot(*gravity))
    return min(dt, 0.25 * float(np.sqrt(h / g))) if g > 0 else dt


@dataclass
class CompiledScheme:
    """The fused, compiled passes of one scheme (plain functions, no objects inside)."""

    w: object
    dwdr: object
    eos_pass: object
    wall_pass: object
    fluid_pass: object
    fluid_pass_gather: object  # the same sums by a gather loop over every ordered pair (tests, benchmarks)
    filter_passes: tuple
    filter_copy: object
    body_pass: object


class Scheme:
    """A composition of methods. Each argument is a registered name, a ``{"name": ..., **params}``
    dict or a method object; the defaults reproduce Cao et al.

    >>> s = Scheme(kernel="wendland-c2", viscosity={"name": "monaghan-artificial", "alpha": 0.02})
    """

    def __init__(self, registry=None, **methods):
        from .plugins import get_registry

        unknown = set(methods) - set(ROLES)
        if unknown:
            raise TypeError(f"unknown scheme part(s) {sorted(unknown)}; allowed: {', '.join(ROLES)}")
        reg = registry or get_registry()
        for role, kind in ROLES.items():
            setattr(self, role, reg.create(kind, methods.get(role, DEFAULTS[role])))

    def describe(self) -> dict:
        return {role: {"name": getattr(self, role).name, **getattr(self, role).model_dump()} for role in ROLES}

    def __repr__(self):
        return "Scheme(" + ", ".join(f"{r}={getattr(self, r).name!r}" for r in ROLES) + ")"

    # ------------------------------------------------------------------ compile
    def compile(self, h: float, phases, wall_phase: int, gravity, dim: int = 2) -> CompiledScheme:
        key = (
            tuple(getattr(self, r).cache_key() for r in ("kernel", "formulation", "viscosity", "boundary", "filter")),
            float(h), int(dim), tuple(e.cache_key() for e in phases), int(wall_phase), tuple(map(float, gravity)),
        )
        hit = _CACHE.get(key)
        if hit is None:
            hit = _CACHE[key] = self._compile(h, phases, wall_phase, gravity, dim)
        return hit

    def _compile(self, h, phases, wall_phase, gravity, dim):
        from .jit import jit

        if dim != 2:
            raise NotImplementedError("the compiled pair loops are 2D for now (dim = 2)")
        w, dwdr = self.kernel.make(h, dim)
        grad_factor = self.kernel.make_gradient(h, dim)
        continuity, momentum = self.formulation.make()
        visc = self.viscosity.make(h, phases[wall_phase].c0)
        visc_solid = self.viscosity.make_solid(h, phases[wall_phase].c0)
        split = visc_solid is not None  # a compile-time constant in the pair function
        if not split:
            visc_solid = visc
        p_of = make_phase_select([e.make()[0] for e in phases])
        gx, gz = float(gravity[0]), float(gravity[1])

        @jit
        def eos_fn(i, d):
            d.p[i] = p_of(d.phase[i], d.rho[i])

        @jit
        def pair_terms(i, j, rx, rz, r2, gwx, gwz, d):
            # continuity, momentum and viscosity on i from j, given grad_i W_ij
            dvx = d.vel[i, 0] - d.vel[j, 0]
            dvz = d.vel[i, 1] - d.vel[j, 1]
            rho_i = d.rho[i]
            rho_j = d.rho[j]
            m_i = d.mass[i]
            m_j = d.mass[j]
            drho = continuity(rho_i, rho_j, m_i, m_j, dvx, dvz, gwx, gwz)
            ax, az = momentum(d.p[i], d.p[j], rho_i, rho_j, m_i, m_j, gwx, gwz)
            if not split or d.kind[j] == FLUID:
                vx, vz = visc(dvx, dvz, rx, rz, r2, gwx, gwz, rho_i, rho_j, d.c[i], d.c[j], m_i, m_j)
            else:  # a wall or body neighbour (or, in the reaction pass, the body particle itself)
                vx, vz = visc_solid(dvx, dvz, rx, rz, r2, gwx, gwz, rho_i, rho_j, d.c[i], d.c[j], m_i, m_j)
            return drho, ax + vx, az + vz

        @jit
        def fluid_pair(i, j, rx, rz, r, d):
            r2 = rx * rx + rz * rz  # r itself is not needed (the executor's sqrt is dead code here)
            f = grad_factor(r2)
            return pair_terms(i, j, rx, rz, r2, f * rx, f * rz, d)

        @jit
        def fluid_pair_both(a, b, rx, rz, r, d):
            # a pair in both directions, sharing the kernel gradient (grad_b W = -grad_a W)
            r2 = rx * rx + rz * rz
            f = grad_factor(r2)
            gwx = f * rx
            gwz = f * rz
            da, axa, aza = pair_terms(a, b, rx, rz, r2, gwx, gwz, d)
            db, axb, azb = pair_terms(b, a, -rx, -rz, r2, -gwx, -gwz, d)
            return da, axa, aza, db, axb, azb

        @jit
        def fluid_finalize(i, s0, s1, s2, d):
            d.drho[i] = s0
            d.acc[i, 0] = s1 + gx
            d.acc[i, 1] = s2 + gz

        @jit
        def reaction_pair(i, j, rx, rz, r, d):
            # body particle i, fluid j: the very pair term the fluid pass gives j, reversed
            _, ax, az = fluid_pair(j, i, -rx, -rz, r, d)
            return -d.mass[j] * ax, -d.mass[j] * az, 0.0

        @jit
        def reaction_finalize(i, s0, s1, s2, d):
            d.acc[i, 0] = s0  # body particles store the fluid's force on them in acc
            d.acc[i, 1] = s1

        @jit
        def copy_tmp(i, d):
            d.rho[i] = d.tmp[i]

        bpair, bfin = self.boundary.make(w, dwdr, phases[wall_phase], gravity, h)
        fluid, solid = kind_mask(FLUID), kind_mask(WALL, BODY)
        return CompiledScheme(
            w=w,
            dwdr=dwdr,
            eos_pass=make_particle_pass(eos_fn, fluid),
            wall_pass=make_interaction(bpair, bfin, solid, fluid),
            fluid_pass=make_symmetric_interaction(fluid_pair, fluid_pair_both, fluid_finalize, fluid, fluid | solid),
            fluid_pass_gather=make_interaction(fluid_pair, fluid_finalize, fluid, fluid | solid),
            filter_passes=tuple(make_interaction(fpair, ffin, fluid,
                                                 fluid | (solid if self.filter.includes_walls else 0), include_self=True)
                                for fpair, ffin in self.filter.make_passes(w, h)),
            filter_copy=make_particle_pass(copy_tmp, fluid),
            body_pass=make_interaction(reaction_pair, reaction_finalize, kind_mask(BODY), fluid),
        )

    # ------------------------------------------------------------------ build
    def build(self, particles, phases, dx: float, gravity=(0.0, -9.81), wall_phase: int | None = None,
              box=None, dt: float | None = None, cfl: float = 0.1, sort_every: int = 50, bodies=(),
              check_every: int = 10, checks=None):
        """A :class:`~sphkit.solver.Solver` for ``particles`` with one EOS per phase index.

        ``box`` = (lo, hi) bounds the neighbour grid (default: the particles' bounding box
        plus one support). ``dt`` defaults to ``cfl * h / max c0`` over the phases present.
        """
        from .solver import Solver

        phases = list(phases)
        if not phases:
            raise ValueError("phases: at least one equation of state is needed")
        if wall_phase is None:
            wall_phase = int(np.argmax([e.rho0 for e in phases]))
        h = self.kernel.h_over_dx * dx
        compiled = self.compile(h, phases, wall_phase, gravity, particles.dim)
        c0 = np.array([e.c0 for e in phases])
        fl = particles.kind == FLUID
        particles.c[fl] = c0[particles.phase[fl]]
        particles.c[~fl] = c0[wall_phase]
        present = np.unique(particles.phase[fl]) if fl.any() else np.array([wall_phase])
        dt_cfl = time_step(h, float(c0[present].max()), gravity, cfl)
        return Solver(self, compiled, particles, phases, dx=dx, h=h, gravity=gravity,
                      dt=dt if dt is not None else dt_cfl, dt_cfl=dt_cfl, box=box, sort_every=sort_every,
                      wall_phase=wall_phase, bodies=bodies, check_every=check_every, checks=checks)
