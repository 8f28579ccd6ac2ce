"""Horizon sizing from the route length (thesis 6.25) when the scenario does not give one."""

from __future__ import annotations

import itertools
import math

from planning.milp.route_warm_start import warm_start_trajectory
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


def _best_tour(problem: Problem, start: Vec, target: Vec | None,
               ws: list[Vec] | None = None) -> tuple[float, list[Vec]]:
    """Length and stops (waypoints in order) of a good tour start -> waypoints ws (default: all)
    -> target."""
    dist = _route_distance(problem)
    ws = [w.at for w in problem.waypoints] if ws is None else ws
    if problem.planner.order == "fixed" or len(ws) > 7:
        orders = [ws] if problem.planner.order == "fixed" else [_nearest_neighbour(start, ws)]
    else:
        orders = [list(o) for o in itertools.permutations(ws)]
    cache: dict[tuple[Vec, Vec], float] = {}

    def d(a: Vec, b: Vec) -> float:
        if (a, b) not in cache:
            cache[(a, b)] = dist(a, b)
        return cache[(a, b)]

    best, best_order = math.inf, ws
    for order in orders:
        pts = [start, *order] + ([target] if target is not None else [])
        length = sum(d(pts[i], pts[i + 1]) for i in range(len(pts) - 1))
        if length < best:
            best, best_order = length, order
    return (0.0 if best == math.inf else best), list(best_order)


def shares(problem: Problem) -> list[list[Vec]]:
    """Waypoints per UAV for sizing: each to the UAV whose start is nearest, counting what that UAV
    already has (the MILP shares them optimally; this only needs to be a fair guess)."""
    out: list[list[Vec]] = [[] for _ in problem.uavs]
    for w in problem.waypoints:
        if problem.planner.order == "fixed":
            out[0].append(w.at)
            continue
        load = [sum(math.dist(q, w.at) for q in s) for s in out]
        p = min(range(len(out)), key=lambda i: math.dist(problem.uavs[i].start[:2], w.at) + 0.5 * load[i])
        out[p].append(w.at)
    return out


def flown_time_s(problem: Problem, uav_index: int, cap_s: float,
                 order: list[Vec] | None = None) -> float | None:
    """Time the vehicle model takes to fly UAV uav_index's tour (route_warm_start.py), None if it
    does not arrive within cap_s. Unlike length / v_max this counts the turns: the thesis vehicle
    (1.5 N) needs about 740 m of radius at top speed, so a tour that doubles back at a waypoint
    takes two to three times its straight-line time. `order`: the waypoints to fly, in order
    (default: all of them, in the best tour's order)."""
    from planning.visibility import shortest_path

    u, veh, dt = problem.uavs[uav_index], problem.vehicle, problem.planner.dt
    if order is None:
        _, order = _best_tour(problem, u.start[:2], u.target)
    stops = [u.start[:2], *order] + ([u.target] if u.target is not None else [])
    polys = [tuple(o.polygon) for o in problem.known_obstacles]
    path: list[Vec] = [stops[0]]
    hits = []
    for a, b in zip(stops, stops[1:], strict=False):
        try:
            leg = shortest_path(a, b, polys, margin=0.25 * veh.v_max * dt) if polys else [a, b]
        except ValueError:
            leg = [a, b]
        path += [tuple(q) for q in leg[1:]]
        hits.append(len(path) - 1)
    if len(path) < 2:
        return 0.0
    tol = problem.planner.waypoint_tolerance
    length = sum(math.dist(path[i], path[i + 1]) for i in range(len(path) - 1))
    best = None
    for cruise in (veh.v_max, 0.6 * veh.v_max):
        # flown in growing pieces of time: the model keeps flying (circling) after it arrives, and
        # most tours arrive within twice their straight-line time
        steps = max(4, math.ceil(2 * length / cruise / dt))
        while True:
            n = min(steps, max(1, math.ceil(cap_s / dt)))
            ws = warm_start_trajectory(path, start_velocity=u.start[2:], v_max=veh.v_max, v_min=veh.v_min,
                                       f_max=veh.f_max, mass=veh.mass, dt=dt, steps=n, cruise_speed=cruise,
                                       corner_tolerance=max(1.0, tol), hit_vertices=hits[:-1],
                                       polygon_sides=veh.polygon_sides, arrival_tolerance=max(1.0, tol),
                                       wind=problem.wind.velocity)
            if ws.arrival_index is not None or n * dt >= cap_s:
                break
            steps *= 2
        if ws.arrival_index is not None:
            t = ws.arrival_index * dt
            best = t if best is None else min(best, t)
    return best


def _nearest_neighbour(start: Vec, ws: list[Vec]) -> list[Vec]:
    left, out, cur = list(ws), [], start
    while left:
        nxt = min(left, key=lambda w: math.dist(cur, w))
        out.append(nxt)
        left.remove(nxt)
        cur = nxt
    return out


def auto_horizon_s(problem: Problem, *, fly: bool = True) -> float:
    """The longest UAV's tour time: Γ (s_path / v_max + the time lost accelerating and braking), or
    its share of the waypoints flown through the vehicle model (turns included) if that is longer
    (fly=False: the estimate alone)."""
    v = problem.vehicle
    a = v.f_max / v.mass
    n_uav = len(problem.uavs)
    share = shares(problem)
    times = []
    for i, u in enumerate(problem.uavs):
        length, order = _best_tour(problem, u.start[:2], u.target)
        if n_uav > 1:
            _, order = _best_tour(problem, u.start[:2], u.target, share[i])
        if n_uav > 1 and problem.waypoints:
            length = length / n_uav * 1.3  # shared waypoints: each UAV flies part of the tour
        s0 = math.hypot(u.start[2], u.start[3])
        t = length / v.v_max + (v.v_max - s0) / (2 * a)
        if u.lands(v.v_min):
            t += v.v_max / (2 * a)
        flown = flown_time_s(problem, i, cap_s=6 * t + 60 * problem.planner.dt, order=order) if fly else None
        # Γ is the thesis's margin over the ideal time; the flown time has its margin already (the
        # model flies the turns with part of the force held back). More than needed is not free: a
        # min-fuel plan must be at its goal at the last step, and with a minimum speed it then
        # wanders to use up the spare time.
        times.append(max(t * problem.planner.horizon_factor, flown or 0.0))
    return max(max(times), 4 * problem.planner.dt)
