"""Geometry from closed triangle meshes (sphkit.meshes): the meshes are made here (a box, a sphere, a hull section
extruded along y), written as STL, OBJ and PLY, read back and tested against the shapes they stand for."""

import numpy as np
import pytest

from sphkit.meshes import bounds, inside_mesh, read_closed_mesh
from sphkit.scene import Block, Scene, inside_polygon

pv = pytest.importorskip("pyvista")

#: a hull section (x, z) [m]: a flat bottom, chined sides, a deck
HULL = [(0.1, 0.0), (0.5, 0.0), (0.6, 0.15), (0.6, 0.35), (0.0, 0.35), (0.0, 0.15)]


def _hull_mesh(path, width=1.0):
    """The hull section extruded along y from 0 to ``width``: side quads and two caps (closed), in float64."""
    n = len(HULL)
    pts = np.array([(x, 0.0, z) for x, z in HULL] + [(x, width, z) for x, z in HULL])
    faces = [[4, k, (k + 1) % n, n + (k + 1) % n, n + k] for k in range(n)]
    faces += [[n, *range(n)], [n, *range(n, 2 * n)]]
    solid = pv.PolyData(pts, faces=np.hstack(faces)).triangulate().clean()
    assert solid.n_open_edges == 0 and solid.points.dtype == np.float64
    solid.save(str(path))
    return path


def _lattice(lo, hi, dx):
    xs = np.arange(lo[0] + 0.5 * dx, hi[0], dx)
    zs = np.arange(lo[1] + 0.5 * dx, hi[1], dx)
    return np.array([(x, z) for z in zs for x in xs])


def test_a_hull_section_from_an_extruded_mesh_is_the_polygon(tmp_path):
    path = _hull_mesh(tmp_path / "hull.obj")
    pts = _lattice((-0.05, -0.05), (0.65, 0.4), 0.0123)  # a lattice whose points never lie on an edge
    got = inside_mesh(pts, path, section=0.5)
    want = inside_polygon(pts, HULL)
    assert want.sum() > 1000
    assert np.array_equal(got, want)
    lo, hi = bounds(path, 2, 0.5)
    np.testing.assert_allclose(lo, (0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(hi, (0.6, 0.35), atol=1e-12)


def test_a_sphere_section_is_its_circle_and_a_box_holds_its_3d_points(tmp_path):
    r = 0.2
    sphere = pv.Sphere(radius=r, center=(0.0, 0.0, 0.0), theta_resolution=90, phi_resolution=90)
    sphere.save(str(tmp_path / "sphere.stl"))
    pts = _lattice((-0.25, -0.25), (0.25, 0.25), 0.01)
    got = inside_mesh(pts, tmp_path / "sphere.stl", section=0.0)
    d = np.hypot(pts[:, 0], pts[:, 1])
    clear = np.abs(d - r) > 0.002  # the facets lie within r (1 - cos(pi/90)) = 1.2e-4 m of the sphere
    assert np.array_equal(got[clear], (d < r)[clear])
    # off-centre section: the circle of radius sqrt(r^2 - y^2)
    y = 0.12
    got = inside_mesh(pts, tmp_path / "sphere.stl", section=y)
    rc = np.sqrt(r * r - y * y)
    clear = np.abs(d - rc) > 0.004
    assert np.array_equal(got[clear], (d < rc)[clear])

    box = pv.Box(bounds=(0.0, 0.3, 0.0, 0.2, 0.0, 0.1)).triangulate()
    box.save(str(tmp_path / "box.ply"))
    rng = np.random.default_rng(0)
    p3 = rng.uniform(-0.05, 0.35, (2000, 3))
    want = (p3 > 0).all(1) & (p3[:, 0] < 0.3) & (p3[:, 1] < 0.2) & (p3[:, 2] < 0.1)
    assert np.array_equal(inside_mesh(p3, tmp_path / "box.ply"), want)


def test_a_mesh_that_is_not_closed_is_refused_with_its_name(tmp_path):
    box = pv.Box(bounds=(0.0, 1.0, 0.0, 1.0, 0.0, 1.0)).triangulate()
    open_box = box.remove_cells([0, 1])  # one face of the cube gone
    open_box.save(str(tmp_path / "open.stl"))
    with pytest.raises(ValueError, match=r"open\.stl is not closed: \d+ open edges"):
        read_closed_mesh(tmp_path / "open.stl")
    with pytest.raises(FileNotFoundError, match="nosuch.stl"):
        read_closed_mesh(tmp_path / "nosuch.stl")
    (tmp_path / "hull.step").write_text("not a mesh")
    with pytest.raises(ValueError, match="unknown type '.step'; allowed: .stl"):
        read_closed_mesh(tmp_path / "hull.step")
    path = _hull_mesh(tmp_path / "hull.stl")
    with pytest.raises(ValueError, match="section y = 2.0 misses it"):
        Block(phase="water", shape="mesh", mesh=str(path), section=2.0)
    with pytest.raises(ValueError, match="mesh: given exactly when shape = 'mesh'"):
        Block(phase="water", min=(0, 0), max=(1, 1), mesh=str(path))


def test_a_scene_fills_a_mesh_block_as_it_fills_the_same_polygon(tmp_path):
    path = _hull_mesh(tmp_path / "hull.stl")

    def scene(block):
        return Scene.model_validate(dict(
            dx=0.02, end_time=0.1, domain={"min": [-0.1, -0.1], "max": [0.8, 0.5]},
            phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 20.0}}},
            blocks=[block], walls={"sides": []}, scheme={"filter": "none"}))

    a = scene({"phase": "water", "shape": "mesh", "mesh": str(path), "section": 0.3})
    b = scene({"phase": "water", "shape": "polygon", "vertices": HULL})
    pa, _ = a.make_particles(3, a.make_eos())
    pb, _ = b.make_particles(3, b.make_eos())
    assert pa.n == pb.n > 400
    np.testing.assert_array_equal(np.sort(pa.pos, axis=0), np.sort(pb.pos, axis=0))


