"""Horizon sizing from the route length (thesis 6.25) when the scenario does not give one."""

from __future__ import annotations

import itertools
import math

from planning.problem import Problem

Vec = tuple[float, float]


def _route_distance(problem: Problem) -> callable:
    """Obstacle-aware distance if the visibility graph is available, else straight lines."""
    polys = [o.polygon for o in problem.known_obstacles]
    try:
        from planning.visibility import shortest_path
    except ImportError:  # pragma: no cover - visibility is part of the package
        shortest_path = None

    def dist(a: Vec, b: Vec) -> float:
        if shortest_path is not None and polys:
            try:
                pts = shortest_path(a, b, polys)
                return sum(math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))
            except ValueError:
                pass
        return math.dist(a, b)

    return dist


def tour_length(problem: Problem, start: Vec, target: Vec | None) -> float:
    """Length of a good tour start -> all waypoints -> target (given order if fixed)."""
    dist = _route_distance(problem)
    ws = [w.at for w in problem.waypoints]
    if problem.planner.order == "fixed" or len(ws) > 7:
        orders = [ws] if problem.planner.order == "fixed" else [_nearest_neighbour(start, ws)]
    else:
        orders = [list(o) for o in itertools.permutations(ws)]
    cache: dict[tuple[Vec, Vec], float] = {}

    def d(a: Vec, b: Vec) -> float:
        if (a, b) not in cache:
            cache[(a, b)] = dist(a, b)
        return cache[(a, b)]

    best = math.inf
    for order in orders:
        pts = [start, *order] + ([target] if target is not None else [])
        best = min(best, sum(d(pts[i], pts[i + 1]) for i in range(len(pts) - 1)))
    return 0.0 if best == math.inf else best


def _nearest_neighbour(start: Vec, ws: list[Vec]) -> list[Vec]:
    left, out, cur = list(ws), [], start
    while left:
        nxt = min(left, key=lambda w: math.dist(cur, w))
        out.append(nxt)
        left.remove(nxt)
        cur = nxt
    return out


def auto_horizon_s(problem: Problem) -> float:
    """T = Γ (s_path / v_max + time lost accelerating and braking), at least a few steps."""
    v = problem.vehicle
    a = v.f_max / v.mass
    n_uav = len(problem.uavs)
    times = []
    for u in problem.uavs:
        length = tour_length(problem, u.start[:2], u.target)
        if n_uav > 1 and problem.waypoints:
            length = length / n_uav * 1.3  # shared waypoints: each UAV flies part of the tour
        s0 = math.hypot(u.start[2], u.start[3])
        t = length / v.v_max + (v.v_max - s0) / (2 * a)
        if u.base is not None or (u.final is not None and math.hypot(u.final[2], u.final[3]) < v.v_min):
            t += v.v_max / (2 * a)
        times.append(t)
    t = max(times) * problem.planner.horizon_factor
    return max(t, 4 * problem.planner.dt)
