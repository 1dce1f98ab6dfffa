"""Velocity Verlet, kick-drift-kick (Swope et al. 1982): one rate evaluation per step.

kick   q <- q + dt/2 R        (velocities, densities)
drift  x <- x + dt v          (fields marked drift)
evaluate, then kick again. The rates of the end of a step start the next one.
"""

from pydantic import PrivateAttr

from sphkit.fields import increment
from sphkit.interfaces import Integrator


class VerletKDK(Integrator):
    """Symplectic velocity Verlet."""

    name = "verlet"
    reference = "Swope, Andersen, Berens & Wilson 1982, J Chem Phys 76"
    evaluations_per_step = 1
    _primed: bool = PrivateAttr(False)

    def step(self, fields, evaluate, dt):
        if not self._primed:
            evaluate()
        kicks = [f for f in fields if not f.drift]
        for f in kicks:
            increment(f, 0.5 * dt)
        for f in fields:
            if f.drift:
                increment(f, dt)
        evaluate()
        for f in kicks:
            increment(f, 0.5 * dt)
        self._primed = True

    def reset(self):
        self._primed = False

    def save_state(self):
        return {"primed": self._primed}

    def load_state(self, state):
        self._primed = bool(state.get("primed", False))