def test_a_body_from_a_mesh_section_is_the_polygon_body(tmp_path):
    from sphkit.meshes import section_polygon
    from sphkit_plugins.body_rigid_2d import RigidBody2D

    path = _hull_mesh(tmp_path / "hull.obj")  # (an STL would round the vertices to float32)
    v = section_polygon(path, 0.5)
    area = 0.5 * (np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))
    h = np.asarray(HULL)
    want = 0.5 * abs(np.dot(h[:, 0], np.roll(h[:, 1], -1)) - np.dot(h[:, 1], np.roll(h[:, 0], -1)))
    assert area == pytest.approx(want, rel=1e-12)  # counter-clockwise, the hull's area
    a = RigidBody2D(shape="mesh", mesh=str(path), section=0.5, mass=50.0, inertia=2.0)
    b = RigidBody2D(shape="polygon", vertices=HULL, mass=50.0, inertia=2.0)
    pa, pb = a.make_particles(0.02, 3), b.make_particles(0.02, 3)
    assert len(pa) == len(pb) > 100
    np.testing.assert_allclose(np.sort(pa, axis=0), np.sort(pb, axis=0), atol=1e-12)
    pts = _lattice((-0.05, -0.05), (0.65, 0.4), 0.0123)
    assert np.array_equal(a.contains(pts), b.contains(pts))

    two = pv.Box(bounds=(0, 0.2, 0, 1, 0, 0.2)).triangulate().merge(pv.Box(bounds=(0.5, 0.7, 0, 1, 0, 0.2)).triangulate())
    two.save(str(tmp_path / "two.stl"))
    with pytest.raises(ValueError, match="has 2 loops; an outline needs one"):
        RigidBody2D(shape="mesh", mesh=str(tmp_path / "two.stl"), section=0.5)


def test_a_fixed_obstacle_from_a_mesh_takes_its_place_in_the_fluid(tmp_path):
    """A fixed rigid-2d body of shape 'mesh' in a tank of water: its shell particles are made and no water is made
    inside its outline (nothing compiled)."""
    from sphkit.particles import BODY, FLUID

    path = _hull_mesh(tmp_path / "hull.obj")
    scene = Scene.model_validate(dict(
        dx=0.02, end_time=0.1, domain={"min": [-0.2, 0.0], "max": [0.8, 0.6]},
        phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 20.0}}},
        blocks=[{"phase": "water", "min": [-0.2, 0.0], "max": [0.8, 0.5]}],
        bodies=[{"name": "rigid-2d", "shape": "mesh", "mesh": str(path), "section": 0.5, "fixed": True,
                 "mass": 100.0, "inertia": 1.0}],
        scheme={"filter": "none"}))
    p, _ = scene.make_particles(3, scene.make_eos())
    body = p.pos[p.kind == BODY]
    water = p.pos[p.kind == FLUID]
    assert len(body) > 100
    assert not inside_polygon(water, HULL).any()
    assert inside_polygon(body, HULL).all()


