"""The flooding diagnostics on particle sets made by hand: air pockets (connected regions), pockets trapped in a
hold, and the mean outward velocity over an opening's patch."""

import numpy as np

from sphkit.diagnostics import air_pockets, opening_velocity, trapped_pockets


def _lattice(x0, x1, z0, z1, dx):
    x = np.arange(x0 + dx / 2, x1, dx)
    z = np.arange(z0 + dx / 2, z1, dx)
    X, Z = np.meshgrid(x, z)
    return np.column_stack([X.ravel(), Z.ravel()])


def test_a_region_cut_off_by_a_gap_is_a_pocket():
    dx = 0.1
    big = _lattice(0.0, 2.0, 0.0, 1.0, dx)      # 200 particles: the open air
    small = _lattice(0.0, 0.5, 1.2, 1.5, dx)     # 15 particles, 2 dx above it: cut off
    pos = np.vstack([big, small])
    vol = np.full(len(pos), dx * dx)
    a = air_pockets(pos, vol, dx)
    assert len(a) == 1 and np.isclose(a[0], 15 * dx * dx)
    # joined by a bridge one particle wide, no pocket
    bridge = np.array([[0.05, 1.05], [0.05, 1.15]])
    pos2 = np.vstack([pos, bridge])
    assert len(air_pockets(pos2, np.full(len(pos2), dx * dx), dx)) == 0


def test_trapped_pockets_lie_wholly_in_the_hold():
    dx = 0.1
    hold = _lattice(0.0, 1.0, 0.0, 1.0, dx)          # a region in the hold
    outside = _lattice(2.0, 3.0, 0.0, 1.0, dx)       # the open air outside
    pos = np.vstack([hold, outside])
    inside = np.r_[np.ones(len(hold), bool), np.zeros(len(outside), bool)]
    vol = np.full(len(pos), dx * dx)
    a = trapped_pockets(pos, vol, inside, dx)
    assert len(a) == 1 and np.isclose(a[0], 1.0)
    # the same region reaching out of the hold through an opening is not trapped
    opening = np.array([[1.05 + k * dx, 0.55] for k in range(10)])
    pos = np.vstack([pos, opening])
    inside = np.r_[inside, np.zeros(len(opening), bool)]
    assert len(trapped_pockets(pos, np.full(len(pos), dx * dx), inside, dx)) == 0


def test_opening_velocity_is_the_mean_along_the_outward_normal_in_the_patch():
    pos = np.array([[0.0, 0.0], [0.05, 0.0], [0.0, 0.05], [1.0, 1.0]])
    vel = np.array([[0.0, 2.0], [1.0, 4.0], [0.0, 6.0], [0.0, 100.0]])  # the last is outside the patch
    assert np.isclose(opening_velocity(pos, vel, (0.0, 0.0), (0.0, 1.0), 0.1), 4.0)
    assert np.isclose(opening_velocity(pos, vel, (0.0, 0.0), (0.0, -1.0), 0.1), -4.0)
    assert np.isnan(opening_velocity(pos, vel, (5.0, 5.0), (0.0, 1.0), 0.1))
