"""The cell-linked list finds exactly the pairs cKDTree finds."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphkit.neighbors import CellGrid


def _pairs_kdtree(pos, r):
    t = cKDTree(pos)
    s = t.query_pairs(r, output_type="ndarray")
    d = np.hypot(*(pos[s[:, 0]] - pos[s[:, 1]]).T)
    s = s[d < r]  # strict, as the cell list
    return {(int(a), int(b)) for a, b in s} | {(int(b), int(a)) for a, b in s}


@pytest.mark.parametrize("reach", [1, 2, 3])
@pytest.mark.parametrize("case", ["uniform", "clustered", "edges", "outside"])
def test_same_pairs_as_ckdtree(case, reach):
    rng = np.random.default_rng(11)
    lo, hi, r = np.array([0.0, 0.0]), np.array([1.0, 0.6]), 0.07
    if case == "uniform":
        pos = rng.uniform(lo, hi, (3000, 2))
    elif case == "clustered":  # most cells empty
        pos = np.concatenate([rng.normal([0.2, 0.2], 0.02, (800, 2)), rng.normal([0.8, 0.5], 0.01, (300, 2))])
    elif case == "edges":  # on cell boundaries and the box edges
        g = np.arange(0, 1.0001, r)
        X, Z = np.meshgrid(g, g[g <= 0.6])
        pos = np.column_stack([X.ravel(), Z.ravel()])
        pos = np.concatenate([pos, rng.uniform(lo, hi, (500, 2))])
    else:  # some particles outside the grid: clamped into edge cells, pairs still exact
        pos = rng.uniform(lo - 0.2, hi + 0.2, (2000, 2))
    grid = CellGrid(lo, hi, r, len(pos), reach=reach)
    grid.bin(pos)
    got = grid.pairs(pos)
    got = {(int(a), int(b)) for a, b in got}
    assert got == _pairs_kdtree(pos, r)
    # the cell-sorted order is a permutation
    assert sorted(grid.order.tolist()) == list(range(len(pos)))


@pytest.mark.parametrize("reach", [1, 2])
def test_same_pairs_as_ckdtree_in_3d(reach):
    """The grid in 3D (x, y, z; cells numbered (cz * ncy + cy) * ncx + cx): uniform, clustered and outside
    particles, the pairs cKDTree finds."""
    rng = np.random.default_rng(12)
    lo, hi, r = np.array([0.0, 0.0, 0.0]), np.array([0.6, 0.4, 0.5]), 0.08
    pos = np.concatenate([rng.uniform(lo, hi, (2500, 3)), rng.normal([0.2, 0.2, 0.1], 0.02, (400, 3)),
                          rng.uniform(lo - 0.15, hi + 0.15, (300, 3))])
    grid = CellGrid(lo, hi, r, len(pos), reach=reach)
    assert grid.dim == 3 and grid.ncy > 1
    grid.bin(pos)
    t = cKDTree(pos)
    s = t.query_pairs(r, output_type="ndarray")
    s = s[np.linalg.norm(pos[s[:, 0]] - pos[s[:, 1]], axis=1) < r]
    want = {(int(a), int(b)) for a, b in s} | {(int(b), int(a)) for a, b in s}
    assert {(int(a), int(b)) for a, b in grid.pairs(pos)} == want
    assert sorted(grid.order.tolist()) == list(range(len(pos)))
    with pytest.raises(ValueError, match="3D grid"):
        grid.bin(pos[:, :2].copy())


@pytest.mark.parametrize("dim", [2, 3])
def test_the_grid_counts_each_kind_per_cell(dim):
    """``kstart[c, k]``: the particles of kind k in the cells before c (what a pair loop reads to skip a row
    with no source); without kinds every particle counts as every kind."""
    rng = np.random.default_rng(3)
    lo, hi = np.zeros(dim), np.full(dim, 0.5)
    pos = rng.uniform(lo - 0.05, hi + 0.05, (1500, dim))
    kind = rng.integers(0, 3, len(pos))
    grid = CellGrid(lo, hi, 0.07, len(pos))
    grid.bin(pos, kind)
    nc = len(grid.start) - 1
    for k in range(3):
        want = np.concatenate([[0], np.cumsum(np.bincount(grid.cell[kind == k], minlength=nc))])
        np.testing.assert_array_equal(grid.kstart[:, k], want)
    grid.bin(pos)
    for k in range(3):
        np.testing.assert_array_equal(grid.kstart[:, k], grid.start)
