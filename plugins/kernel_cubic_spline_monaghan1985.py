"""Cubic B-spline kernel (Monaghan & Lattanzio 1985), support 2h.

f(q) = 1 - 3/2 q^2 + 3/4 q^3 (q < 1), 1/4 (2 - q)^3 (1 <= q < 2); sigma_2D = 10 / (7 pi).
"""

import numpy as np

from sphkit.interfaces import Kernel
from sphkit.jit import jit


class CubicSpline(Kernel):
    """The M4 cubic spline."""

    name = "cubic-spline"
    reference = "Monaghan & Lattanzio 1985, Astron Astrophys 149"
    support = 2.0

    def shape_np(self, q):
        q = np.asarray(q, float)
        return np.where(q < 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, 0.25 * np.clip(2.0 - q, 0, None) ** 3)

    def dshape_np(self, q):
        q = np.asarray(q, float)
        return np.where(q < 1.0, -3.0 * q + 2.25 * q**2, -0.75 * np.clip(2.0 - q, 0, None) ** 2)

    def normalisation(self, dim):
        return {2: 10.0 / (7.0 * np.pi), 3: 1.0 / np.pi}.get(dim) or super().normalisation(dim)

    def make_shape(self):
        @jit
        def f(q):
            if q < 1.0:
                return 1.0 - 1.5 * q * q + 0.75 * q * q * q
            t = 2.0 - q
            return 0.25 * t * t * t

        @jit
        def df(q):
            if q < 1.0:
                return -3.0 * q + 2.25 * q * q
            t = 2.0 - q
            return -0.75 * t * t

        return f, df
