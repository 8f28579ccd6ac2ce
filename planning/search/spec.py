"""The `[search]` table of a scenario, checked field by field.

Everything is local metres (x north, y east of home), like the rest of the planner. The area is a
shapely polygon so rectangles and arbitrary (non-convex) polygons go through the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from shapely.geometry import Point, Polygon
from shapely.validation import explain_validity

PATTERNS = ("lawnmower", "spiral", "expanding_square", "sector", "parallel_track", "creeping_line")
# Patterns flown around a datum (centre + radius) rather than over a polygon.
DATUM_PATTERNS = ("spiral", "expanding_square", "sector")
PLANNERS = ("auto", "milp", "heuristic")
KNOWN_FIELDS = {
    "pattern", "area", "polygon", "camera_range", "camera_half_angle_deg", "altitude", "gamma",
    "order", "center", "radius", "target_speed", "planner", "tolerance", "heading_deg", "coverage_goal",
}


class SearchSpecError(ValueError):
    """A bad `[search]` field ("" for the table itself); planning.scenario_spec adds the file line."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"[search] {field}: {message}" if field else f"[search]: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True, kw_only=True)
class SearchSpec:
    pattern: str
    area: Polygon  # what must be seen; for datum patterns without an area, the disc centre/radius
    camera_range: float  # r_cam, m
    gamma: float = 0.8  # waypoint spacing factor (6.4-6.10)
    order: str = "free"  # "free" | "fixed" (6.24)
    center: tuple[float, float] | None = None
    radius: float | None = None
    target_speed: float = 0.0  # m/s, for the spiral's overlap (7.45-7.47)
    planner: str = "auto"  # lawnmower: "auto" weighs MILP plan time against flight time saved
    tolerance: float = 5.0  # m, how far the flown chords may stray from a curved pattern
    heading_deg: float | None = None  # first-leg heading for IAMSAR patterns (default: from base)
    coverage_goal: float = 0.995  # the heuristic tour takes the fastest candidate seeing this much