def _scene_with(obstacle, dim, dx):
    if dim == 3:
        domain, walls = {"min": [0.0, 0.0, 0.0], "max": [0.6, 0.6, 0.6]}, ["left", "right", "front", "back", "bottom"]
    else:
        domain, walls = {"min": [-0.2, 0.0], "max": [0.8, 0.6]}, ["left", "right", "bottom"]
    return Scene.model_validate(dict(
        dx=dx, end_time=0.1, domain=domain,
        phases={"water": {"eos": {"name": "tait", "rho0": 1000.0, "sound_speed": 20.0}}},
        blocks=[{"phase": "water", "min": domain["min"], "max": domain["max"][:-1] + [0.5]}],
        walls={"sides": walls, "obstacles": [obstacle]}, scheme={"filter": "none"}))


def test_an_obstacle_from_a_sphere_mesh_is_a_shell_of_wall_particles_layers_deep(tmp_path):
    """A closed sphere surface as a 3D obstacle: its wall particles are the lattice points inside it less than
    layers dx from its surface (within the facets' 1e-4 m), no water is made inside, its core is empty."""
    from sphkit.particles import FLUID, WALL

    r, c, dx, layers = 0.15, np.array([0.3, 0.3, 0.25]), 0.025, 3
    pv.Sphere(radius=r, center=tuple(c), theta_resolution=120, phi_resolution=120).save(str(tmp_path / "s.stl"))
    scene = _scene_with({"shape": "mesh", "mesh": str(tmp_path / "s.stl")}, 3, dx)
    ob = scene.walls.obstacles[0]
    np.testing.assert_allclose(ob.min, c - r, atol=1e-3)  # the bounding box when min/max are not given
    p, _ = scene.make_particles(layers, scene.make_eos())
    dist = np.linalg.norm(p.pos - c, axis=1)
    near = p.kind == WALL
    near &= np.all((p.pos > 0) & (p.pos < 0.6), axis=1)  # not the tank's own walls
    shell = dist[near]
    assert len(shell) > 500
    assert shell.max() < r + 1e-9 and shell.min() > r - layers * dx - 2e-4
    assert not np.any((dist < r - 2e-4) & (p.kind == FLUID))
    # every lattice point inside the shell's depth is a wall particle (the lattice: (k + 1/2) dx)
    g = (np.arange(24) + 0.5) * dx
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    dp = np.linalg.norm(pts - c, axis=1)
    want = (dp < r - 2e-4) & (dp > r - layers * dx + 2e-4)
    assert want.sum() <= near.sum() <= ((dp < r + 2e-4) & (dp > r - layers * dx - 2e-4)).sum()


def test_an_obstacle_from_a_hull_mesh_in_2d_is_its_section_with_its_layers(tmp_path):
    """The extruded hull as a 2D obstacle (its section y = 0.5): the wall particles are the lattice points of the
    outline less than layers dx from its edges, as the same polygon gives; an open surface is refused by name."""
    from sphkit.meshes import distance_to_outline
    from sphkit.particles import WALL

    path = _hull_mesh(tmp_path / "hull.obj")
    dx, layers = 0.02, 3
    scene = _scene_with({"shape": "mesh", "mesh": str(path), "section": 0.5}, 2, dx)
    p, _ = scene.make_particles(layers, scene.make_eos())
    inner = (p.kind == WALL) & (p.pos[:, 0] > -0.2) & (p.pos[:, 0] < 0.8) & (p.pos[:, 1] > 0)
    pts = scene.lattice(scene.domain.min, scene.domain.max)
    want = inside_polygon(pts, HULL) & (distance_to_outline(pts, np.asarray(HULL)) < layers * dx)
    assert want.sum() > 100
    np.testing.assert_array_equal(np.sort(p.pos[inner], axis=0), np.sort(pts[want], axis=0))
    open_box = pv.Box(bounds=(0.1, 0.3, 0, 1, 0.1, 0.3)).triangulate()
    open_box = open_box.extract_cells(range(open_box.n_cells - 2)).extract_surface(algorithm="dataset_surface")
    open_box.save(str(tmp_path / "open.stl"))
    with pytest.raises(ValueError, match=r"open.stl is not closed"):
        _scene_with({"shape": "mesh", "mesh": str(tmp_path / "open.stl"), "section": 0.5}, 2, dx)
    with pytest.raises(ValueError, match=r"mesh: given exactly when shape = 'mesh'"):
        _scene_with({"min": [0.1, 0.1], "max": [0.3, 0.3], "mesh": str(path)}, 2, dx)
