"""Initial pressure of a dam-break column at the instant the gate is lifted (Greco 2001; Pohle 1950).

Cao et al. Eq. 19, x measured from the column's front (x <= 0 inside), z from the floor:
P(x, z) = rho g (h - z) - 8 rho g h / pi^2 sum_m 1/(2m+1)^2 exp((2m+1) pi x / 2h) cos((2m+1) pi z / 2h)
zero at the front and the top, hydrostatic far back. Light phases: hydrostatic below the top.
"""

import numpy as np
from pydantic import Field

from sphkit.interfaces import InitialPressure


class DamBreakGreco(InitialPressure):
    """Eq. 19 for the heavy phase."""

    name = "dam-break-greco"
    reference = "Cao et al. Eq. 19; Greco 2001 (thesis); Pohle 1950"
    front: float = Field(description="x of the column's front face [m]")
    height: float = Field(gt=0, description="column height h_w [m]")
    floor: float = Field(0.0, description="z of the floor [m]")
    terms: int = Field(1000, ge=1, le=100000, description="terms of the series (the paper: 1001)")

    def heavy_np(self, x, z):
        rho_g_h = 1.0  # scaled by rho g h below
        h = self.height
        xx = np.minimum(np.asarray(x, float) - self.front, 0.0)[..., None]
        zz = (np.asarray(z, float) - self.floor)[..., None]
        k = 2 * np.arange(self.terms + 1) + 1
        series = np.sum(np.exp(k * np.pi * xx / (2 * h)) * np.cos(k * np.pi * zz / (2 * h)) / k**2, axis=-1)
        return rho_g_h * ((h - zz[..., 0]) / h - 8.0 / np.pi**2 * series)  # Eq. 19 / (rho g h)

    def pressure_np(self, pos, phase, rho0, gravity, info):
        g = float(np.hypot(*gravity))
        heavy = int(np.argmax(rho0))
        p = rho0[phase] * g * (info["top"] - pos[:, 1])
        hv = phase == heavy
        p[hv] = rho0[heavy] * g * self.height * self.heavy_np(pos[hv, 0], pos[hv, 1])
        return p