def _number(table: dict[str, Any], name: str, default: float | None = None) -> float | None:
    if name not in table:
        return default
    value = table[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SearchSpecError(name, f"expected a finite number, got {value!r}")
    return float(value)


def _point(table: dict[str, Any], name: str) -> tuple[float, float] | None:
    if name not in table:
        return None
    value = table[name]
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise SearchSpecError(name, f"expected [x, y] in metres, got {value!r}")
    return float(value[0]), float(value[1])


def _rectangle(value: Any) -> Polygon:
    if (
        not isinstance(value, list | tuple)
        or len(value) != 4
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise SearchSpecError("area", f"expected [x_min, y_min, x_max, y_max], got {value!r}")
    x0, y0, x1, y1 = (float(v) for v in value)
    if not (x1 > x0 and y1 > y0):
        raise SearchSpecError(
            "area", f"is empty: need x_max > x_min and y_max > y_min, got {list(value)!r}"
        )
    return Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _polygon(value: Any) -> Polygon:
    if not isinstance(value, list | tuple) or len(value) < 3:
        raise SearchSpecError("polygon", "expected at least three [x, y] corners")
    corners = []
    for i, p in enumerate(value):
        if (
            not isinstance(p, list | tuple)
            or len(p) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in p)
        ):
            raise SearchSpecError("polygon", f"corner {i} is not [x, y]: {p!r}")
        corners.append((float(p[0]), float(p[1])))
    poly = Polygon(corners)
    if not poly.is_valid:
        raise SearchSpecError("polygon", f"is not a simple polygon ({explain_validity(poly)})")
    if poly.area <= 0.0:
        raise SearchSpecError("polygon", "encloses no area")
    return poly


def camera_range_from(table: dict[str, Any]) -> float:
    """r_cam from `camera_range`, or from the half angle and altitude (7.41: r = h tan phi)."""
    r = _number(table, "camera_range")
    if r is not None:
        if r <= 0.0:
            raise SearchSpecError("camera_range", f"must be > 0 m, got {r:g}")
        return r
    phi = _number(table, "camera_half_angle_deg")
    h = _number(table, "altitude")
    if phi is None or h is None:
        raise SearchSpecError(
            "camera_range", "missing: give camera_range, or camera_half_angle_deg and altitude"
        )
    if not 0.0 < phi < 90.0:
        raise SearchSpecError("camera_half_angle_deg", f"must be between 0 and 90 degrees, got {phi:g}")
    if h <= 0.0:
        raise SearchSpecError("altitude", f"must be > 0 m, got {h:g}")
    return h * math.tan(math.radians(phi))


def parse_search(table: dict[str, Any]) -> SearchSpec:
    """Check a `[search]` table (as parsed from TOML) and return the spec."""
    if not isinstance(table, dict):
        raise SearchSpecError("", "must be a table [search]")
    unknown = sorted(set(table) - KNOWN_FIELDS)
    if unknown:
        raise SearchSpecError(unknown[0], f"unknown field (known: {', '.join(sorted(KNOWN_FIELDS))})")
    pattern = table.get("pattern", "lawnmower")
    if pattern not in PATTERNS:
        raise SearchSpecError("pattern", f"expected one of {', '.join(PATTERNS)}, got {pattern!r}")
    order = table.get("order", "free")
    if order not in ("free", "fixed"):
        raise SearchSpecError("order", f"expected 'free' or 'fixed', got {order!r}")
    planner = table.get("planner", "auto")
    if planner not in PLANNERS:
        raise SearchSpecError("planner", f"expected one of {', '.join(PLANNERS)}, got {planner!r}")
    r_cam = camera_range_from(table)
    gamma = _number(table, "gamma", 0.8)
    assert gamma is not None
    if not 0.0 < gamma <= 1.0:
        # gamma > 1 spaces lanes wider than the camera swath, leaving strips unseen.
        raise SearchSpecError("gamma", f"must be in (0, 1], got {gamma:g}")
    target_speed = _number(table, "target_speed", 0.0)
    assert target_speed is not None
    if target_speed < 0.0:
        raise SearchSpecError("target_speed", f"must be >= 0 m/s, got {target_speed:g}")
    tolerance = _number(table, "tolerance", 5.0)
    assert tolerance is not None
    if tolerance <= 0.0:
        raise SearchSpecError("tolerance", f"must be > 0 m, got {tolerance:g}")
    heading = _number(table, "heading_deg")
    goal = _number(table, "coverage_goal", 0.995)
    assert goal is not None
    if not 0.0 < goal <= 1.0:
        raise SearchSpecError("coverage_goal", f"must be in (0, 1], got {goal:g}")
    center = _point(table, "center")
    radius = _number(table, "radius")
    if radius is not None and radius <= 0.0:
        raise SearchSpecError("radius", f"must be > 0 m, got {radius:g}")

    if "area" in table and "polygon" in table:
        raise SearchSpecError("area", "give either area (a rectangle) or polygon, not both")
    area: Polygon | None = None
    if "area" in table:
        area = _rectangle(table["area"])
    elif "polygon" in table:
        area = _polygon(table["polygon"])

    if pattern in DATUM_PATTERNS:
        if center is None:
            if area is None:
                raise SearchSpecError("center", f"missing: the {pattern} pattern needs a centre (datum)")
            center = (area.centroid.x, area.centroid.y)
        if radius is None:
            if area is None:
                raise SearchSpecError("radius", f"missing: the {pattern} pattern needs a radius")
            c = Point(center)
            radius = max(c.distance(Point(p)) for p in area.exterior.coords)
        if area is None:
            area = Point(center).buffer(radius, quad_segs=64)
    elif area is None:
        raise SearchSpecError("area", f"missing: the {pattern} pattern needs area or polygon")
    return SearchSpec(
        pattern=pattern,
        area=area,
        camera_range=r_cam,
        gamma=gamma,
        order=order,
        center=center,
        radius=radius,
        target_speed=target_speed,
        planner=planner,
        tolerance=tolerance,
        heading_deg=heading,
        coverage_goal=goal,
    )

