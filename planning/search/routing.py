"""What every search plan shares: vehicle limits, UAV ends, transits, visits, flight time."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planning.plan import Sample, UavPath, Visit
from planning.problem import Problem
from planning.search.flight import Limits, Track, rounded_polyline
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
    """Corner points from a to b: line of sight, or the shortest way around known obstacles."""
    polys = [o.polygon for o in problem.known_obstacles]
    if not polys or math.dist(a, b) < 1e-6:
        return [a, b]
    return shortest_path(a, b, polys, margin=route_margin(limits))


def transit(a: Point, b: Point, problem: Problem, limits: Limits) -> Track:
    return rounded_polyline(route(a, b, problem, limits), limits)


def path_with_visits(name: str, samples: list[Sample], visit_points: Sequence[Point],
                     waypoint_ids: Sequence[int], max_miss: float) -> UavPath:
    """The path, with a Visit at the nearest sample of each waypoint it passes within max_miss."""
    xy = np.array([(s.x, s.y) for s in samples])
    visits = []
    for wid, p in zip(waypoint_ids, visit_points, strict=True):
        d = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])
        k = int(np.argmin(d))
        if d[k] <= max_miss:
            visits.append(Visit(waypoint=wid, index=k))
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
