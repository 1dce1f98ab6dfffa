"""Monaghan's predictor-corrector (Monaghan 1989; Cao et al. section 2.1, ref [31]).

predict  phi* = phi^n + dt/2 R(phi^n);   correct  phi^{n+1} = phi^n + dt R(phi*)
(so that phi^{n+1} = 2 phi^{n+1/2} - phi^n); second order, two rate evaluations per step.
Fields are updated in list order: positions before the velocities their rate refers to.
"""

from sphkit.fields import save, set_from_base
from sphkit.interfaces import Integrator


class PredictorCorrector(Integrator):
    """Two-stage predictor-corrector (explicit midpoint)."""

    name = "predictor-corrector"
    reference = "Monaghan 1989, J Comput Phys 82"
    evaluations_per_step = 2

    def step(self, fields, evaluate, dt):
        for f in fields:
            save(f)
        evaluate()
        for f in fields:
            set_from_base(f, 0.5 * dt)
        evaluate()
        for f in fields:
            set_from_base(f, dt)
