"""Wendland C2 kernel (Wendland 1995), support 2h as in DualSPHysics.

f(q) = (1 - q/2)^4 (2q + 1), q < 2; sigma_2D = 7 / (4 pi), sigma_3D = 21 / (16 pi).
"""

import numpy as np

from sphkit.interfaces import Kernel
from sphkit.jit import jit


class WendlandC2(Kernel):
    """Wendland's C2 compactly supported kernel."""

    name = "wendland-c2"
    reference = "Wendland 1995, Adv Comput Math 4; Dehnen & Aly 2012"
    support = 2.0

    def shape_np(self, q):
        q = np.asarray(q, float)
        return (1.0 - 0.5 * q) ** 4 * (2.0 * q + 1.0)

    def dshape_np(self, q):
        q = np.asarray(q, float)
        return -5.0 * q * (1.0 - 0.5 * q) ** 3

    def normalisation(self, dim):
        return {2: 7.0 / (4.0 * np.pi), 3: 21.0 / (16.0 * np.pi)}.get(dim) or super().normalisation(dim)

    def make_shape(self):
        @jit
        def f(q):
            t = 1.0 - 0.5 * q
            t2 = t * t
            return t2 * t2 * (2.0 * q + 1.0)

        @jit
        def df(q):
            t = 1.0 - 0.5 * q
            return -5.0 * q * t * t * t

        return f, df

    def make_dshape_over_q(self):
        @jit
        def g(q2):
            t = 1.0 - 0.5 * np.sqrt(q2)
            return -5.0 * t * t * t  # (df/dq) / q

        return g
