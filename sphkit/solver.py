"""The run loop: re-sorting, rate evaluation, integration, filtering, timing, checks."""

from __future__ import annotations

import time
from collections import defaultdict

import numpy as np

from .context import courant_number, time_step
from .fields import Field
from .jit import jit
from .neighbors import CellGrid
from .particles import FLUID

PHASES = ("neighbours", "eos", "walls", "rates", "bodies", "integration", "filter", "output")


class SimulationError(RuntimeError):
    """A health check failed; the message names the check, the step, the time and particles."""


_chk = {}

#: the health checks, their default action and bound (a scene's ``checks`` overrides them)
CHECKS = {
    "nonfinite": ("stop", None),             # NaN or inf in position, velocity, density or pressure
    "outside": ("stop", None),               # a particle left the neighbour-grid box
    "density": ("stop", (0.8, 1.25)),         # rho / rho0 of its phase outside these bounds
    "mach": ("warn", 0.3),                   # max |v| / c0 of a fluid particle's phase
    "courant": ("stop", 0.5),                # dt (c_max + |v|_max) / h
}


def _check_kernel():
    if not _chk:
        @jit
        def scan(pos, vel, rho, prs, kind, phase, rho0, c0, lo, hi):
            # returns (first non-finite, first outside, index of min rho/rho0, index of max rho/rho0,
            #          index of max Mach, max speed); -1 where none
            n, dim = pos.shape
            bad = -1
            out = -1
            imin = -1
            imax = -1
            imach = -1
            rmin = np.inf
            rmax = -np.inf
            mmax = -1.0
            vmax = 0.0
            for i in range(n):
                finite = np.isfinite(rho[i]) and np.isfinite(prs[i])
                v2 = 0.0
                outside = False
                for a in range(dim):
                    finite = finite and np.isfinite(pos[i, a]) and np.isfinite(vel[i, a])
                    v2 += vel[i, a] * vel[i, a]
                    outside = outside or pos[i, a] < lo[a] or pos[i, a] > hi[a]
                if not finite:
                    if bad < 0:
                        bad = i
                    continue
                if out < 0 and outside:
                    out = i
                if kind[i] != 0:
                    continue
                r = rho[i] / rho0[phase[i]]
                if r < rmin:
                    rmin = r
                    imin = i
                if r > rmax:
                    rmax = r
                    imax = i
                v = np.sqrt(v2)
                if v > vmax:
                    vmax = v
                m = v / c0[phase[i]]
                if m > mmax:
                    mmax = m
                    imach = i
            return bad, out, imin, imax, imach, vmax

        _chk["scan"] = scan
    return _chk["scan"]


@jit
def _fastest_wave(vel, kind, phase, c0):
    """max over the fluid particles of c0[phase_i] + |v_i| (what ``dt_rule = "speed"`` divides h by)."""
    most = 0.0
    for i in range(vel.shape[0]):
        if kind[i] == FLUID:
            v2 = 0.0
            for a in range(vel.shape[1]):
                v2 += vel[i, a] * vel[i, a]
            w = c0[phase[i]] + np.sqrt(v2)
            if w > most:
                most = w
    return most


@jit
def _body_loads(pos, force, body, G, out):
    """Force and torque about G of each body: sums over its particles of the stored forces (out: the force, then
    the torque: in 2D one number, about the y axis out of the (x, z) plane; in 3D a vector)."""
    out[:] = 0.0
    dim = pos.shape[1]
    for i in range(pos.shape[0]):
        k = body[i]
        if k < 0:
            continue
        for a in range(dim):
            out[k, a] += force[i, a]
        if dim == 2:
            out[k, 2] += (pos[i, 0] - G[k, 0]) * force[i, 1] - (pos[i, 1] - G[k, 1]) * force[i, 0]
        else:
            rx = pos[i, 0] - G[k, 0]
            ry = pos[i, 1] - G[k, 1]
            rz = pos[i, 2] - G[k, 2]
            out[k, 3] += ry * force[i, 2] - rz * force[i, 1]
            out[k, 4] += rz * force[i, 0] - rx * force[i, 2]
            out[k, 5] += rx * force[i, 1] - ry * force[i, 0]


def _columns(particles, names, ctx, what):
    """The extra fields ``names`` as one (n, len(names)) view of ``particles.extra`` (consecutive columns)."""
    cols = [ctx.field_index(n) for n in names]
    if cols != list(range(cols[0], cols[0] + len(cols))):
        raise ValueError(f"{what}: the extra fields {names} are not declared one after another (columns {cols})")
    return particles.extra[:, cols[0]:cols[-1] + 1]


