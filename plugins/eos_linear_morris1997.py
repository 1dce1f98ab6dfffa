"""Linear (isothermal) equation of state p = c0^2 (rho - rho0) + P0 (Morris, Fox & Zhu 1997)."""

import numpy as np

from sphkit.interfaces import EquationOfState
from sphkit.jit import jit


class LinearEOS(EquationOfState):
    """p = B (rho/rho0 - 1) + P0 with B = rho0 c0^2."""

    name = "linear"
    reference = "Morris, Fox & Zhu 1997, J Comput Phys 136"

    def pressure_np(self, rho):
        return self.B * (np.asarray(rho, float) / self.rho0 - 1.0) + self.background_pressure

    def sound_speed_np(self, rho):
        return np.sqrt(self.B / self.rho0) + 0.0 * np.asarray(rho, float)

    def density_np(self, p):
        return self.rho0 * ((np.asarray(p, float) - self.background_pressure) / self.B + 1.0)

    def internal_energy_np(self, rho):
        # e = int p / rho^2 drho = B/rho0 ln(rho) + (B - P0)/rho
        rho = np.asarray(rho, float)
        return self.B / self.rho0 * np.log(rho) + (self.B - self.background_pressure) / rho

    def make(self):
        B, rho0, p0 = self.B, self.rho0, self.background_pressure
        k = B / rho0

        @jit
        def pressure(rho):
            return k * (rho - rho0) + p0

        @jit
        def density(p):
            return rho0 * ((p - p0) / B + 1.0)

        return pressure, density
