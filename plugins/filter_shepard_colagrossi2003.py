"""Shepard density filter over one phase (Colagrossi & Landrini 2003; Cao et al. Eqs 12-13).

rho_i = sum_j m_j W_ij / sum_j V_j W_ij, j of the same phase as i, self included; every n steps.

Walls: dummy wall particles carry the wall phase's (water's) density from Eq. 17, so they are
counted as particles of that phase (``include_walls = true``, sphkit's reading). Without them
(``include_walls = false``, the most literal reading) the sum near a wall sees only the fluid
above and the filter pulls the floor pressure of a tank at rest ~7% low at H/dx = 20.
"""

from pydantic import Field

from sphkit.interfaces import DensityFilter
from sphkit.jit import jit


class Shepard(DensityFilter):
    """Zeroth-order (Shepard) density re-initialisation within each phase."""

    name = "shepard"
    reference = "Cao et al. Eqs 12-13; Colagrossi & Landrini 2003"
    include_walls: bool = Field(True, description="count wall/body particles as particles of the wall phase")

    @property
    def includes_walls(self):
        return self.include_walls

    def make(self, w):
        @jit
        def pair(i, j, rx, rz, r, d):
            if d.phase[i] != d.phase[j]:
                return 0.0, 0.0, 0.0
            wij = w(r)
            return d.mass[j] * wij, d.mass[j] / d.rho[j] * wij, 0.0

        @jit
        def finalize(i, s0, s1, s2, d):
            d.tmp[i] = s0 / s1 if s1 > 0.0 else d.rho[i]  # Eqs 12-13

        return pair, finalize


class NoFilter(DensityFilter):
    """No density filter."""

    name = "none"
    reference = "-"

    every: int = Field(0, ge=0, le=0, description="never applied")

    def make(self, w):
        @jit
        def pair(i, j, rx, rz, r, d):
            return 0.0, 0.0, 0.0

        @jit
        def finalize(i, s0, s1, s2, d):
            d.tmp[i] = d.rho[i]

        return pair, finalize