def _integrated_fields(particles, declared: dict, ctx) -> list:
    """What the integrator advances: positions (with the velocities), velocities (with the accelerations) and
    densities (with their rates), in this order, each rate replaced where a part declares its own, then the
    parts' own integrated extra fields (:meth:`~sphkit.scheme.Scheme.integrated`)."""
    p = particles
    fields = {"pos": [p.pos, p.vel, p.mobile, True], "vel": [p.vel, p.acc, p.mobile, False],
              "rho": [p.rho, p.drho, None, False]}
    for name, rate in declared.items():
        r = _columns(p, rate, ctx, f"the rate of {name!r}")
        if name in fields:
            if r.shape[1] != fields[name][0].reshape(p.n, -1).shape[1]:
                raise ValueError(f"the rate of {name!r}: {len(rate)} column(s) for a field of "
                                 f"{fields[name][0].reshape(p.n, -1).shape[1]}")
            fields[name][1] = r
        else:
            names = (name,) if isinstance(name, str) else name
            if len(names) != len(rate):
                raise ValueError(f"the integrated field {name!r}: {len(names)} column(s), its rate {len(rate)}")
            fields[name] = [_columns(p, names, ctx, f"the integrated field {name!r}"), r, None, False]
    return [Field(str(n), v, r, m, drift=drift) for n, (v, r, m, drift) in fields.items()]


