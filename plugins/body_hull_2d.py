"""A floating hull section in 2D: U-shaped, with plating of dummy particles, a hold that is fluid domain,
a broadside opening and deck openings (the damaged cabin of Cao et al., section 3 and Fig. 9).

The section: breadth B, depth D from keel to deck, draught d, bilge radius R (not printed in the paper;
a parameter), a closed upper deck. The plating is ``plating_layers`` particle rows thick, measured inward
from the outline; the hold is the outline offset inward by that thickness. Mass from the intact equilibrium:
M = rho_w A_sub, the area of the outline below the still-water line when the keel sits at draught d.
The roll inertia from a radius of gyration, I = M k^2 (not printed; 0.35-0.40 B is usual).
The rigid motion and the fluid force are those of ``rigid-2d`` (Cao et al. Eqs 14-18 as corrected in
docs/methods.md).

An opening is cut as the lattice columns (or rows) of plating nearest to its centre, width / dx of them rounded
half up: the width the particles resolve (``resolved_openings``) can differ from the width asked for.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sphkit.meshes import distance_to_outline

from .body_rigid_2d import RigidMotion2D, _polygon_inside, in_rectangles, outline_lattice

Vec2 = tuple[float, float]


class DeckOpening(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    center: float = Field(0.0, description="x of the opening's centre from the hull's centre line [m]")
    width: float = Field(gt=0, description="width of the opening [m]")


def u_section(x0, z_keel, breadth, depth, radius, arc_points=12):
    """The outline of a U section (counter-clockwise, from the upper-left corner): vertical sides, a flat
    bottom, bilge arcs of ``radius`` (0: square bilges), a flat deck."""
    xl, xr, zt = x0 - breadth / 2, x0 + breadth / 2, z_keel + depth
    pts = [(xl, zt)]
    if radius > 0:
        for a in np.linspace(math.pi, 1.5 * math.pi, arc_points):  # left bilge
            pts.append((xl + radius + radius * math.cos(a), z_keel + radius + radius * math.sin(a)))
        for a in np.linspace(1.5 * math.pi, 2.0 * math.pi, arc_points):  # right bilge
            pts.append((xr - radius + radius * math.cos(a), z_keel + radius + radius * math.sin(a)))
    else:
        pts += [(xl, z_keel), (xr, z_keel)]
    pts.append((xr, zt))
    return np.asarray(pts, float)


def area_below(poly, level):
    """Area of the polygon below z = ``level`` (clipped, shoelace)."""
    out = []
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        ina, inb = a[1] <= level, b[1] <= level
        if ina:
            out.append(a)
        if ina != inb:
            t = (level - a[1]) / (b[1] - a[1])
            out.append(a + t * (b - a))
    if len(out) < 3:
        return 0.0
    q = np.asarray(out)
    return 0.5 * abs(float(np.dot(q[:, 0], np.roll(q[:, 1], -1)) - np.dot(q[:, 1], np.roll(q[:, 0], -1))))


class HullSection2D(RigidMotion2D):
    """A U-shaped hull section with a hold, a broadside opening and deck openings, floating freely."""

    name = "hull-2d"
    reference = "Cao et al. section 3, Fig. 9 (the damaged cabin); motion as rigid-2d, Eqs 14-18 (corrected)"
    center_x: float = Field(35.0, description="x of the centre line [m]")
    waterline: float = Field(0.0, description="z of the still-water line [m]")
    breadth: float = Field(16.0, gt=0, description="B, the breadth [m]")
    depth: float = Field(8.5, gt=0, description="D, keel to deck [m]")
    draught: float = Field(4.2, gt=0, description="d, the intact draught: the keel at waterline - d [m]")
    bilge_radius: float = Field(2.0, ge=0, description="radius of the bilge arcs [m] (not printed in the paper)")
    plating_layers: int = Field(3, ge=1, le=12, description="plating thickness in particle rows (dx each; the "
                                                          "paper: 3)")
    water_density: float = Field(1000.0, gt=0, description="rho_w of the intact equilibrium [kg/m^3]")
    gyration_radius: float = Field(5.6, gt=0, description="k, the roll radius of gyration about G [m] "
                                                          "(I = M k^2; 5.6 m = 0.35 B)")
    mass: float | None = Field(None, gt=0, description="mass per unit length [kg/m] (default: rho_w times the "
                                                       "outline's area below the waterline, the intact equilibrium)")
    inertia: float | None = Field(None, gt=0, description="roll inertia about G [kg m^2/m] (default M k^2)")
    cog: Vec2 | None = Field((35.0, 0.2), description="centre of gravity G [m]")
    side_opening: Literal["none", "left", "right"] = Field("left", description="the side with the broadside "
                                                                               "opening (none: intact)")
    side_opening_z: Vec2 = Field((-2.0, 2.0), description="bottom and top z of the broadside opening [m] "
                                                          "(b = 4 m centred on the still-water line)")
    deck_openings: list[DeckOpening] = Field(default_factory=list, description="openings in the deck: "
                                             "[{center = x from the centre line, width}]")

    @model_validator(mode="after")
    def _derived(self):
        if 2 * self.bilge_radius > min(self.breadth, self.depth):
            raise ValueError(f"bilge_radius = {self.bilge_radius} m: at most half the breadth and half the depth "
                             f"({0.5 * min(self.breadth, self.depth)} m)")
        if self.draught >= self.depth:
            raise ValueError(f"draught = {self.draught} m must be below the depth {self.depth} m")
        lo, hi = self.side_opening_z
        if self.side_opening != "none" and not (self.keel < lo < hi <= self.deck):
            raise ValueError(f"side_opening_z = {self.side_opening_z}: need keel {self.keel} < bottom < top <= "
                             f"deck {self.deck}")
        for k, o in enumerate(self.deck_openings):
            if abs(o.center) + o.width / 2 > self.breadth / 2:
                raise ValueError(f"deck_openings[{k}]: centre {o.center} m, width {o.width} m reaches past the "
                                 f"sides at +-{self.breadth / 2} m")
        # derived once, at validation (the model is frozen; the values are then part of its dump and the run's
        # scene.json)
        if self.mass is None:
            object.__setattr__(self, "mass", self.water_density * area_below(self.outline(), self.waterline))
        if self.inertia is None:
            object.__setattr__(self, "inertia", self.mass * self.gyration_radius ** 2)
        return self

    # ---- geometry (in the pose at t = 0) --------------------------------
    @property
    def keel(self) -> float:
        return self.waterline - self.draught

    @property
    def deck(self) -> float:
        return self.keel + self.depth

    def outline(self) -> np.ndarray:
        return u_section(self.center_x, self.keel, self.breadth, self.depth, self.bilge_radius)

    def thickness(self, dx) -> float:
        return self.plating_layers * dx

    def hold(self, dx) -> np.ndarray:
        """The inside of the plating: the outline offset inward by the plating's thickness."""
        t = self.thickness(dx)
        return u_section(self.center_x, self.keel + t, self.breadth - 2 * t, self.depth - 2 * t,
                         max(self.bilge_radius - t, 0.0))

    def hold_area(self, dx) -> float:
        """The hold's area per unit length [m^2] (it shrinks as the plating's thickness grows with dx)."""
        return area_below(self.hold(dx), math.inf)

    def opening_cuts(self, dx):
        """(name, rectangle ((xmin, zmin), (xmax, zmax)), centre, outward normal, resolved width) of each opening:
        the rectangle spans the plating and holds the width / dx lattice columns (rows), rounded half up, nearest
        the centre."""
        t, e = self.thickness(dx), 1e-6 * dx
        xl, xr = self.center_x - self.breadth / 2, self.center_x + self.breadth / 2
        out = []
        if self.side_opening != "none":
            lo, hi = self.side_opening_z
            z0 = self.keel  # the plating lattice's rows start at the keel
            a, b = _lattice_span(z0, dx, lo, hi)
            x = (xl - e, xl + t + e) if self.side_opening == "left" else (xr - t - e, xr + e)
            n = (-1.0, 0.0) if self.side_opening == "left" else (1.0, 0.0)
            cx = xl + t / 2 if self.side_opening == "left" else xr - t / 2
            out.append(("side", ((x[0], a - e), (x[1], b + e)), (cx, 0.5 * (lo + hi)), n, b - a + dx))
        for k, o in enumerate(self.deck_openings):
            c = self.center_x + o.center
            a, b = _lattice_span(xl, dx, c - o.width / 2, c + o.width / 2)
            out.append((f"deck{k}", ((a - e, self.deck - t - e), (b + e, self.deck + e)),
                        (0.5 * (a + b), self.deck - t / 2), (0.0, 1.0), b - a + dx))
        return out

    def resolved_openings(self, dx) -> dict:
        """Each opening's width as the particles have it [m]."""
        return {name: w for name, _, _, _, w in self.opening_cuts(dx)}

    def _cut(self, pts, dx):
        return in_rectangles(pts, [rect for _, rect, _, _, _ in self.opening_cuts(dx)])

    def _in_hold(self, pts, dx):
        """Inside the hold and at least dx/2 from its faces (a fluid lattice that does not line up with the hull's
        keeps at least dx/2 from the plating)."""
        hold = self.hold(dx)
        return _polygon_inside(pts, hold) & (distance_to_outline(pts, hold) >= 0.5 * dx * (1 - 1e-6))

    def make_particles(self, dx, layers):
        pts = outline_lattice(self.outline(), dx)
        pts = pts[~_polygon_inside(pts, self.hold(dx))]
        return pts[~self._cut(pts, dx)]

    def contains(self, pts, dx=0.0):
        """The plating and what lies within dx/2 outside it, the hold's dx/2 next to it, the openings excepted."""
        poly = self.outline()
        outer = _polygon_inside(pts, poly) | (distance_to_outline(pts, poly) < 0.5 * dx * (1 - 1e-6))
        return outer & ~self._in_hold(pts, dx) & ~self._cut(pts, dx)

    def interior(self, pts, dx=0.0):
        return self._in_hold(pts, dx) & ~self._cut(pts, dx)

    def g_point(self):
        return np.asarray(self.cog, float) if self.cog is not None else np.array([self.center_x, self.waterline])

    # ---- what the flooding diagnostics read (sphkit.diagnostics.FloodingObserver) --------------------
    def flooding_geometry(self, dx) -> dict:
        """The hold and the openings in the pose at t = 0: {"hold": polygon, "openings": [(name, centre,
        outward normal, resolved width)]}; :meth:`to_initial_frame` maps particles into that pose."""
        return {"hold": self.hold(dx), "openings": [(n, c, nrm, w) for n, _, c, nrm, w in self.opening_cuts(dx)]}


def _lattice_span(origin, dx, lo, hi):
    """(first, last) centre of the round((hi - lo) / dx) lattice points (origin + dx (k + 1/2)) nearest to the
    middle of [lo, hi] (at least one)."""
    n = max(1, int(math.floor((hi - lo) / dx + 0.5)))
    mid = 0.5 * (lo + hi)
    # the first centre: n points centred on mid, snapped to the lattice
    k0 = int(math.floor((mid - origin) / dx - n / 2 + 0.5 + 1e-9))
    first = origin + dx * (k0 + 0.5)
    return first, first + dx * (n - 1)
