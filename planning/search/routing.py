"""What every search plan shares: vehicle limits, UAV ends, transits, visits, flight time."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from planning.geometry import enlarge
from planning.plan import Sample, UavPath, Visit
from planning.problem import Problem
from planning.search.timing import Limits, Track, rounded_polyline
from planning.visibility import shortest_path

Point = tuple[float, float]
SAMPLE_DT = 1.0  # s between samples of heuristic and pattern plans


class SearchPlanError(ValueError):
    """The search cannot be flown; the message says which limit makes it so."""


def limits_of(problem: Problem) -> Limits:
    v = problem.vehicle
    return Limits(v_max=v.v_max, v_min=v.v_min, accel=v.f_max / v.mass)


def ends(problem: Problem) -> list[tuple[Point, Point]]:
    out = []
    for u in problem.uavs:
        start = (u.start[0], u.start[1])
        out.append((start, u.target or start))
    return out


def route_margin(limits: Limits) -> float:
    """How far routes keep from known obstacles: a tenth of the turn radius, at least 10 m."""
    return max(limits.turn_radius() * 0.1, 10.0)


def route(a: Point, b: Point, problem: Problem, limits: Limits) -> list[Point]:
    """Corner points from a to b: line of sight, or the shortest way around known obstacles.

    A base (or a start) closer to an obstacle than the routing margin is a legal place to take
    off from; the route then keeps a margin a little less than the base's own distance, so it can
    leave it, instead of finding no way at all."""
    polys = tuple(o.polygon for o in problem.known_obstacles)
    if not polys or math.dist(a, b) < 1e-6:
        return [a, b]
    margin = leaving_margin(a, b, polys, route_margin(limits))
    if not _grown(polys, margin).intersects(LineString([a, b])):
        return [a, b]  # in sight: the visibility graph would give the same, a thousand times slower
    return shortest_path(a, b, polys, margin=margin)


def route_through(stops: Sequence[Point], problem: Problem, limits: Limits) -> list[Point]:
    """The stops joined by `route` legs (corner points added where a leg goes around known
    obstacles). Legs in sight are found all at once: a 2000-stop tour routed leg by leg spent a
    second on line-of-sight checks, flown ten times over."""
    polys = tuple(o.polygon for o in problem.known_obstacles)
    if not polys or len(stops) < 2:
        return list(stops)
    xy = np.asarray(stops, dtype=float)
    region = _grown(polys, route_margin(limits))
    inside = shapely.contains_xy(region, xy[:, 0], xy[:, 1])
    legs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    # What route() returns without a search: neither end within the margin (so it keeps the full
    # margin) and the leg clear of the grown obstacles.
    direct = ~inside[:-1] & ~inside[1:] & ~shapely.intersects(region, legs)
    out = [stops[0]]
    for k, (a, b) in enumerate(zip(stops, stops[1:], strict=False)):
        out.extend([b] if direct[k] else route(a, b, problem, limits)[1:])
    return out


@functools.lru_cache(maxsize=64)
def _grown(polys: tuple[tuple[Point, ...], ...], margin: float) -> BaseGeometry:
    """The obstacles grown (mitred, as the visibility graph grows them) by `margin`, as one
    prepared region; a tour routes thousands of legs among the same few obstacles."""
    region = unary_union([Polygon(enlarge(p, margin) if margin > 0 else p) for p in polys])
    shapely.prepare(region)
    return region


def leaving_margin(a: Point, b: Point, polys: tuple[tuple[Point, ...], ...], margin: float) -> float:
    """`margin`, or the largest of a few smaller ones that leaves a and b outside every obstacle
    grown by it (a base next to an obstacle)."""
    ends = [ShapelyPoint(a), ShapelyPoint(b)]
    for f in (1.0, 0.7, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05):
        region = _grown(polys, f * margin)
        if not any(region.contains(e) for e in ends):
            return f * margin
    return 0.0


# Turns replaced for v_min keep this far from known obstacles (the chords between samples of a
# v_min turn bulge by well under a metre).
TURN_CLEARANCE_M = 3.0


def turn_region(problem: Problem) -> BaseGeometry | None:
    """What a turn replaced for v_min must keep out of: known obstacles and a few metres."""
    shapes = [o.shape for o in problem.known_obstacles]
    if not shapes:
        return None
    region = unary_union(shapes).buffer(TURN_CLEARANCE_M)
    shapely.prepare(region)
    return region


def known_region(problem: Problem) -> BaseGeometry | None:
    """The known obstacles as one region, grown by a metre (what turns must keep out of)."""
    shapes = [o.shape for o in problem.known_obstacles]
    if not shapes:
        return None
    region = unary_union(shapes).buffer(1.0)
    shapely.prepare(region)  # tested against every turn of a tour
    return region


def transit(a: Point, b: Point, problem: Problem, limits: Limits) -> Track:
    return rounded_polyline(route(a, b, problem, limits), limits)


def path_with_visits(name: str, samples: list[Sample], visit_points: Sequence[Point],
                     waypoint_ids: Sequence[int], max_miss: float) -> UavPath:
    """The path, with a Visit at the nearest sample of each waypoint it passes within max_miss."""
    xy = np.array([(s.x, s.y) for s in samples])
    visits = []
    if len(visit_points):
        # Nearest samples from a tree (a 2000-waypoint field against 6000 samples took 0.13 s per
        # path by brute force); of samples equally near, the first, as argmin would take.
        tree = shapely.STRtree(shapely.points(xy))
        (ip, near) = tree.query_nearest(shapely.points(np.asarray(visit_points, dtype=float)),
                                        all_matches=True)
        first = np.full(len(visit_points), len(xy), dtype=int)
        np.minimum.at(first, ip, near)
        for wid, p, k in zip(waypoint_ids, visit_points, first, strict=True):
            if np.hypot(xy[k, 0] - p[0], xy[k, 1] - p[1]) <= max_miss:
                visits.append(Visit(waypoint=wid, index=int(k)))
    visits.sort(key=lambda v: v.index)
    return UavPath(name=name, samples=tuple(samples), visits=tuple(visits), arrival_index=len(samples) - 1)


def flight_time(paths: Sequence[UavPath]) -> float:
    """Until the last UAV is home (its arrival sample; MILP paths idle at the base after it)."""
    out = 0.0
    for p in paths:
        if p.samples:
            k = p.arrival_index if p.arrival_index is not None else len(p.samples) - 1
            out = max(out, p.samples[k].t - p.samples[0].t)
    return out