class Solver:
    """Owns the particles, the neighbour grid and the compiled pass pipeline of one scheme."""

    def __init__(self, scheme, pipeline, particles, ctx, sort_every=50, bodies=(), check_every=10, checks=None):
        self.scheme, self.pipeline, self.ctx = scheme, pipeline, ctx
        pipeline.set_loop(getattr(scheme, "loop", "auto"))  # this run's choice of loop form, timed afresh
        self.particles = particles
        self.dt = float(ctx.dt)
        self.bodies = list(bodies)
        self.sort_every = int(sort_every)
        self.check_every = int(check_every)
        self.checks = {k: (a, b) for k, (a, b) in CHECKS.items()}
        for k, v in (checks or {}).items():
            if k not in CHECKS:
                raise ValueError(f"checks: unknown check {k!r}; allowed: {', '.join(CHECKS)}")
            self.checks[k] = v
        self.warnings = []
        self.stop_requested = False
        self._rho0 = np.array([e.rho0 for e in ctx.phases])
        self._c0 = np.array(ctx.c0)
        if ctx.box is None:
            lo = particles.pos.min(axis=0) - ctx.radius
            hi = particles.pos.max(axis=0) + ctx.radius
        else:
            lo, hi = (np.asarray(b, float) for b in ctx.box)
        self.box = (np.asarray(lo, float), np.asarray(hi, float))
        self.grid = CellGrid(self.box[0], self.box[1], ctx.radius, particles.n)
        self.fields = _integrated_fields(particles, scheme.integrated(bodies, particles.dim), ctx)
        for b in self.bodies:
            self.fields.extend(b.fields())
        self._loads = np.zeros((max(len(self.bodies), 1), 3 if particles.dim == 2 else 6))
        evaluation = pipeline.evaluation
        names = [q.name for q in evaluation]
        #: the evaluation passes before the rates pass (what :meth:`prepare` runs) and from it on
        cut = names.index("rates") if "rates" in names else len(names)
        self._before, self._after = evaluation[:cut], evaluation[cut:]
        self.time = 0.0
        self.step_count = 0
        self.evaluations = 0
        self.timers = defaultdict(float)
        self.evaluate()  # pressures, wall states and rates at t = 0

    # the build context's values, read where the solver's users expect them
    h = property(lambda self: self.ctx.h)
    dx = property(lambda self: self.ctx.dx)
    gravity = property(lambda self: self.ctx.gravity)
    phases = property(lambda self: list(self.ctx.phases))
    wall_phase = property(lambda self: self.ctx.wall_phase)

    # ------------------------------------------------------------------ passes
    def prepare(self):
        """What the rates pass reads, for the current positions: body particles moved with their bodies, the
        cell grid, and every evaluation pass before the rates (pressures, wall states, pre-passes). Returns the
        particle and grid data (d, g)."""
        t0 = time.perf_counter()
        p = self.particles
        d = p.data()
        for k, b in enumerate(self.bodies):
            b.update_particles(d, k)
        self.grid.bin(p.pos, p.kind)
        g = self.grid.data()
        self.timers["neighbours"] += time.perf_counter() - t0
        self.pipeline.run(self._before, d, g, self.timers)
        return d, g

    def evaluate(self):
        """Rates of every field from the current state (one force evaluation)."""
        d, g = self.prepare()
        self.pipeline.run(self._after, d, g, self.timers)
        if self.bodies:
            t4 = time.perf_counter()
            _body_loads(d.pos, d.acc, d.body, np.array([b.centre() for b in self.bodies]), self._loads)
            dim = self.particles.dim
            for k, b in enumerate(self.bodies):
                b.set_loads(self._loads[k, :dim], self._loads[k, 2] if dim == 2 else self._loads[k, 3:6])
            self.timers["bodies"] += time.perf_counter() - t4
        self.evaluations += 1

    def sort(self):
        """Re-sort every particle array by cell for memory locality."""
        t0 = time.perf_counter()
        self.grid.bin(self.particles.pos, self.particles.kind)
        self.particles.permute(self.grid.order.copy())
        self.timers["neighbours"] += time.perf_counter() - t0

    def after_step(self, passes=None):
        """Run the step passes due after this step (a density filter), on a fresh cell grid."""
        passes = self.pipeline.step_passes(self.step_count) if passes is None else passes
        if not passes:
            return
        if any(q.spec.fresh for q in passes):  # e.g. a filter that counts the walls: their state of now
            d, g = self.prepare()
        elif any(q.spec.loop == "pair" for q in passes):
            t0 = time.perf_counter()
            d = self.particles.data()
            self.grid.bin(self.particles.pos, self.particles.kind)
            g = self.grid.data()
            self.timers["neighbours"] += time.perf_counter() - t0
        else:  # particle passes only: no neighbour grid needed
            d, g = self.particles.data(), None
        self.pipeline.run(passes, d, g, self.timers)

    def apply_filter(self):
        """Run every step pass now (the density filter), whatever its schedule."""
        self.after_step([q for q in self.pipeline if q.spec.when == "step"])

    def next_dt(self) -> float:
        """The next step's dt: the run's constant one (``dt_rule = "fixed"``) or, with ``"speed"``, cfl h over the
        fluid's largest c_i + |v_i| now (:func:`sphkit.context.time_step`)."""
        if self.ctx.dt_rule == "fixed":
            return self.dt
        p = self.particles
        wave = max(float(_fastest_wave(p.vel, p.kind, p.phase, self._c0)), self.ctx.c_max)
        return time_step(self.ctx.h, wave, self.ctx.gravity, self.ctx.cfl)

    def step(self):
        self.dt = self.next_dt()
        if self.sort_every and self.step_count % self.sort_every == 0:
            self.sort()
        t0 = time.perf_counter()
        ev0 = dict(self.timers)
        self.scheme.integrator.step(self.fields, self.evaluate, self.dt)
        if self.bodies:
            d = self.particles.data()
            for k, b in enumerate(self.bodies):
                b.update_particles(d, k)
        spent_in_eval = sum(v - ev0.get(k, 0.0) for k, v in self.timers.items() if k not in ("integration", "output"))
        self.timers["integration"] += time.perf_counter() - t0 - spent_in_eval
        self.step_count += 1
        # a constant dt: time from the step count (no rounding drift over a long run); a changing one: summed
        self.time = self.step_count * self.dt if self.ctx.dt_rule == "fixed" else self.time + self.dt
        self.after_step()
        if self.check_every and self.step_count % self.check_every == 0:
            self.check()

    def check(self):
        """Health checks (a compiled scan): see :data:`CHECKS`. A failing check with action
        ``stop`` raises :class:`SimulationError`; ``warn`` records and prints it once."""
        p = self.particles
        lo, hi = self.box
        bad, out, imin, imax, imach, vmax = _check_kernel()(p.pos, p.vel, p.rho, p.p, p.kind, p.phase, self._rho0,
                                                            self._c0, np.asarray(lo, float), np.asarray(hi, float))
        found = []
        if bad >= 0:
            found.append(("nonfinite", "non-finite position, velocity, density or pressure", bad))
        if out >= 0:
            found.append(("outside", f"particle left the domain box {lo.tolist()}-{hi.tolist()}", out))
        dlo, dhi = self.checks["density"][1]
        if imin >= 0 and p.rho[imin] / self._rho0[p.phase[imin]] < dlo:
            found.append(("density", f"rho/rho0 = {p.rho[imin] / self._rho0[p.phase[imin]]:.4g} below {dlo}", imin))
        if imax >= 0 and p.rho[imax] / self._rho0[p.phase[imax]] > dhi:
            found.append(("density", f"rho/rho0 = {p.rho[imax] / self._rho0[p.phase[imax]]:.4g} above {dhi}", imax))
        if imach >= 0:
            ma = np.linalg.norm(p.vel[imach]) / self._c0[p.phase[imach]]
            if ma > self.checks["mach"][1]:
                found.append(("mach", f"Mach number {ma:.3g} above {self.checks['mach'][1]} "
                                      "(weakly-compressible limit; raise the sound speed)", imach))
        if bad < 0:
            courant = courant_number(self.dt, float(self._c0.max()), self.h, vmax)
            if courant > self.checks["courant"][1]:
                found.append(("courant", f"dt = {self.dt:.4g} s above the CFL bound: dt (c_max + |v|_max) / h = "
                                         f"{courant:.3g} > {self.checks['courant'][1]}", int(np.argmax(
                                             np.linalg.norm(p.vel, axis=1)))))
        for name, msg, i in found:
            action = self.checks[name][0]
            if action == "off":
                continue
            text = (f"health check '{name}' failed at step {self.step_count}, t = {self.time:.6g} s: {msg} "
                    f"(particle id {int(p.ids[i])}, kind {int(p.kind[i])}, phase {int(p.phase[i])}, "
                    f"pos {np.round(p.pos[i], 6).tolist()}, vel {np.round(p.vel[i], 6).tolist()}, "
                    f"rho {float(p.rho[i]):.6g})")
            if action == "stop":
                raise SimulationError(text)
            if name not in {w[0] for w in self.warnings}:
                print("warning: " + text)
            self.warnings.append((name, text))

    # ------------------------------------------------------------------ restart
    def save_state(self) -> dict:
        """Everything needed to continue this run exactly (arrays and method states)."""
        return {
            "particles": self.particles.state(),
            "time": self.time,
            "step_count": self.step_count,
            "evaluations": self.evaluations,
            "methods": {r: m.save_state() for r, m in self.scheme.methods().items()},
            "bodies": [b.save_state() for b in self.bodies],
        }

    def load_state(self, state: dict):
        if state["particles"]["pos"].shape != self.particles.pos.shape:
            raise ValueError("checkpoint does not match this scene: particle count differs "
                             f"({state['particles']['pos'].shape[0]} vs {self.particles.n})")
        self.particles.load(state["particles"])
        self.time = float(state["time"])
        self.step_count = int(state["step_count"])
        self.evaluations = int(state.get("evaluations", 0))
        methods = self.scheme.methods()
        for r, st in state.get("methods", {}).items():
            if r not in methods:
                raise ValueError(f"checkpoint has state of scheme part {r!r}, which this scheme lacks "
                                 f"(parts: {', '.join(methods)})")
            methods[r].load_state(st)
        for b, st in zip(self.bodies, state.get("bodies", [])):
            b.load_state(st)

    # ------------------------------------------------------------------ loop
    def run(self, end_time: float, callback=None, progress=None):
        """Step until ``end_time``; ``callback(solver)`` after each step (output, probes)."""
        nsteps = self.n_steps(end_time)
        k = 0
        # a constant dt: the steps counted up front; a changing one: until the time is reached
        while (k < nsteps) if self.ctx.dt_rule == "fixed" else (self.time < end_time - 1e-9 * self.dt):
            k += 1
            if self.stop_requested:  # SIGINT/SIGTERM/SIGHUP: stop between steps
                break
            self.step()
            if callback is not None:
                t0 = time.perf_counter()
                callback(self)
                self.timers["output"] += time.perf_counter() - t0
            if progress is not None:
                progress(self)
        return self

    def n_steps(self, end_time: float) -> int:
        """Steps to ``end_time`` at the present dt (with ``dt_rule = "speed"`` a lower bound: dt falls as the flow
        speeds up)."""
        return max(int(np.ceil((end_time - self.time) / self.dt - 1e-9)), 0)

    def stats(self, wall: float | None = None) -> dict:
        p = self.particles
        wall = wall if wall is not None else sum(self.timers.values())
        nf = int((p.kind == FLUID).sum())
        return {
            "particles": p.n,
            "fluid_particles": nf,
            "steps": self.step_count,
            "evaluations": self.evaluations,
            "dt": self.dt,
            "dt_rule": self.ctx.dt_rule,
            "wall_s": wall,
            "particle_steps_per_s": p.n * self.step_count / wall if wall > 0 else float("nan"),
            "timers_s": {**{k: self.timers.get(k, 0.0) for k in PHASES},
                         **{k: v for k, v in self.timers.items() if k not in PHASES}},
        }
