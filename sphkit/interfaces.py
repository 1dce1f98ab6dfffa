"""The small contracts every method implements.

Each method is a pydantic model: its fields are its parameters, validated with
units, ranges and descriptions (``extra="forbid"`` refuses a misspelled
parameter). A method never runs inside the hot loop itself: it hands the
Scheme builder plain scalars and ``@jit`` functions (or a factory returning a
jitted closure), and the builder fuses them into the pair loops. Each compiled
function has a numpy reference beside it (``*_np``) that the tests hold it to.

Every part of a scheme that adds to a rate evaluation (formulation, viscosity, boundary
model, density filter, body, and any number of :class:`Term`) is a :class:`SchemePart`
with one build signature, ``make(ctx) -> [Contribution, ...]`` (:mod:`sphkit.passes`
gives the pair and particle function signatures, :mod:`sphkit.context` what ``ctx`` holds).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .jit import jit


def _hashable(v):
    if isinstance(v, dict):
        return tuple(sorted((k, _hashable(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(_hashable(x) for x in v)
    return v


def _takes_bool(ann) -> bool:
    """Whether the annotation ``ann`` admits a boolean anywhere (bool, Optional[bool], a Literal of them, Any)."""
    import typing

    if ann is bool or ann is typing.Any:
        return True
    if typing.get_origin(ann) is typing.Literal:
        return any(isinstance(a, bool) for a in typing.get_args(ann))
    if typing.get_origin(ann) is typing.Annotated:
        return _takes_bool(typing.get_args(ann)[0])
    if typing.get_origin(ann) in (list, tuple, dict):  # a container's items are checked one level down
        return False
    return any(_takes_bool(a) for a in typing.get_args(ann))


def _has_bool(v) -> bool:
    if isinstance(v, bool):
        return True
    return isinstance(v, (list, tuple)) and any(isinstance(x, bool) for x in v)


def refuse_bool_numbers(model, data):
    """A pydantic ``mode="before"`` check: ``true`` given where a field takes numbers (or a list of them) is refused,
    naming the field (pydantic's lax mode would read it as 1.0)."""
    import typing

    if isinstance(data, dict):
        for name, f in model.model_fields.items():
            v = data.get(name)
            if v is None or not _has_bool(v) or _takes_bool(f.annotation):
                continue
            args = typing.get_args(f.annotation)
            if not isinstance(v, bool) and any(_takes_bool(a) for a in args):  # a list whose items may be bools
                continue
            raise ValueError(f"{name} = {v!r}: a boolean where a number is expected "
                             f"({getattr(f.annotation, '__name__', f.annotation)})")
    return data


class Method(BaseModel, ABC):
    """Base of every pluggable method: validated parameters, a name, and state."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True, allow_inf_nan=False)
    name: ClassVar[str] = ""
    #: the paper or source of the method, shown by ``sphkit plugins``
    reference: ClassVar[str] = ""
    #: the dimensions of the scenes the method works in; a scheme with a method that lacks the scene's is refused
    #: at build time, naming the method
    dims: ClassVar[tuple] = (2, 3)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data):
        return refuse_bool_numbers(cls, data)

    def cache_key(self):
        """Hashable identity of the compiled code this method produces."""
        return (type(self).__module__, type(self).__qualname__, _hashable(self.model_dump()))

    # Restart is part of the contract (SPlisHSPlasH's saveState/loadState).
    def save_state(self) -> dict[str, Any]:
        """Run-time state to checkpoint (stateless methods return ``{}``)."""
        return {}

    def load_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`save_state` returned."""


# --------------------------------------------------------------------------- kernel
class Kernel(Method):
    """A radial smoothing kernel ``W(r, h) = sigma_d / h^d * f(r/h)`` with compact support."""

    h_over_dx: float = Field(1.33, gt=0.5, le=4.0, description="smoothing length h over particle spacing dx [-]")
    table_points: int = Field(0, ge=0, le=1_000_000,
                              description="the pair loops' gradient factor (dW/dr)/r from a table of this many points "
                                          "evenly spaced in r^2, linearly interpolated (0: evaluated exactly; else 16 "
                                          "or more; its error against the exact factor: tests/plugins/test_kernels.py)")
    #: support radius in units of h
    support: ClassVar[float]

    @field_validator("table_points")
    @classmethod
    def _table_size(cls, v):
        if 0 < v < 16:
            raise ValueError(f"table_points = {v}: 0 (exact) or at least 16")
        return v

    @abstractmethod
    def shape_np(self, q: np.ndarray) -> np.ndarray:
        """The unnormalised shape f(q), q = r/h (numpy reference)."""

    @abstractmethod
    def dshape_np(self, q: np.ndarray) -> np.ndarray:
        """df/dq (numpy reference)."""

    @abstractmethod
    def make_shape(self):
        """Return jitted ``(f(q), dfdq(q))`` equal to the numpy references."""

    def normalisation(self, dim: int) -> float:
        """sigma_d such that the integral of W over R^d is one (numerical quadrature by default)."""
        from scipy.integrate import quad

        surface = {1: 2.0, 2: 2.0 * np.pi, 3: 4.0 * np.pi}[dim]
        val, _ = quad(lambda q: float(self.shape_np(np.array(q))) * q ** (dim - 1), 0.0, self.support, limit=200)
        return 1.0 / (surface * val)

    # numpy references of the dimensional kernel
    def w_np(self, r, h, dim=2):
        r = np.asarray(r, dtype=float)
        q = r / h
        return np.where(q < self.support, self.normalisation(dim) / h**dim * self.shape_np(np.minimum(q, self.support)), 0.0)

    def dwdr_np(self, r, h, dim=2):
        r = np.asarray(r, dtype=float)
        q = r / h
        return np.where(q < self.support, self.normalisation(dim) / h ** (dim + 1) * self.dshape_np(np.minimum(q, self.support)), 0.0)

    def make(self, h: float, dim: int = 2):
        """Jitted ``(w(r), dwdr(r))`` for a fixed h, zero outside the support."""
        from .jit import jit

        f, df = self.make_shape()
        sig = self.normalisation(dim) / h**dim
        sigd = sig / h
        inv_h = 1.0 / h
        qmax = float(self.support)

        @jit
        def w(r):
            q = r * inv_h
            if q >= qmax:
                return 0.0
            return sig * f(q)

        @jit
        def dwdr(r):
            q = r * inv_h
            if q >= qmax:
                return 0.0
            return sigd * df(q)

        return w, dwdr

    def make_dshape_over_q(self):
        """Optional: a jitted ``g(q2) = (df/dq) / q`` as a function of q^2 (inside the support), which
        lets the pair loops skip a square root and a division (the Gaussian needs neither). ``None``:
        the builder derives it from ``make_shape``."""
        return None

    def grad_factor_np(self, r2, h, dim=2):
        """numpy reference of the gradient factor F(r^2) = (dW/dr) / r, so grad_i W_ij = F r_ij."""
        r = np.sqrt(np.asarray(r2, dtype=float))
        safe = np.where(r > 0, r, 1.0)
        return np.where(r > 0, self.dwdr_np(safe, h, dim) / safe, 0.0)

    def make_gradient(self, h: float, dim: int = 2, real=np.float64):
        """Jitted ``F(r2) = (dW/dr)(r) / r`` for a fixed h (zero outside the support), r2 = r^2 > 0; from a
        table when ``table_points`` > 0. ``real``: the float type it returns (the scheme's precision; its
        constants and table are of that type)."""
        if self.table_points:
            return self._tabulated(h, dim, real)
        sig2 = real(self.normalisation(dim) / h**dim / (h * h))  # (dW/dr)/r = sig/h^2 (df/dq)/q
        inv_h2 = real(1.0 / (h * h))
        q2max = real(float(self.support) ** 2)
        zero = real(0.0)
        g = self.make_dshape_over_q()
        if g is None:
            _, df = self.make_shape()

            @jit
            def g(q2):
                q = np.sqrt(q2)
                return df(q) / q

        @jit
        def grad_factor(r2):
            q2 = r2 * inv_h2
            if q2 >= q2max:
                return zero
            return real(sig2 * g(q2))

        return grad_factor

    def gradient_table(self, h: float, dim: int = 2):
        """(step in r^2, values) of the table behind ``make_gradient`` when ``table_points`` > 0, from the
        numpy reference (the first entry the limit r -> 0; the last the limit from inside the support, where
        the renormalised Gaussian's factor is -2 e^-9 of its largest, not 0)."""
        n = int(self.table_points)
        q2max = float(self.support) ** 2
        r2 = np.linspace(0.0, q2max * h * h, n)
        tab = np.empty(n)
        tab[1:-1] = self.grad_factor_np(r2[1:-1], h, dim)
        tab[-1] = self.grad_factor_np(r2[-1] * (1.0 - 1e-12), h, dim)  # the limit from inside the support
        tab[0] = self.grad_factor_np(r2[1] * 1e-12, h, dim)  # the limit r -> 0 (the reference is 0 at r = 0)
        return r2[1], tab

    def _tabulated(self, h, dim, real=np.float64):
        step, tab = self.gradient_table(h, dim)
        tab = tab.astype(real)
        inv_step = real(1.0 / step)
        last = tab.shape[0] - 1
        zero = real(0.0)

        @jit
        def grad_factor(r2):
            x = r2 * inv_step
            k = int(x)
            if k >= last:
                return zero
            a = tab[k]
            return a + (x - real(k)) * (tab[k + 1] - a)

        return grad_factor


# --------------------------------------------------------------------------- EOS
class EquationOfState(Method):
    """Pressure as a function of density for one phase (barotropic)."""

    rho0: float = Field(gt=0, description="reference density [kg/m^3]")
    sound_speed: float | None = Field(None, gt=0, description="reference (artificial) sound speed c0 [m/s]")
    stiffness: float | None = Field(None, gt=0, description="pressure scale B [Pa]; given instead of sound_speed, "
                                    "or set from another phase so both share one B")
    background_pressure: float = Field(0.0, ge=0, description="background pressure P0 added to p [Pa]")

    @model_validator(mode="after")
    def _one_scale(self):
        if (self.sound_speed is None) == (self.stiffness is None):
            raise ValueError("give exactly one of sound_speed [m/s] and stiffness [Pa]")
        return self

    @property
    def exponent(self) -> float:
        """The gamma of ``B = rho0 c0^2 / gamma`` (1 for a linear EOS)."""
        return 1.0

    @property
    def B(self) -> float:
        if self.stiffness is not None:
            return float(self.stiffness)
        return self.rho0 * self.sound_speed**2 / self.exponent

    @property
    def c0(self) -> float:
        """Reference sound speed sqrt(gamma B / rho0)."""
        return float(np.sqrt(self.exponent * self.B / self.rho0))

    def with_stiffness(self, B: float) -> "EquationOfState":
        return self.model_copy(update={"stiffness": float(B), "sound_speed": None})

    @abstractmethod
    def pressure_np(self, rho):
        """p(rho) (numpy reference)."""

    @abstractmethod
    def density_np(self, p):
        """rho(p), the inverse of :meth:`pressure_np`."""

    @abstractmethod
    def sound_speed_np(self, rho):
        """c(rho) = sqrt(dp/drho) (numpy reference)."""

    @abstractmethod
    def internal_energy_np(self, rho):
        """Specific internal energy e(rho) = integral of p/rho^2 drho, up to a constant [J/kg]."""

    @abstractmethod
    def make(self):
        """Jitted ``(pressure(rho), density(p))``."""


# --------------------------------------------------------------------------- scheme parts
class SchemePart(Method):
    """A method that contributes to the pass pipeline (:mod:`sphkit.passes`).

    ``make(ctx)`` is the one build signature of every contribution: it reads the
    :class:`~sphkit.context.BuildContext` (h, support radius, phases, gravity, the compiled kernel, the
    columns of extra fields) and returns a list of :class:`~sphkit.passes.Contribution`.
    """

    #: what the part is, for ``sphkit plugins -v`` (e.g. "density diffusion")
    role: ClassVar[str] = ""

    def extra_fields(self, dim: int = 2) -> tuple:
        """Names of the extra per-particle fields this part needs in a ``dim``-D scene (allocated by core as
        columns of ``d.extra``; their column comes from ``ctx.field_index(name)``)."""
        return ()

    def integrates(self, dim: int = 2) -> dict:
        """The fields this part has the integrator advance in a ``dim``-D scene, ``{field: rate}``: a field is ``pos``, ``vel`` or
        ``rho`` (the part then gives its rate in place of the default: ``vel``, ``acc``, ``drho``), or one or more
        of the part's extra fields (a tuple: a vector); its rate names extra fields of the part, one per column
        of the field, declared consecutively. The rate is what the part's passes write in each evaluation."""
        return {}

    @abstractmethod
    def make(self, ctx) -> list:
        """The part's contributions to the passes, for the build context ``ctx``."""


class Term(SchemePart):
    """A contribution to the rates or a pre-pass that is not one of the scheme's fixed roles: a body force,
    density diffusion, surface tension, shifting. Registered under the kind ``term``; a scheme lists any
    number (``Scheme(terms=[...])``, a scene's ``scheme.terms``)."""


# --------------------------------------------------------------------------- formulation
class Formulation(SchemePart):
    """The discrete continuity and momentum (pressure) equations, and the pressure they read."""

    role = "continuity and pressure gradient"

    @property
    def needs_wall_state(self) -> bool:
        """Whether the rates read the wall particles' pressure and density (set by the boundary model's
        ``walls`` pass); a formulation that forms the wall state per pair itself says False."""
        return True


class PairFormulation(Formulation):
    """A formulation given by two scalar pair functions of the two particles' states (the adapters of
    ``sphkit_plugins.pair_terms`` turn them into rates-pass terms)."""

    @abstractmethod
    def make_pair(self):
        """Jitted ``continuity(rho_i, rho_j, m_i, m_j, dv, gw) -> drho_i/dt`` contribution
        and ``momentum(p_i, p_j, rho_i, rho_j, m_i, m_j, gw) -> a_i`` contribution,
        with ``dv = v_i - v_j`` and ``gw = grad_i W_ij`` (vectors as tuples of the scene's dimension,
        :mod:`sphkit.vec`)."""

    @abstractmethod
    def continuity_np(self, rho_i, rho_j, m_i, m_j, dv, gw):
        """numpy reference of ``continuity`` (vectors: arrays whose last axis holds the components)."""

    @abstractmethod
    def momentum_np(self, p_i, p_j, rho_i, rho_j, m_i, m_j, gw):
        """numpy reference of ``momentum``: an array of a_i's components on the last axis."""


# --------------------------------------------------------------------------- viscosity
class Viscosity(SchemePart):
    """A viscous (or artificial-viscous) pair acceleration.

    ``walls`` says what the term does between a fluid particle and a wall or body particle:
    ``"no-slip"`` applies it with the solid's own (rigid) velocity, ``"free-slip"`` leaves it
    out (no tangential stress from the wall): the term's contribution then declares fluid sources only.
    """

    role = "viscosity"
    walls: Literal["no-slip", "free-slip"] = Field(
        "no-slip", description="the viscous term between fluid and wall/body particles: 'no-slip' (with the "
                               "solid's rigid velocity) or 'free-slip' (left out)")

    @abstractmethod
    def make_pair(self, h: float, c_ref: float | None = None, real=np.float64, dim: int = 2):
        """Jitted ``visc(dv, rv, r2, gw, rho_i, rho_j, c_i, c_j, m_i, m_j) -> a_i``
        on particle i, with ``dv = v_i - v_j``, ``rv = x_i - x_j``, ``gw = grad_i W_ij`` (tuples of the scene's
        dimension, :mod:`sphkit.vec`);
        ``c_ref`` is the reference sound speed of the wall (heaviest) phase."""

    @abstractmethod
    def accel_np(self, h, dv, rv, r2, gw, rho_i, rho_j, c_i, c_j, m_i, m_j):
        """numpy reference of the compiled function (vectors: arrays with the components on the last axis)."""


# --------------------------------------------------------------------------- boundary
class BoundaryModel(SchemePart):
    """How wall and body particles get their pressure, density (and density rate): contributions to the
    ``walls`` pass (:data:`sphkit.passes.WALLS`)."""

    role = "wall state"
    #: whether the ``walls`` pass gives wall and body particles a pressure and density of their own (a
    #: formulation whose ``needs_wall_state`` is true reads them)
    provides_wall_state: ClassVar[bool] = True
    layers: int = Field(3, ge=1, le=8, description="number of wall particle layers")

    def make_wall_state(self, ctx):
        """None (the formulation reads a wall neighbour's ``d.p[j]``, ``d.rho[j]``), or a jitted
        ``state(i, j, d) -> (p_j, rho_j)``: neighbour j's pressure and density as fluid particle i sees them,
        for a model that gives a wall particle one state per phase. Read by the formulation's pair terms."""
        return None


# --------------------------------------------------------------------------- density filter
class DensityFilter(SchemePart):
    """A density re-initialisation applied every ``every`` steps (``every = 0``: never): passes with
    ``when = "step"``."""

    role = "density filter"
    every: int = Field(20, ge=0, description="apply the filter every this many steps; 0 disables it")

    @property
    def includes_walls(self) -> bool:
        """Whether wall and body particles are neighbours in the filter's sums."""
        return False


# --------------------------------------------------------------------------- integrator
class Integrator(Method):
    """Advances a list of :class:`sphkit.fields.Field` with rates from ``evaluate()``."""

    #: rate evaluations (force computations) per step
    evaluations_per_step: ClassVar[int]

    @abstractmethod
    def step(self, fields, evaluate, dt: float) -> None:
        """Advance every field by dt. ``evaluate()`` fills each field's rate from the current values."""

    def reset(self) -> None:
        """Forget cached rates (after particles were re-sorted, filtered or reloaded)."""


# --------------------------------------------------------------------------- body
class Body(SchemePart):
    """A body made of particles (kind BODY), advanced in the same integrator stages as the fluid.

    The solver calls, in each rate evaluation: :meth:`update_particles` (pose -> particle positions,
    velocities and accelerations), the evaluation passes (the wall pass gives body particles pressure
    and density like walls; the body's own contribution from :meth:`make`, the ``reaction`` pass, stores
    the fluid's force on each body particle in ``d.acc``), then :meth:`set_loads` with the summed force
    and torque, from which the body sets its own rates. Bodies of one class contribute once.
    """

    role = "body"

    @abstractmethod
    def make_particles(self, dx: float, layers: int) -> np.ndarray:
        """Positions (n, dim) of the body's particles at t = 0."""

    @abstractmethod
    def contains(self, pts: np.ndarray, dx: float = 0.0) -> np.ndarray:
        """True for lattice points (spacing ``dx``) where no fluid is made: the body's material."""

    def interior(self, pts: np.ndarray, dx: float = 0.0) -> np.ndarray:
        """True for lattice points in the body's inside that is fluid domain (a hull's hold): fluid is made there
        only by a block that names this body (``blocks[].body``); the rest of it starts empty. None by default."""
        return np.zeros(len(pts), bool)

    @abstractmethod
    def setup(self, gravity, positions: np.ndarray, first_id: int = 0) -> None:
        """Allocate the state; ``positions`` are the body's particles at t = 0, whose ids are
        ``first_id, first_id + 1, ...``."""

    @abstractmethod
    def fields(self):
        """The body's own :class:`sphkit.fields.Field` list (pose before velocities)."""

    @abstractmethod
    def update_particles(self, d, body_id: int) -> None:
        """Set position, velocity and acceleration (``d.bacc``) of its particles from the rigid motion."""

    @abstractmethod
    def set_loads(self, force: np.ndarray, torque) -> None:
        """Receive the fluid's force and torque (about G: a number in 2D, a vector in 3D) and set the rates of its
        fields."""

    @abstractmethod
    def record(self) -> dict:
        """The body's state for its time series (centre, velocity, angle, angular velocity, loads)."""

    @abstractmethod
    def centre(self) -> np.ndarray:
        """Its centre of gravity G now (the point the torque is taken about), (x, z) or (x, y, z)."""


# --------------------------------------------------------------------------- initial pressure
class InitialPressure(Method):
    """The initial (gauge) pressure field, from which initial densities follow through the EOS."""

    @abstractmethod
    def pressure_np(self, pos: np.ndarray, phase: np.ndarray, rho0: np.ndarray, gravity, info: dict) -> np.ndarray:
        """Gauge pressure at each fluid particle; ``rho0[phase]`` the phase reference densities;
        ``info["top"]`` the highest z of the domain, ``info["surface"][k]`` the top of phase k's blocks."""
