"""Tait equation of state with background pressure and light-phase cohesion (Cao et al. Eq. 10).

p = B [(rho/rho0)^gamma - 1] + P0 - chi rho^2   (Nugent & Posch 2000; Colagrossi & Landrini 2003)
Water: chi = 0. One B for both phases (B = c_w^2 rho_w0 / gamma_w) is set with ``stiffness``.
"""

import numpy as np
from pydantic import Field

from sphkit.interfaces import EquationOfState
from sphkit.jit import jit


class TaitCohesion(EquationOfState):
    """Tait EOS p = B((rho/rho0)^gamma - 1) + P0 - chi rho^2."""

    name = "tait"
    reference = "Cao et al. Eq. 10; Nugent & Posch 2000, Phys Rev E 62"
    gamma: float = Field(7.0, gt=0, description="Tait exponent gamma [-] (water 7, air 1.4)")
    chi: float = Field(0.0, ge=0, description="cohesion coefficient chi of the light phase [Pa m^6/kg^2]")

    @property
    def exponent(self):
        return self.gamma

    def pressure_np(self, rho):
        rho = np.asarray(rho, float)
        return self.B * ((rho / self.rho0) ** self.gamma - 1.0) + self.background_pressure - self.chi * rho**2

    def dpdrho_np(self, rho):
        rho = np.asarray(rho, float)
        return self.B * self.gamma / self.rho0 * (rho / self.rho0) ** (self.gamma - 1.0) - 2.0 * self.chi * rho

    def sound_speed_np(self, rho):
        return np.sqrt(self.dpdrho_np(rho))

    def density_np(self, p):
        p = np.asarray(p, float)
        rho = self.rho0 * np.maximum((p - self.background_pressure) / self.B + 1.0, 1e-12) ** (1.0 / self.gamma)
        for _ in range(50 if self.chi else 0):  # Newton on the cohesion term
            rho = rho - (self.pressure_np(rho) - p) / self.dpdrho_np(rho)
        return rho

    def internal_energy_np(self, rho):
        # e = int p / rho^2 drho = B rho0^-g rho^(g-1)/(g-1) + (B - P0)/rho - chi rho   (closed form)
        rho = np.asarray(rho, float)
        g, B = self.gamma, self.B
        if g == 1.0:
            first = B / self.rho0 * np.log(rho)
        else:
            first = B * self.rho0 ** (-g) * rho ** (g - 1.0) / (g - 1.0)
        return first + (B - self.background_pressure) / rho - self.chi * rho

    def make(self):
        B, rho0, g, p0, chi = self.B, self.rho0, self.gamma, self.background_pressure, self.chi
        inv_rho0, inv_g = 1.0 / rho0, 1.0 / g
        newton = 50 if chi else 0

        @jit
        def pressure(rho):
            return B * ((rho * inv_rho0) ** g - 1.0) + p0 - chi * rho * rho

        @jit
        def density(p):
            base = (p - p0) / B + 1.0
            if base < 1e-12:
                base = 1e-12
            rho = rho0 * base**inv_g
            for _ in range(newton):
                f = B * ((rho * inv_rho0) ** g - 1.0) + p0 - chi * rho * rho - p
                df = B * g * inv_rho0 * (rho * inv_rho0) ** (g - 1.0) - 2.0 * chi * rho
                step = f / df
                rho -= step
                if abs(step) < 1e-14 * rho:
                    break
            return rho

        return pressure, density
