"""Small geometry helpers shared by the planners: obstacle polygons and their safety margins.

Polygons travel between modules as plain tuples of (x, y) corners (x north, y east, metres), so
plan.json, the scenario file and the MILP all see the same thing; shapely is used inside.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import shapely
from shapely.geometry import Polygon

Point = tuple[float, float]
Corners = Sequence[Point]


def as_polygon(corners: Corners, *, name: str = "polygon") -> Polygon:
    """A valid shapely polygon from corners, or ValueError naming `name` and what is wrong."""
    pts = [tuple(map(float, p)) for p in corners]
    if len(pts) < 3:
        raise ValueError(f"{name} needs at least 3 corners, got {len(pts)}")
    if not all(len(p) == 2 and math.isfinite(p[0]) and math.isfinite(p[1]) for p in pts):
        raise ValueError(f"{name} has a corner that is not a finite (x, y) pair")
    poly = Polygon(pts)
    if poly.area <= 0.0:
        raise ValueError(f"{name} has zero area (its corners lie on one line)")
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        raise ValueError(f"{name} is not a simple polygon ({reason})")
    return poly


def corners_of(poly: Polygon) -> tuple[Point, ...]:
    """Exterior corners of a polygon, counter-clockwise, without the closing repeat."""
    ring = shapely.geometry.polygon.orient(poly, 1.0).exterior
    return tuple((float(x), float(y)) for x, y in ring.coords[:-1])


def enlarge(corners: Corners, margin: float, *, mitre_limit: float = 5.0) -> tuple[Point, ...]:
    """The polygon grown by `margin` metres on every side, with mitred (sharp) corners.

    Mitred rather than rounded so a square stays a square of four rows in the MILP, as in the
    thesis (3.66). A corner sharper than `mitre_limit` allows is bevelled, which still keeps every
    point of the result at least `margin` from the original.
    """
    poly = as_polygon(corners)
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    if margin == 0:
        return corners_of(poly)
    grown = poly.buffer(margin, join_style="mitre", mitre_limit=mitre_limit)
    return corners_of(grown)


def thesis_margin(v_max: float, dt: float) -> float:
    """Thesis (3.66): the margin that keeps a square obstacle clear of a chord of length v_max*dt.

    The worst chord crosses a corner at 45 degrees; its midpoint then reaches (v_max*dt/2)*sin 45
    into the enlarged square, which is exactly the margin.
    """
    return v_max * dt / 2.0 * math.sin(math.pi / 4)


def corner_cutting_margin(v_max: float, dt: float, corners: Corners) -> float:
    """The margin (3.66) generalised to any polygon: its sharpest convex corner decides.

    A chord of length L = v_max*dt with both ends on the enlarged boundary reaches deepest into a
    corner of interior angle a when it is symmetric about the bisector; it then just touches the
    true corner when the margin is (L/2)*cos(a/2). For a = 90 degrees this is (3.66). Assumes the
    corners are mitred by `enlarge` within its mitre limit (interior angles above about 23 degrees).
    It does not cover (3.62)-(3.63): an obstacle thinner than L can still be jumped over whole.
    """
    pts = corners_of(as_polygon(corners))
    n = len(pts)
    worst = 0.0
    for i in range(n):
        ax, ay = pts[i - 1]
        bx, by = pts[i]
        cx, cy = pts[(i + 1) % n]
        e1 = (bx - ax, by - ay)
        e2 = (cx - bx, cy - by)
        cross = e1[0] * e2[1] - e1[1] * e2[0]
        if cross <= 0:  # reflex or straight corner: a chord cannot cut it
            continue
        turn = math.atan2(cross, e1[0] * e2[0] + e1[1] * e2[1])
        interior = math.pi - turn
        worst = max(worst, math.cos(interior / 2.0))
    return v_max * dt / 2.0 * worst


def out_and_back(ends: Sequence[tuple[Point, Point]], p: Point) -> float:
    """The shortest start -> p -> end over the (start, end) pairs in `ends`: the least any one UAV
    must fly, in straight lines, to visit p (a floor under every plan: obstacles only add)."""
    return min(math.dist(s, p) + math.dist(p, e) for s, e in ends)
