"""Pattern tracks (spiral, IAMSAR) that go around known obstacles inside the search area.

A pattern is drawn for open water; where its track runs into a known obstacle (grown by the routing
margin), that stretch is cut out and replaced by the shortest way around on the visibility graph.
The replacement starts and ends a turn radius before and after the obstacle, on the track itself,
and its corners are rounded, so the UAV leaves and rejoins the pattern with a turn arc instead of
a jump in heading. Whatever the camera misses there shows up in the coverage certificate.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.ops import unary_union

from planning.problem import Problem
from planning.search.crossing import meets_obstacle
from planning.search.routing import SAMPLE_DT, Point, SearchPlanError, leaving_margin, route_margin
from planning.search.timing import Limits, Track, flyover_polyline, rounded_polyline, timed
from planning.visibility import NoPathError, shortest_path

# Kept between the obstacle and the chords the UAV flies between samples.
CHORD_ALLOWANCE_M = 1.0
MARGIN_STEPS = (1.0, 1.25, 1.5, 2.0, 3.0)  # of the routing margin, tried in turn


def bypass_obstacles(trk: Track, problem: Problem, limits: Limits) -> tuple[Track, int]:
    """The track with every stretch through a known obstacle replaced by a way around it, and how
    many stretches were replaced. A track that starts or ends inside an obstacle loses that end."""
    polys = [o.shape for o in problem.known_obstacles]
    if not polys or len(trk.xy) < 2:
        return trk, 0
    inside = _cut_mask(trk, polys, limits)
    if not inside.any():
        return trk, 0
    step = float(np.median(np.hypot(*np.diff(trk.xy, axis=0).T))) or 1.0
    lead = max(1, int(round(lead_in_m(limits) / step)))
    runs = _runs(inside, gap=2 * lead + 2)
    xy_parts: list[np.ndarray] = []
    v_parts: list[np.ndarray] = []
    cursor, replaced = 0, 0
    for i, j in runs:
        if i == 0 or j == len(inside):  # an end inside an obstacle: not flown
            if i == 0:
                cursor = j
            else:
                xy_parts.append(trk.xy[cursor:i])
                v_parts.append(trk.v_limit[cursor:i])
                cursor = len(inside)
            continue
        a = max(cursor, i - 1 - lead)
        b = min(len(inside) - 1, j + lead)
        # The track's own last step before the cut and first after it keep the heading there, so
        # the rounded corners at both joins turn from and onto the pattern (slowing as they must).
        a0, b1 = max(cursor, a - 1), min(len(inside) - 1, b + 1)
        ends = [tuple(map(float, trk.xy[k])) for k in (a0, a, i - 1, j, b, b1)]
        around = _around(ends, polys, limits)
        b = b1
        xy_parts.append(trk.xy[cursor:a0])
        v_parts.append(trk.v_limit[cursor:a0])
        xy_parts.append(around.xy)
        v_parts.append(around.v_limit)
        cursor = b + 1
        replaced += 1
    xy_parts.append(trk.xy[cursor:])
    v_parts.append(trk.v_limit[cursor:])
    if not any(len(p) for p in xy_parts):
        raise SearchPlanError(
            f"the pattern's whole track lies within the {route_margin(limits):.0f} m the UAVs keep from "
            "known obstacles, so none of it can be flown; move the search area or its centre away "
            "from them")
    xy, v = np.vstack([p for p in xy_parts if len(p)]), np.concatenate([p for p in v_parts if len(p)])
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    return Track(xy[keep], v[keep]), replaced


def _cut_mask(trk: Track, polys: list, limits: Limits) -> np.ndarray:
    """Which track points are cut out. Cut where the track comes within the widest margin tried,
    so every try starts from free points; but a small pattern next to obstacles would be cut out
    whole that way, or lose an end that is only near an obstacle, not within the routing margin of
    it. So the widest margin that keeps such ends and some of the track is used."""
    strict = unary_union([p.buffer(route_margin(limits) + 1.0) for p in polys])
    free_ends = [not strict.contains(shapely.Point(*trk.xy[k])) for k in (0, -1)]
    inside = np.zeros(len(trk.xy), dtype=bool)
    for factor in reversed(MARGIN_STEPS):
        grown = unary_union([p.buffer(factor * route_margin(limits) + 1.0) for p in polys])
        inside = shapely.contains_xy(grown, trk.xy[:, 0], trk.xy[:, 1])
        ends_kept = not any(free and inside[k] for free, k in zip(free_ends, (0, -1), strict=True))
        if ends_kept and not inside.all():
            break
    return inside


def lead_in_m(limits: Limits) -> float:
    """How much pattern before and after an obstacle the way around replaces: a turn radius, but
    at most a few routing margins. The rounded corners slow down to whatever radius fits, so a
    longer lead buys nothing, and with a wide-turning vehicle (933 m at 1.5 N) a full turn radius
    cut out neighbouring lanes and inner spiral laps the obstacle never touched."""
    return min(limits.turn_radius(), 2.0 * route_margin(limits) + 50.0)


def _around(ends: list[Point], polys: list, limits: Limits) -> Track:
    """A rounded way from ends[2] to ends[3] around the obstacles, led in by ends[:2] and out by
    ends[4:]. Rounding cuts every routed corner towards its obstacle, so the margin grows until
    the flown arcs stay clear (with the chord allowance), else the corners are flown over."""
    shapes = [list(p.exterior.coords)[:-1] for p in polys]
    corners: list[Point] = []
    margins = [factor * route_margin(limits) for factor in MARGIN_STEPS]
    # A cut closer to an obstacle than the margin (a small pattern hemmed in, cut at a narrower
    # band, see _cut_mask): the way around keeps what the cut points allow.
    closest = leaving_margin(ends[2], ends[3], tuple(tuple(map(tuple, c)) for c in shapes), margins[0])
    for margin in margins if closest >= margins[0] else [closest]:
        try:
            middle = shortest_path(ends[2], ends[3], shapes, margin=margin)
        except (NoPathError, ValueError):
            break  # the cut points themselves lie within this margin
        corners = [*ends[:2], *middle, *ends[4:]]
        around = rounded_polyline(corners, limits)
        if not meets_obstacle(_flown(around, limits), polys, margin=CHORD_ALLOWANCE_M):
            return around
    if not corners:
        raise NoPathError(f"no way around the obstacles from {ends[2]} to {ends[3]} on the pattern")
    # Flown over, each turn tightened (slowing down) where it would swing into an obstacle.
    return flyover_polyline(corners, limits, avoid=unary_union(polys).buffer(CHORD_ALLOWANCE_M))


def _flown(trk: Track, limits: Limits) -> list[Point] | np.ndarray:
    """What the UAV flies of a track: the chords between its samples, SAMPLE_DT apart."""
    samples = timed(trk, limits, SAMPLE_DT, v_start=limits.v_max, v_end=limits.v_max)
    return [(p.x, p.y) for p in samples] if len(samples) > 1 else trk.xy


def _runs(mask: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """[start, end) of each run of True; runs less than `gap` apart are one (one way around both,
    since a lead-out would otherwise land inside the next obstacle)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    out: list[tuple[int, int]] = []
    for s, e in zip(edges[::2], edges[1::2], strict=True):
        if out and s - out[-1][1] < gap and out[-1][0] > 0:  # a run from the start stays its own
            out[-1] = (out[-1][0], int(e))
        else:
            out.append((int(s), int(e)))
    return out
