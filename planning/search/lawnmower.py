"""Waypoints that let a camera of range r_cam see a whole area (thesis 6.6, eqs. 6.4-6.11).

The first waypoint sits r_cam*sqrt(gamma/2) in from the lower-left corner (6.6-6.7, so that the
corner is within r_cam*sqrt(gamma) of it, 6.4); further waypoints follow every 2*r_cam*gamma along
the column (6.8) and the columns every 2*r_cam*gamma (6.9), alternately upwards and downwards (6.10,
6.11), so visiting them in list order flies a zig-zag.

Arbitrary (also non-convex) polygons use the same offsets and spacing: each column owns a strip of
the area, and each connected piece of that strip gets its own run of waypoints, so a notch in the
polygon splits a column instead of leaving part of it unseen. For a rectangle this is exactly the
thesis's grid. Where a step of 2*r_cam*gamma would put the last row or column beyond the far edge,
it is pulled back to the mirror of the first offset (steps that stay inside the area are kept
exactly as 6.8-6.9 give them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely import affinity
from shapely.geometry import MultiPolygon, Polygon, box


def first_offset(r_cam: float, gamma: float) -> float:
    """Distance of the first waypoint from x_min and from y_min (6.6, 6.7)."""
    return r_cam * math.sqrt(gamma / 2.0)


def spacing(r_cam: float, gamma: float) -> float:
    """Distance between neighbouring waypoints and columns (6.8-6.10)."""
    return 2.0 * r_cam * gamma


def visit_tolerance(r_cam: float, gamma: float) -> float:
    """How far off a waypoint the UAV may pass and still see all the waypoint stands for: the area's
    corner is r_cam*sqrt(gamma) from the first waypoint (6.4), so a pass within r_cam*(1 - sqrt(gamma))
    of it still sees the corner; lanes, 2*r_cam*gamma apart, keep r_cam*(1 - gamma) of overlap on
    each side, which is more. Between samples the track may stray further: the coverage certificate
    of the plan as flown has the last word."""
    return r_cam * (1.0 - math.sqrt(gamma))


def _positions(lo: float, hi: float, offset: float, step: float, even: bool = False) -> list[float]:
    """1-D run from lo+offset in steps of `step` until hi is within `offset` of the last one.

    `even` spreads the same number of positions evenly instead (no short last step)."""
    if hi - lo <= 2.0 * offset:
        return [(lo + hi) / 2.0]
    if even:
        n = math.ceil((hi - lo - 2.0 * offset) / step - 1e-9)
        return [lo + offset + (hi - lo - 2.0 * offset) * k / n for k in range(n + 1)]
    out = [lo + offset]
    while out[-1] + offset < hi:
        nxt = out[-1] + step
        out.append(nxt if nxt <= hi else max(hi - offset, out[-1]))
        if out[-1] == out[-2]:
            out.pop()
            break
    return out


def _pieces(geom) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [geom] if geom.area > 0 else []
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if g.area > 0]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and g.area > 0]


def lanes(
    area: Polygon,
    r_cam: float,
    gamma: float,
    angle_deg: float = 0.0,
    offsets: tuple[float, float] | None = None,
    even: bool = False,
) -> list[list[tuple[float, float]]]:
    """Columns of waypoints in zig-zag order (each inner list one column piece).

    `angle_deg` turns the grid: 0 gives the thesis's columns of constant x; otherwise the grid is
    turned by that angle (used by the IAMSAR track patterns to follow the area's long or short
    axis). `offsets` (across, along the columns) replace the thesis's r_cam*sqrt(gamma/2); `even`
    spreads columns and rows evenly (same count, no short last step) instead of 6.8-6.9's fixed step.
    """
    if r_cam <= 0 or not 0 < gamma <= 1:
        raise ValueError("camera range must be > 0 and gamma in (0, 1]")
    centre = area.centroid
    work = affinity.rotate(area, -angle_deg, origin=centre) if angle_deg else area
    step = spacing(r_cam, gamma)
    off_x, off = offsets if offsets is not None else (first_offset(r_cam, gamma),) * 2
    x_min, y_min, x_max, y_max = work.bounds
    xs = _positions(x_min, x_max, off_x, step, even)
    out: list[list[tuple[float, float]]] = []
    for k, x in enumerate(xs):
        lo = x_min if k == 0 else (xs[k - 1] + x) / 2.0
        hi = x_max if k == len(xs) - 1 else (x + xs[k + 1]) / 2.0
        strip = work.intersection(box(lo, y_min - 1.0, hi, y_max + 1.0))
        pieces = sorted(_pieces(strip), key=lambda p: p.bounds[1])
        upward = k % 2 == 0  # 6.11: odd columns (1st, 3rd, ...) go up, even ones come down
        if not upward:
            pieces.reverse()
        for piece in pieces:
            _, py0, _, py1 = piece.bounds
            ys = _positions(py0, py1, off, step, even)
            if not upward:
                ys.reverse()
            out.append([(x, y) for y in ys])
    if angle_deg:
        a = math.radians(angle_deg)
        ca, sa = math.cos(a), math.sin(a)
        cx, cy = centre.x, centre.y
        out = [
            [(cx + ca * (x - cx) - sa * (y - cy), cy + sa * (x - cx) + ca * (y - cy)) for x, y in lane]
            for lane in out
        ]
    return out


def rows(lanes_: Sequence[Sequence[tuple[float, float]]], step: float) -> list[list[tuple[float, float]]]:
    """The same waypoints swept across the columns instead of along them: grouped into rows where
    their along-column coordinate leaves a gap of more than half a step, each row flown across, in
    alternate directions. Over an area wider than it is long, and for UAVs whose bases lie along a
    column's end, rows are the shorter way round (thesis case-3 area with two UAVs on its side:
    their 60-s MILP found the row sweep). Columns of a polygon have their own row offsets: a row takes
    at most one waypoint of each column, the next one of that column starting a row of its own, and
    the caller's coverage check has the last word."""
    points = sorted((p for lane in lanes_ for p in lane), key=lambda p: (p[1], p[0]))
    out: list[list[tuple[float, float]]] = []
    for p in points:
        same_column = out and any(abs(q[0] - p[0]) < 1e-6 for q in out[-1])
        if out and p[1] - out[-1][-1][1] <= step / 2 and not same_column:
            out[-1].append(p)
        else:
            out.append([p])
    return [sorted(row, key=lambda p: (p[0], p[1]), reverse=k % 2 == 1) for k, row in enumerate(out)]


