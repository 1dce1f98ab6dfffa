"""The run loop: re-sorting, rate evaluation, integration, filtering, timing, checks."""

from __future__ import annotations

import time
from collections import defaultdict

import numpy as np

from .fields import Field
from .jit import jit
from .neighbors import CellGrid
from .particles import FLUID

PHASES = ("neighbours", "eos", "walls", "rates", "integration", "filter", "output")


class SimulationError(RuntimeError):
    """A health check failed; the message names the check, the step, the time and particles."""


_chk = {}


def _check_kernel():
    if not _chk:
        @jit
        def first_bad(pos, vel, rho, lo0, lo1, hi0, hi1):
            # -1 if all fine; else index*4 + code (1 non-finite, 2 outside the box, 3 density <= 0)
            for i in range(pos.shape[0]):
                ok = np.isfinite(pos[i, 0]) and np.isfinite(pos[i, 1]) and np.isfinite(vel[i, 0]) \
                    and np.isfinite(vel[i, 1]) and np.isfinite(rho[i])
                if not ok:
                    return i * 4 + 1
                if pos[i, 0] < lo0 or pos[i, 0] > hi0 or pos[i, 1] < lo1 or pos[i, 1] > hi1:
                    return i * 4 + 2
                if rho[i] <= 0.0:
                    return i * 4 + 3
            return -1

        _chk["bad"] = first_bad
    return _chk["bad"]


class Solver:
    """Owns the particles, the neighbour grid and the compiled passes of one scheme."""

    def __init__(self, scheme, compiled, particles, phases, dx, h, gravity, dt, dt_cfl, box=None,
                 sort_every=50, wall_phase=0, bodies=(), check_every=100):
        self.scheme, self.c = scheme, compiled
        self.particles = particles
        self.phases = phases
        self.dx, self.h, self.dt, self.dt_cfl = float(dx), float(h), float(dt), float(dt_cfl)
        self.gravity = tuple(map(float, gravity))
        self.wall_phase = wall_phase
        self.bodies = list(bodies)
        self.sort_every = int(sort_every)
        self.check_every = int(check_every)
        radius = scheme.kernel.support * self.h
        if box is None:
            lo = particles.pos.min(axis=0) - radius
            hi = particles.pos.max(axis=0) + radius
        else:
            lo, hi = (np.asarray(b, float) for b in box)
        self.box = (np.asarray(lo, float), np.asarray(hi, float))
        self.grid = CellGrid(self.box[0], self.box[1], radius, particles.n)
        p = particles
        self.fields = [
            Field("pos", p.pos, p.vel, p.mobile, drift=True),
            Field("vel", p.vel, p.acc, p.mobile),
            Field("rho", p.rho, p.drho),
        ]
        for b in self.bodies:
            self.fields.extend(b.fields())
        self.time = 0.0
        self.step_count = 0
        self.evaluations = 0
        self.pair_count = 0
        self.timers = defaultdict(float)
        self.evaluate()  # pressures, wall states and rates at t = 0

    # ------------------------------------------------------------------ passes
    def evaluate(self):
        """Rates of every field from the current state (one force evaluation)."""
        t0 = time.perf_counter()
        p = self.particles
        d = p.data()
        self.grid.bin(p.pos)
        g = self.grid.data()
        t1 = time.perf_counter()
        self.c.eos_pass(d)
        t2 = time.perf_counter()
        self.c.wall_pass(d, g)
        t3 = time.perf_counter()
        self.c.fluid_pass(d, g)
        t4 = time.perf_counter()
        tm = self.timers
        tm["neighbours"] += t1 - t0
        tm["eos"] += t2 - t1
        tm["walls"] += t3 - t2
        tm["rates"] += t4 - t3
        self.evaluations += 1

    def sort(self):
        """Re-sort every particle array by cell for memory locality."""
        t0 = time.perf_counter()
        self.grid.bin(self.particles.pos)
        self.particles.permute(self.grid.order.copy())
        self.timers["neighbours"] += time.perf_counter() - t0

    def apply_filter(self):
        t0 = time.perf_counter()
        d = self.particles.data()
        self.grid.bin(self.particles.pos)
        self.c.filter_pass(d, self.grid.data())
        self.c.filter_copy(d)
        self.timers["filter"] += time.perf_counter() - t0

    def step(self):
        if self.sort_every and self.step_count % self.sort_every == 0:
            self.sort()
        t0 = time.perf_counter()
        ev0 = dict(self.timers)
        self.scheme.integrator.step(self.fields, self.evaluate, self.dt)
        spent_in_eval = sum(self.timers[k] - ev0.get(k, 0.0) for k in ("neighbours", "eos", "walls", "rates"))
        self.timers["integration"] += time.perf_counter() - t0 - spent_in_eval
        self.step_count += 1
        self.time = self.step_count * self.dt
        every = self.scheme.filter.every
        if every and self.step_count % every == 0:
            self.apply_filter()
        if self.check_every and self.step_count % self.check_every == 0:
            self.check()

    def check(self):
        """Health check: finite values, particles inside the grid box, positive density."""
        p = self.particles
        lo, hi = self.box
        code = _check_kernel()(p.pos, p.vel, p.rho, lo[0], lo[1], hi[0], hi[1])
        if code >= 0:
            i, what = divmod(code, 4)
            msg = {1: "non-finite position, velocity or density", 2: "particle left the domain",
                   3: "density <= 0"}[what]
            raise SimulationError(
                f"health check failed at step {self.step_count}, t = {self.time:.6g} s: {msg} "
                f"(particle id {int(p.ids[i])}, kind {int(p.kind[i])}, phase {int(p.phase[i])}, "
                f"pos {p.pos[i].tolist()}, vel {p.vel[i].tolist()}, rho {float(p.rho[i]):.6g})")

    # ------------------------------------------------------------------ loop
    def run(self, end_time: float, callback=None, progress=None):
        """Step until ``end_time``; ``callback(solver)`` after each step (output, probes)."""
        nsteps = int(np.ceil((end_time - self.time) / self.dt - 1e-9))
        for _ in range(max(nsteps, 0)):
            self.step()
            if callback is not None:
                t0 = time.perf_counter()
                callback(self)
                self.timers["output"] += time.perf_counter() - t0
            if progress is not None:
                progress(self)
        return self

    def n_steps(self, end_time: float) -> int:
        return int(np.ceil((end_time - self.time) / self.dt - 1e-9))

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
            "wall_s": wall,
            "particle_steps_per_s": p.n * self.step_count / wall if wall > 0 else float("nan"),
            "timers_s": {k: self.timers.get(k, 0.0) for k in PHASES},
        }
