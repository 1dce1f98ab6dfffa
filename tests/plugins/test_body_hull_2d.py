"""The hull section (hull-2d): its mass from the intact equilibrium, the plating, the hold and the openings the
particles resolve, the hold filled only by a block that names it, and the body frame of the flooding diagnostics."""

import math

import numpy as np
import pytest

from sphkit.particles import BODY, FLUID
from sphkit.plugins import get_registry
from sphkit.scene import load_scene


def hull(**kw):
    return get_registry().create("body", {"name": "hull-2d", **kw})


def test_mass_is_the_displaced_water_and_inertia_m_k2():
    h = hull(bilge_radius=2.0)
    area = 16.0 * 4.2 - 2 * 2.0**2 * (1 - math.pi / 4)  # B d less the two bilge corners
    assert h.mass == pytest.approx(1000.0 * area, rel=2e-3)  # the arcs as 12-point polygons
    assert h.inertia == pytest.approx(h.mass * 5.6**2)
    assert hull(bilge_radius=0.0).mass == pytest.approx(1000.0 * 16.0 * 4.2)
    assert hull(mass=5.0e4).mass == 5.0e4  # given, not derived


def test_the_hold_shrinks_by_the_platings_rows():
    """The hold is the outline offset inward by plating_layers x dx: (B - 2t)(D - 2t) less the bilge corners of
    radius r - t."""
    for dx in (0.4, 0.2, 0.1):
        t, r = 3 * dx, 2.0 - 3 * dx
        area = (16.0 - 2 * t) * (8.5 - 2 * t) - 2 * r**2 * (1 - math.pi / 4)
        assert hull(bilge_radius=2.0).hold_area(dx) == pytest.approx(area, rel=1e-3)
    assert hull(plating_layers=4).hold_area(0.2) < hull(plating_layers=3).hold_area(0.2)


def test_plating_rows_and_openings_resolved_on_the_lattice():
    dx = 0.2
    h = hull(deck_openings=[{"center": 0.0, "width": 1.0}, {"center": 5.0, "width": 0.5}])
    w = h.resolved_openings(dx)
    assert w["side"] == pytest.approx(4.0) and w["deck0"] == pytest.approx(1.0)
    assert w["deck1"] == pytest.approx(0.6)  # 2.5 columns round to 3: the width the particles have
    pts = h.make_particles(dx, 3)
    # the bottom plating: 3 rows between keel and hold, spacing dx, no particle in the hold
    mid = np.abs(pts[:, 0] - 35.1) < 1e-9
    assert np.allclose(np.sort(pts[mid, 1])[:3], -4.2 + dx * (np.arange(3) + 0.5))
    assert not (_inside(h.hold(dx), pts)).any()
    # the broadside opening: no plating on the left side between z = -2 and 2
    left = pts[:, 0] < 27.0 + 3 * dx
    assert not (left & (np.abs(pts[:, 1]) < 2.0 - 1e-9)).any() and (left & (pts[:, 1] > 2.0)).any()


def _inside(poly, pts):
    from matplotlib.path import Path

    return Path(poly).contains_points(pts)


def test_bad_geometry_is_refused_with_the_field():
    with pytest.raises(Exception, match="bilge_radius"):
        hull(bilge_radius=9.0)
    with pytest.raises(Exception, match="deck_openings"):
        hull(deck_openings=[{"center": 7.5, "width": 2.0}])
    with pytest.raises(Exception, match="side_opening_z"):
        hull(side_opening_z=(-6.0, 2.0))


@pytest.mark.parametrize("scene,air_in_hold", [("cabin", True), ("cabin-single", False)])
def test_the_hold_holds_only_what_a_block_puts_there(scene, air_in_hold):
    sc = load_scene(scene, {"dx": 0.4})
    p, _ = sc.make_particles(3, sc.make_eos())
    b = sc._bodies[0]
    fl = p.kind == FLUID
    # the hold, less the mouth of the open broadside (the sea stands in the opening at t = 0)
    mouth = (p.pos[fl][:, 0] < 27.0 + 5 * 0.4) & (np.abs(p.pos[fl][:, 1]) < 2.0)
    inside = _inside(b.hold(0.4), p.pos[fl]) & ~mouth
    assert inside.any() == air_in_hold
    if air_in_hold:  # air, never water, in the hold; water below the sea's surface outside
        assert (p.phase[fl][inside] == sc.used_phases.index("air")).all()
    water = p.phase[fl] == sc.used_phases.index("water")
    assert p.pos[fl][water, 1].max() < 0.0
    # no fluid particle closer than dx/2 to a plating particle
    from scipy.spatial import cKDTree

    d, _ = cKDTree(p.pos[p.kind == BODY]).query(p.pos[fl])
    assert d.min() >= 0.5 * 0.4 - 1e-9


def test_body_frame_round_trip():
    b = hull()
    b.setup((0.0, -9.81), b.make_particles(0.4, 3))  # the state a scene's build sets up (no compilation needed)
    st = b._state
    st["X"][0] += [1.0, -0.5]
    st["th"][0, 0] = 0.3
    pts = np.array([[30.0, 1.0], [40.0, -3.0]])
    np.testing.assert_allclose(b.from_initial_frame(b.to_initial_frame(pts)), pts, atol=1e-12)
    g0 = b.g_point()
    np.testing.assert_allclose(b.to_initial_frame(st["X"][0][None]), g0[None], atol=1e-12)
    np.testing.assert_allclose(b.rotate([[1.0, 0.0]]), [[math.cos(0.3), math.sin(0.3)]], atol=1e-12)
