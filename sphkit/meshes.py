"""Geometry from closed triangle meshes (STL, OBJ, PLY), read and tested through VTK (pyvista).

A scene's region can be the inside of a closed surface: in 3D the points inside it; in a 2D scene (x, z) the
section of the surface by the plane y = ``section`` (a hull's station, a tank's cut). The inside test is VTK's
``vtkSelectEnclosedPoints`` (ray casting against the surface); a surface with open edges has no inside and is
refused, named with its count of open edges.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

#: the file types read (pyvista/VTK readers)
FORMATS = (".stl", ".obj", ".ply", ".vtp", ".vtk")


def signed_area(vertices) -> float:
    """The area of the polygon ``vertices`` (m, 2): positive counter-clockwise (shoelace)."""
    v = np.asarray(vertices, float)
    return 0.5 * float(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1)))


@lru_cache(maxsize=32)
def _read(path: str, mtime: float):
    import pyvista as pv

    try:
        mesh = pv.read(path)
    except Exception as e:  # VTK's readers raise many kinds; the message names the file
        raise ValueError(f"mesh {path}: cannot be read as a surface ({type(e).__name__}: {e}); "
                         f"allowed: {', '.join(FORMATS)}") from None
    if not isinstance(mesh, pv.PolyData):
        mesh = mesh.extract_surface()
    mesh = mesh.triangulate().clean()
    if mesh.points.dtype != np.float64:  # sections and bounds in double (an STL stores float32 vertices)
        mesh.points = mesh.points.astype(np.float64)
    if mesh.n_cells == 0:
        raise ValueError(f"mesh {path}: no faces")
    open_edges = int(mesh.n_open_edges)
    if open_edges:
        raise ValueError(f"mesh {path} is not closed: {open_edges} open edges; a region filled from a mesh needs a "
                         f"closed (watertight) surface")
    return mesh


def read_closed_mesh(path):
    """The closed triangle surface in ``path`` (cached while the file is unchanged); refuses a missing file, a
    type VTK cannot read as a surface, and a surface with open edges, each with the file's name."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"mesh {path}: no such file")
    if p.suffix.lower() not in FORMATS:
        raise ValueError(f"mesh {path}: unknown type {p.suffix!r}; allowed: {', '.join(FORMATS)}")
    return _read(str(p.resolve()), p.stat().st_mtime)


def distance_to_outline(pts, poly) -> np.ndarray:
    """The distance of each of ``pts`` (n, 2) to the closed polygon ``poly`` (m, 2): to its nearest edge."""
    pts, poly = np.asarray(pts, float), np.asarray(poly, float)
    d = np.full(len(pts), np.inf)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ab = b - a
        t = np.clip(((pts - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(pts - (a + t[:, None] * ab)).T))
    return d


def distance_to_surface(points, path, section: float = 0.0) -> np.ndarray:
    """The distance of each of ``points`` to the closed surface in ``path``: in 3D to its closest point (VTK's
    cell locator); for (n, 2) points as (x, z), to the outline of its section by y = ``section``."""
    pts = np.asarray(points, float)
    if len(pts) == 0:
        return np.zeros(0)
    if pts.shape[1] == 2:
        return distance_to_outline(pts, section_polygon(path, section))
    _, closest = read_closed_mesh(path).find_closest_cell(pts, return_closest_point=True)
    return np.linalg.norm(pts - closest, axis=1)


def inside_mesh(points, path, section: float = 0.0) -> np.ndarray:
    """Which of ``points`` lie inside the closed surface in ``path``: points (n, 3) as (x, y, z), or (n, 2) as
    (x, z) on the plane y = ``section``."""
    import pyvista as pv

    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points of shape {pts.shape}: (n, 2) as (x, z) or (n, 3) as (x, y, z)")
    if len(pts) == 0:
        return np.zeros(0, bool)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts[:, 0], np.full(len(pts), float(section)), pts[:, 1]])
    mesh = read_closed_mesh(path)
    cloud = pv.PolyData(pts)
    if hasattr(cloud, "select_interior_points"):  # pyvista >= 0.47; VTK's ray casting either way (no normals read)
        sel = cloud.select_interior_points(mesh, method="cell_locator", check_surface=False)
        return np.asarray(sel.point_data["selected_points"], bool)
    sel = cloud.select_enclosed_points(mesh, check_surface=False)
    return np.asarray(sel.point_data["SelectedPoints"], bool)


def _section(path, section: float):
    """The section of the closed surface in ``path`` by the plane y = ``section`` (its line cells); refused where
    the plane misses the surface."""
    mesh = read_closed_mesh(path)
    b = mesh.bounds
    if not (b[2] < section < b[3]):
        raise ValueError(f"mesh {path}: the section y = {section} misses it (its y runs from {b[2]:g} to {b[3]:g})")
    cut = mesh.slice(normal="y", origin=(0.0, float(section), 0.0))
    if cut.n_points == 0:
        raise ValueError(f"mesh {path}: the section y = {section} is empty")
    return cut


def bounds(path, dim: int = 3, section: float = 0.0):
    """(lo, hi) of the surface in ``path``: (x, y, z) in 3D; in 2D (x, z) of its section by y = ``section``
    (refused where the plane misses the surface)."""
    if dim == 3:
        b = read_closed_mesh(path).bounds
        return (b[0], b[2], b[4]), (b[1], b[3], b[5])
    cb = _section(path, section).bounds
    return (cb[0], cb[4]), (cb[1], cb[5])


def section_polygon(path, section: float = 0.0) -> np.ndarray:
    """The outline (m, 2) as (x, z), counter-clockwise, of the section of the closed surface in ``path`` by the
    plane y = ``section`` (cached while the file is unchanged); refused where the section is not one closed loop
    (a body needs one outline)."""
    p = Path(path)
    read_closed_mesh(p)  # the file's checks
    return _polygon(str(p.resolve()), p.stat().st_mtime, float(section), str(path)).copy()


@lru_cache(maxsize=32)
def _polygon(resolved: str, mtime: float, section: float, name: str) -> np.ndarray:
    cut = _section(name, section).strip(join=True)
    lines = np.asarray(cut.lines)
    loops, k = [], 0
    while k < len(lines):
        n = int(lines[k])
        loops.append(lines[k + 1: k + 1 + n])
        k += n + 1
    if len(loops) != 1:
        raise ValueError(f"mesh {name}: its section y = {section} has {len(loops)} loops; an outline needs one")
    ids = loops[0]
    if ids[0] != ids[-1]:
        raise ValueError(f"mesh {name}: its section y = {section} is not a closed loop")
    v = np.asarray(cut.points)[ids[:-1]][:, [0, 2]].astype(float)
    return v if signed_area(v) > 0 else v[::-1].copy()
