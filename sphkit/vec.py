"""Vectors in compiled code as numba tuples whose length is the dimension: ``(x, z)`` in 2D, ``(x, y, z)`` in 3D.

A pair term receives r_ij and grad_i W_ij as such tuples and returns its vector part as one; these helpers
are specialised on the tuple's length when numba types the call, so one implementation of a term compiles
to the 2D arithmetic in a 2D scheme and to the 3D arithmetic in a 3D one, with no branch and no unused
component. Each helper also runs as plain Python on tuples (the numpy references and the tests).

The order of every sum is fixed (x, then y, then z), so a 2D result is the one the component-wise code
gives: ``vdot(u, v)`` is ``u[0] * v[0] + u[1] * v[1]``.
"""

from __future__ import annotations

from numba import types
from numba.extending import overload as _overload

from .jit import FASTMATH


def overload(fn):
    """numba's overload with sphkit's fast-math flags (an overload is compiled with numba's defaults otherwise,
    and its strict IEEE arithmetic, inlined into a pass, keeps LLVM from contracting and reordering the pass's
    sums: the rates pass ran 12-20% slower)."""
    return _overload(fn, jit_options={"fastmath": FASTMATH, "error_model": "numpy"})


def _count(t) -> int:
    if not isinstance(t, types.BaseTuple) or len(t) not in (2, 3):
        raise TypeError(f"a vector is a tuple of 2 or 3 numbers, got {t}")
    return len(t)


def vrow(a, i, like):
    """Row i of the (n, dim) array ``a`` as a vector of ``like``'s length."""
    return tuple(a[i, k] for k in range(len(like)))


def vrow_from(a, i, k0, like):
    """Columns k0 .. k0 + dim - 1 of row i of ``a`` as a vector of ``like``'s length (an extra field's vector)."""
    return tuple(a[i, k0 + k] for k in range(len(like)))


def vset(a, i, v):
    """Store the vector ``v`` in row i of ``a``."""
    for k in range(len(v)):
        a[i, k] = v[k]


def vset_from(a, i, k0, v):
    """Store the vector ``v`` in row i of ``a`` from column ``k0`` on (a[i, k0 + k] = v[k])."""
    for k in range(len(v)):
        a[i, k0 + k] = v[k]


def vaccumulate_from(a, i, k0, v):
    """Add the vector ``v`` to row i of ``a`` from column ``k0`` on (a[i, k0 + k] += v[k])."""
    for k in range(len(v)):
        a[i, k0 + k] += v[k]


def vadd(u, v):
    return tuple(x + y for x, y in zip(u, v))


def vsub(u, v):
    return tuple(x - y for x, y in zip(u, v))


def vscale(s, v):
    """s v (s a number)."""
    return tuple(s * x for x in v)


def vneg(v):
    return tuple(-x for x in v)


def vdot(u, v):
    out = u[0] * v[0]
    for k in range(1, len(u)):
        out = out + u[k] * v[k]
    return out


def vzero(like):
    """The zero vector of ``like``'s length (float64)."""
    return (0.0,) * len(like)


def vcomponents(x, y, z, like):
    """(x, z) in 2D, (x, y, z) in 3D (``like``'s length): the vector of three named components."""
    return (x, z) if len(like) == 2 else (x, y, z)


def vfill(s, like):
    """(s, s) or (s, s, s): ``like``'s length."""
    return (s,) * len(like)


def vcast(v, like):
    """``v`` in the float type of the number ``like`` (float32 or float64)."""
    return tuple(type(like)(x) for x in v)


def vlast(v):
    """The vertical (last) component."""
    return v[-1]


# --------------------------------------------------------------------------- the compiled forms
@overload(vrow)
def _vrow(a, i, like):
    if _count(like) == 2:
        return lambda a, i, like: (a[i, 0], a[i, 1])
    return lambda a, i, like: (a[i, 0], a[i, 1], a[i, 2])


@overload(vrow_from)
def _vrow_from(a, i, k0, like):
    if _count(like) == 2:
        return lambda a, i, k0, like: (a[i, k0], a[i, k0 + 1])
    return lambda a, i, k0, like: (a[i, k0], a[i, k0 + 1], a[i, k0 + 2])


@overload(vset)
def _vset(a, i, v):
    if _count(v) == 2:
        def set2(a, i, v):
            a[i, 0] = v[0]
            a[i, 1] = v[1]
        return set2

    def set3(a, i, v):
        a[i, 0] = v[0]
        a[i, 1] = v[1]
        a[i, 2] = v[2]
    return set3


@overload(vset_from)
def _vset_from(a, i, k0, v):
    if _count(v) == 2:
        def put2(a, i, k0, v):
            a[i, k0] = v[0]
            a[i, k0 + 1] = v[1]
        return put2

    def put3(a, i, k0, v):
        a[i, k0] = v[0]
        a[i, k0 + 1] = v[1]
        a[i, k0 + 2] = v[2]
    return put3


@overload(vaccumulate_from)
def _vaccumulate_from(a, i, k0, v):
    if _count(v) == 2:
        def acc2(a, i, k0, v):
            a[i, k0] += v[0]
            a[i, k0 + 1] += v[1]
        return acc2

    def acc3(a, i, k0, v):
        a[i, k0] += v[0]
        a[i, k0 + 1] += v[1]
        a[i, k0 + 2] += v[2]
    return acc3


@overload(vadd)
def _vadd(u, v):
    if _count(u) == 2:
        return lambda u, v: (u[0] + v[0], u[1] + v[1])
    return lambda u, v: (u[0] + v[0], u[1] + v[1], u[2] + v[2])


@overload(vsub)
def _vsub(u, v):
    if _count(u) == 2:
        return lambda u, v: (u[0] - v[0], u[1] - v[1])
    return lambda u, v: (u[0] - v[0], u[1] - v[1], u[2] - v[2])


@overload(vscale)
def _vscale(s, v):
    if _count(v) == 2:
        return lambda s, v: (s * v[0], s * v[1])
    return lambda s, v: (s * v[0], s * v[1], s * v[2])


@overload(vneg)
def _vneg(v):
    if _count(v) == 2:
        return lambda v: (-v[0], -v[1])
    return lambda v: (-v[0], -v[1], -v[2])


@overload(vdot)
def _vdot(u, v):
    if _count(u) == 2:
        return lambda u, v: u[0] * v[0] + u[1] * v[1]
    return lambda u, v: u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@overload(vzero)
def _vzero(like):
    if _count(like) == 2:
        return lambda like: (0.0, 0.0)
    return lambda like: (0.0, 0.0, 0.0)


@overload(vcomponents)
def _vcomponents(x, y, z, like):
    if _count(like) == 2:
        return lambda x, y, z, like: (x, z)
    return lambda x, y, z, like: (x, y, z)


@overload(vlast)
def _vlast(v):
    if _count(v) == 2:
        return lambda v: v[1]
    return lambda v: v[2]


@overload(vfill)
def _vfill(s, like):
    if _count(like) == 2:
        return lambda s, like: (s, s)
    return lambda s, like: (s, s, s)


@overload(vcast)
def _vcast(v, like):
    n = _count(v)
    if isinstance(like, types.Float) and like.bitwidth == 32:
        import numpy as np

        if n == 2:
            return lambda v, like: (np.float32(v[0]), np.float32(v[1]))
        return lambda v, like: (np.float32(v[0]), np.float32(v[1]), np.float32(v[2]))
    return lambda v, like: v
