"""Renormalised Gaussian kernel cut at 3h (Colagrossi & Landrini 2003; Colagrossi's thesis 2005).

2D: W(r) = (exp(-q^2) - exp(-9)) / (pi h^2 (1 - 10 exp(-9))), q = r/h < 3  (paper, refs [16, 28]).
"""

import numpy as np

from sphkit.interfaces import Kernel
from sphkit.jit import jit

_E9 = float(np.exp(-9.0))


class RenormalizedGaussian(Kernel):
    """Gaussian exp(-q^2) shifted to zero at q = 3 and renormalised to unit integral."""

    name = "renormalized-gaussian"
    reference = "Colagrossi & Landrini 2003, J Comput Phys 191; Cao et al. Eqs 3-7"
    support = 3.0

    def shape_np(self, q):
        q = np.asarray(q, float)
        return np.exp(-q * q) - _E9

    def dshape_np(self, q):
        q = np.asarray(q, float)
        return -2.0 * q * np.exp(-q * q)

    def normalisation(self, dim):
        if dim == 2:  # closed form: integral of (e^-q^2 - e^-9) 2 pi q dq over [0, 3]
            return 1.0 / (np.pi * (1.0 - 10.0 * _E9))
        return super().normalisation(dim)

    def make_shape(self):
        e9 = _E9

        @jit
        def f(q):
            return np.exp(-q * q) - e9

        @jit
        def df(q):
            return -2.0 * q * np.exp(-q * q)

        return f, df

    def make_dshape_over_q(self):
        @jit
        def g(q2):
            return -2.0 * np.exp(-q2)  # (df/dq) / q: no square root, no division

        return g
