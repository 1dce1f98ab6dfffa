"""Struct-of-arrays particle storage with kind and phase tags."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

FLUID, WALL, BODY = 0, 1, 2
#: the number of particle kinds (the grid counts each per cell)
NKINDS = 3
KIND_NAMES = {FLUID: "fluid", WALL: "wall", BODY: "body"}

#: The arrays handed to every compiled pass (a numba-friendly namedtuple).
ParticleData = namedtuple(
    "ParticleData",
    ["pos", "vel", "acc", "rho", "drho", "p", "mass", "c", "kind", "phase", "bacc", "body", "tmp", "ids", "sums",
     "extra"],
)

_FLOAT_VEC = ("pos", "vel", "acc", "bacc")
_FLOAT = ("rho", "drho", "p", "mass", "c", "tmp")
_INT = {"kind": np.int8, "phase": np.int8, "body": np.int32, "ids": np.int64, "mobile": np.uint8}


class Particles:
    """All particles of a run: fluid of every phase, walls and bodies, in contiguous arrays.

    ``pos``, ``vel``, ``acc``, ``bacc`` are (n, dim); the rest are (n,). ``ids`` is
    the particle's original index (stable through re-sorting), ``mobile`` is 1 for
    particles the integrator moves (fluid), ``body`` the body index or -1. ``extra`` (n, k) holds the
    extra per-particle fields the scheme's parts declare (``extra_names``, set by :meth:`set_extra`).
    """

    def __init__(self, n: int, dim: int = 2):
        self.n, self.dim = int(n), int(dim)
        for name in _FLOAT_VEC:
            setattr(self, name, np.zeros((n, dim)))
        for name in _FLOAT:
            setattr(self, name, np.zeros(n))
        for name, dt in _INT.items():
            setattr(self, name, np.zeros(n, dtype=dt))
        self.body[:] = -1
        self.ids[:] = np.arange(n)
        self.sums = np.zeros((n, dim + 1))  # scratch of the symmetric pair loops (not state: never saved or sorted)
        self.extra = np.zeros((n, 0))
        self.extra_names: tuple = ()

    def set_extra(self, names):
        """Allocate the extra per-particle fields ``names`` (zero), one column each, in this order."""
        names = tuple(names)
        if len(set(names)) != len(names):
            raise ValueError(f"extra fields named twice: {names}")
        if names != self.extra_names:
            self.extra = np.zeros((self.n, len(names)))
            self.extra_names = names

    def extra_field(self, name) -> np.ndarray:
        """The column of the extra field ``name`` (a view)."""
        return self.extra[:, self.extra_names.index(name)]

    ARRAYS = _FLOAT_VEC + _FLOAT + tuple(_INT)

    @classmethod
    def from_blocks(cls, blocks, dim=2):
        """Concatenate dicts of arrays (each with at least ``pos`` and ``kind``)."""
        n = sum(len(b["pos"]) for b in blocks)
        p = cls(n, dim)
        k = 0
        for b in blocks:
            m = len(b["pos"])
            for name, arr in b.items():
                getattr(p, name)[k:k + m] = arr
            k += m
        p.ids[:] = np.arange(n)
        p.mobile[:] = (p.kind == FLUID)
        return p

    def data(self) -> ParticleData:
        return ParticleData(*(getattr(self, f) for f in ParticleData._fields))

    def permute(self, order: np.ndarray):
        """Reorder every array by ``order`` (new[i] = old[order[i]]), in place."""
        for name in self.ARRAYS + ("extra",):
            a = getattr(self, name)
            a[...] = a[order]

    def count(self, kind=None, phase=None) -> int:
        m = np.ones(self.n, bool)
        if kind is not None:
            m &= self.kind == kind
        if phase is not None:
            m &= self.phase == phase
        return int(m.sum())

    def state(self) -> dict:
        out = {name: getattr(self, name).copy() for name in self.ARRAYS}
        if self.extra_names:
            out["extra"] = self.extra.copy()
            out["extra_names"] = np.array(self.extra_names)
        return out

    def load(self, state: dict):
        for name in self.ARRAYS:
            getattr(self, name)[...] = state[name]
        if self.extra_names and "extra" in state:
            names = tuple(str(x) for x in state["extra_names"])
            if names != self.extra_names:
                raise ValueError(f"checkpoint's extra fields {names} differ from this scheme's {self.extra_names}")
            self.extra[...] = state["extra"]
