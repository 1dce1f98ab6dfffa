"""One place for the project's numba settings (py-pde's ``jit`` idea).

Everything compiled in sphkit and its built-in plugins goes through :func:`jit`
(serial scalar or array functions) or :func:`pjit` (loops with ``prange``).
numba is imported on first use, so importing sphkit compiles nothing.
"""

from __future__ import annotations

import functools

# fast-math without "nnan"/"ninf": NaN and inf stay detectable by the health checks
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
_OPTIONS = dict(nogil=True, fastmath=FASTMATH, error_model="numpy", boundscheck=False)


def jit(fn=None, **kw):
    """``numba.njit`` with sphkit's defaults; usable bare or with keywords."""
    import numba

    opts = {**_OPTIONS, **kw}
    if fn is None:
        return functools.partial(jit, **kw)
    return numba.njit(**opts)(fn)


def pjit(fn=None, **kw):
    """Like :func:`jit` with ``parallel=True`` (for ``prange`` loops)."""
    kw.setdefault("parallel", True)
    return jit(fn, **kw)