def waypoints(area: Polygon, r_cam: float, gamma: float) -> list[tuple[float, float]]:
    """The thesis's wp_set: all waypoints in zig-zag visiting order."""
    return [p for lane in lanes(area, r_cam, gamma) for p in lane]


def path_length(points: Sequence[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


def skip_order(lanes_: Sequence[Sequence[tuple[float, float]]], gap: int) -> list[list[tuple[float, float]]]:
    """The same lane pieces flown in `gap` passes over the area, each taking every gap-th column
    (pass j: columns j, j+gap, j+2*gap, ..., all passes the same way across), so that no lane turn
    joins columns closer than gap * spacing: a vehicle too wide-turning for the neighbouring
    column reaches the one `gap` columns on. A long leg back across the area joins the passes.
    Within a column the pieces keep their order; columns alternate up and down within a pass."""
    columns: dict[float, list[list[tuple[float, float]]]] = {}
    for lane in lanes_:
        columns.setdefault(round(lane[0][0], 6), []).append(sorted(lane, key=lambda p: p[1]))
    xs = sorted(columns)
    out: list[list[tuple[float, float]]] = []
    upward = True
    for j in range(gap):
        for x in xs[j::gap]:
            pieces = sorted(columns[x], key=lambda run: run[0][1])
            if not upward:
                pieces = [run[::-1] for run in reversed(pieces)]
            out.extend(pieces)
            upward = not upward
    return out
