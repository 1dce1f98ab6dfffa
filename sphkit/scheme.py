"""The Scheme builder: one Kernel, a Formulation, a Viscosity, a BoundaryModel, a DensityFilter, an
Integrator and a body force, plus any number of extra terms (each found by name in the registry),
compiled with an EquationOfState per phase into the pass pipeline of a :class:`~sphkit.solver.Solver`.

Every part's ``make(ctx)`` returns its contributions to the passes (:mod:`sphkit.passes`); the builder
groups them by pass, fuses each pass into one compiled loop and orders the passes. Compiled pipelines are
cached per (methods, parameters, build context) in this process, so building the same scheme twice
compiles once.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .context import DEFAULT_CFL, DEFAULT_GRAVITY, resolve, time_step  # noqa: F401  (time_step: part of the public API)
from .particles import FLUID

#: the scheme's roles, each filled by one method of the registry kind named here
ROLES = {"kernel": "kernel", "formulation": "formulation", "viscosity": "viscosity", "boundary": "boundary",
         "filter": "filter", "integrator": "integrator", "body_force": "term"}
#: the method of each role when none is given (its parameters are the method's own defaults: Cao et al.'s).
#: The filter is the one role that is not the paper's: its Shepard filter (``shepard``, which the paper's scenes
#: name) lowers the density of the row next to a wall at every application, and in a tank at rest the bottom row
#: sinks until water leaves through the floor (docs/methods.md, "Shepard filter"); the first-order MLS filter
#: reproduces the hydrostatic profile at the wall and the water stays (tests/plugins/test_walls.py)
DEFAULTS = dict(
    kernel="renormalized-gaussian",
    formulation="volume",
    viscosity="monaghan-artificial",
    boundary="dummy-adami",
    filter="mls",
    integrator="predictor-corrector",
    body_force="gravity",
)
#: the roles whose methods contribute passes; within a pass, terms are summed in this order, then the extra terms
PART_ROLES = ("formulation", "viscosity", "body_force", "boundary", "filter")

#: the float type of the passes that follow the scheme's precision (the rates pass), by ``precision``
PRECISIONS = {"float64": np.float64, "float32": np.float32}

_CACHE: dict = {}


class Scheme:
    """A composition of methods. Each argument is a registered name, a ``{"name": ..., **params}``
    dict or a method object; ``terms`` is a list of those (kind ``term``: density diffusion, surface
    tension, ...). The defaults are Cao et al.'s methods but for the density filter (MLS in place of their
    Shepard filter, :data:`DEFAULTS`); the paper's scenes name theirs.

    >>> s = Scheme(kernel="wendland-c2", terms=[{"name": "delta-antuono", "delta": 0.1}])
    """

    def __init__(self, registry=None, terms=(), precision="float64", loop="auto", **methods):
        from .passes import LOOP_MODES
        from .plugins import get_registry

        if precision not in PRECISIONS:
            raise ValueError(f"scheme.precision = {precision!r}; allowed: {', '.join(map(repr, PRECISIONS))}")
        self.precision = precision
        if loop not in LOOP_MODES:
            raise ValueError(f"scheme.loop = {loop!r}; allowed: {', '.join(map(repr, LOOP_MODES))}")
        self.loop = loop  #: the pair loops' form (sphkit.passes.LoopChoice): results are the same in each

        unknown = set(methods) - set(ROLES)
        if unknown:
            raise TypeError(f"unknown scheme part(s) {sorted(unknown)}; allowed: {', '.join(ROLES)}, terms")
        reg = registry or get_registry()
        for role, kind in ROLES.items():
            setattr(self, role, reg.create(kind, methods.get(role, DEFAULTS[role])))
        if isinstance(terms, (str, dict)):
            raise TypeError("terms: a list of term names or {'name': ...} dicts")
        self.terms = [reg.create("term", t) for t in terms]
        if self.formulation.needs_wall_state and not self.boundary.provides_wall_state:
            raise ValueError(f"scheme.boundary = {self.boundary.name!r} gives the walls no pressure or density, and "
                             f"scheme.formulation = {self.formulation.name!r} reads them; use a boundary that sets a "
                             f"wall state (e.g. 'dummy-adami') or a formulation that mirrors the fluid itself "
                             f"(e.g. 'riemann' with wall_state = 'mirror')")

    def parts(self, bodies=()):
        """The methods that contribute passes: the roles, the extra terms, one body of each class."""
        out = [getattr(self, r) for r in PART_ROLES] + list(self.terms)
        seen = set()
        for b in bodies:
            if type(b) not in seen:
                seen.add(type(b))
                out.append(b)
        return out

    def extra_fields(self, bodies=(), dim: int = 2) -> tuple:
        names = []
        for part in self.parts(bodies):
            for n in part.extra_fields(dim):
                if n in names:
                    raise ValueError(f"extra field {n!r} is declared by two parts of the scheme ({part.name})")
                names.append(n)
        return tuple(names)

    def integrated(self, bodies=(), dim: int = 2) -> dict:
        """``{field: rate}`` of every field a part of the scheme has the integrator advance
        (:meth:`~sphkit.interfaces.SchemePart.integrates`); a field given a rate by two parts is refused."""
        out, owner = {}, {}
        for part in self.parts(bodies):
            for name, rate in part.integrates(dim).items():
                key = name if isinstance(name, str) else tuple(name)
                if key in out:
                    raise ValueError(f"{part.name!r} and {owner[key]!r} both give the rate of the integrated field "
                                     f"{key!r}")
                out[key], owner[key] = tuple(rate) if not isinstance(rate, str) else (rate,), part.name
        return out

    def describe(self) -> dict:
        out = {role: {"name": getattr(self, role).name, **getattr(self, role).model_dump()} for role in ROLES}
        out["terms"] = [{"name": t.name, **t.model_dump()} for t in self.terms]
        out["precision"] = self.precision
        out["loop"] = self.loop
        return out

    def methods(self) -> dict:
        """Every method object by its place in the scheme (``terms.0``, ... for the extra terms)."""
        out = {r: getattr(self, r) for r in ROLES}
        out.update({f"terms.{k}": t for k, t in enumerate(self.terms)})
        return out

    def __repr__(self):
        parts = [f"{r}={getattr(self, r).name!r}" for r in ROLES]
        if self.terms:
            parts.append(f"terms={[t.name for t in self.terms]!r}")
        if self.precision != "float64":
            parts.append(f"precision={self.precision!r}")
        if self.loop != "auto":
            parts.append(f"loop={self.loop!r}")
        return "Scheme(" + ", ".join(parts) + ")"

    # ------------------------------------------------------------------ compile
    def compile(self, ctx, bodies=()):
        """(:class:`~sphkit.passes.Pipeline`, the context it was compiled with: ``ctx`` with the kernel's
        compiled functions) of this scheme for the build context ``ctx`` (cached)."""
        from .passes import build_passes  # imports numba: not at import time

        parts = self.parts(bodies)
        key = (tuple(p.cache_key() for p in parts), ctx.compile_key())
        hit = _CACHE.get(key)
        if hit is None:
            refused = [f"{p.name!r} ({type(p).__module__.rsplit('.', 1)[-1]})" for p in parts
                       if ctx.dim not in p.dims]
            if refused:
                raise ValueError(f"a {ctx.dim}D scene: {', '.join(refused)} work in "
                                 f"{' and '.join(sorted({f'{d}D' for p in parts if ctx.dim not in p.dims for d in p.dims}))}"
                                 f" scenes only; allowed in {ctx.dim}D: the methods whose dims include {ctx.dim} "
                                 f"(`sphkit plugins -v`)")
            if ctx.w is None:
                ctx = ctx.with_kernel_functions()
            ctx = replace(ctx, wall_state=self.boundary.make_wall_state(ctx))
            contributions = [c for part in parts for c in part.make(ctx)]
            from .passes import STATE

            integrated = [f for name in self.integrated(bodies, ctx.dim)
                          for f in ((name,) if isinstance(name, str) else name)]
            hit = _CACHE[key] = (build_passes(contributions, ctx, state=STATE + tuple(integrated)), ctx)
        return hit

    # ------------------------------------------------------------------ build
    def context(self, particles, phases, dx: float, gravity=DEFAULT_GRAVITY, wall_phase: int | None = None,
                box=None, dt: float | None = None, cfl: float = DEFAULT_CFL, bodies=(), dt_rule: str = "fixed"):
        """The :class:`~sphkit.context.BuildContext` of ``particles`` (the phases with fluid particles set dt)."""
        fl = particles.kind == FLUID
        present = np.unique(particles.phase[fl]).tolist() if fl.any() else None
        return resolve(self.kernel, phases, dx, gravity=gravity, wall_phase=wall_phase, present=present,
                       dim=particles.dim, cfl=cfl, dt=dt, box=box, fields=self.extra_fields(bodies, particles.dim),
                       real=PRECISIONS[self.precision], dt_rule=dt_rule)

    def build(self, particles, phases, dx: float, gravity=DEFAULT_GRAVITY, wall_phase: int | None = None,
              box=None, dt: float | None = None, cfl: float = DEFAULT_CFL, sort_every: int = 50, bodies=(),
              check_every: int = 10, checks=None, dt_rule: str = "fixed"):
        """A :class:`~sphkit.solver.Solver` for ``particles`` with one EOS per phase index.

        ``box`` = (lo, hi) bounds the neighbour grid (default: the particles' bounding box
        plus one support). ``dt`` defaults to ``cfl * h / max c0`` over the phases present;
        ``dt_rule = "speed"`` sets it before each step (:data:`sphkit.context.DT_RULES`).
        """
        from .solver import Solver

        ctx = self.context(particles, phases, dx, gravity, wall_phase, box, dt, cfl, bodies, dt_rule=dt_rule)
        pipeline, ctx_k = self.compile(ctx, bodies)
        ctx = replace(ctx, w=ctx_k.w, dwdr=ctx_k.dwdr, grad_factor=ctx_k.grad_factor,  # this run's dt and box
                      grad_factor_real=ctx_k.grad_factor_real)
        fl = particles.kind == FLUID
        c0 = np.array(ctx.c0)
        particles.c[fl] = c0[particles.phase[fl]]
        particles.c[~fl] = ctx.c_ref
        particles.set_extra(ctx.fields)
        return Solver(self, pipeline, particles, ctx, sort_every=sort_every, bodies=bodies,
                      check_every=check_every, checks=checks)
