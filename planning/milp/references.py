"""The warm start's references: each UAV's route flown through the vehicle model, as positions
per step, the step of each waypoint visit and the arrival step (planning/milp/warmstart.py turns
them into fixed binaries).

A route goes start -> waypoints in a good order -> target, around the obstacles (visibility
graph), and turns like the vehicle where it must (turns.py): out of the start heading, after each
waypoint, into a final velocity. It is flown at a cruise speed (`timed`), spread evenly over the
horizon (`uniform`), or at the speed that meets a min-fuel target at the last step (`matched`,
with loiter circles where even the slowest flight is early). `reference_steps` sizes the
automatic horizon so that they fit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from planning.milp.geometry import planned_polygon
from planning.milp.model import Model
from planning.milp.route_warm_start import warm_start_trajectory
from planning.milp.turns import clear_turn, loiter_circle

Vec = tuple[float, float]


def _route(m: Model, a: Vec, b: Vec) -> list[Vec]:
    key = (tuple(a), tuple(b))
    if key not in m.routes:
        m.routes[key] = _shortest(m, a, b)
    return list(m.routes[key])


def _shortest(m: Model, a: Vec, b: Vec) -> list[Vec]:
    from planning.visibility import NoPathError, shortest_path

    polys = [tuple(planned_polygon(m.problem, o).exterior.coords)[:-1] for o in m.problem.known_obstacles]
    bounds = m.problem.bounds
    bb = None if bounds is None else (bounds.x_min, bounds.y_min, bounds.x_max, bounds.y_max)
    clearance = 0.25 * m.problem.vehicle.v_max * m.dt  # room for the LP to round the corners
    for margin in (clearance, 0.5 * clearance, 0.0):
        try:
            return shortest_path(a, b, polys, margin=margin, bounds=bb)
        except (NoPathError, ValueError):
            continue
    return [a, b]


def stops_route(m: Model, p: int, order: list[int], turn_radius: float) -> tuple[list[Vec], list[int]]:
    """UAV p's route start -> waypoints in `order` -> target, and the index of each stop in it.

    With turn_radius > 0 the route turns like the vehicle where it must (planning/milp/turns.py):
    out of the start velocity's heading, after each waypoint, and into a given final velocity.
    """
    key = ("stops", p, tuple(order), turn_radius)
    if key not in m.routes:
        m.routes[key] = _turning_route(m, p, order, turn_radius)
    path, hits = m.routes[key]
    return list(path), list(hits)


def _room(m: Model) -> tuple[list, float, Callable[[Vec], bool]]:
    """What a reference turn or loiter must keep clear of: the planned obstacles, a clearance, and
    a test for being inside the area."""
    pr = m.problem
    polys = [planned_polygon(pr, o) for o in pr.known_obstacles]
    b = pr.bounds

    def inside(q: Vec) -> bool:
        return b is None or (b.x_min <= q[0] <= b.x_max and b.y_min <= q[1] <= b.y_max)

    return polys, 0.1 * pr.vehicle.v_max * m.dt, inside


def _tightest_radius(m: Model) -> float:
    """The turn radius of a reference flown at the lowest speed the MILP allows."""
    veh = m.problem.vehicle
    v_lo = max(veh.v_min / math.cos(math.pi / veh.polygon_sides), 1.0)
    return v_lo * v_lo / turn_acceleration(m)


def _turning_route(m: Model, p: int, order: list[int], turn_radius: float) -> tuple[list[Vec], list[int]]:
    pr = m.problem
    u = pr.uavs[p]
    stops = [u.start[:2]] + [pr.waypoints[c].at for c in order] + ([u.target] if u.target else [])
    polys, clearance, inside = _room(m)
    tightest = _tightest_radius(m)

    def turn(at: Vec, heading, towards: Vec, leads=(0.0, 1.0, 2.0)) -> list[Vec]:
        if turn_radius <= 0 or math.hypot(*heading) < 0.5:
            return []
        # where the cruise speed's circle meets an obstacle, the slowest one may still fit
        for r in dict.fromkeys((turn_radius, min(turn_radius, tightest))):
            pts = clear_turn(at, heading, towards, r, polys, clearance, inside, leads)
            if pts:
                # a point straight ahead first: the stop is then no corner of the route, which
                # the flown reference passes on its heading (a corner it must visit is turned
                # after with a radius from the tolerance, hundreds of metres for a slight bend)
                h = np.asarray(heading, dtype=float) / math.hypot(*heading)
                ahead = (float(at[0] + h[0]), float(at[1] + h[1]))
                return pts if pts[0] == ahead else [ahead, *pts]
        return []

    path: list[Vec] = [stops[0]]
    path += turn(stops[0], u.start[2:], _route(m, stops[0], stops[1])[1] if len(stops) > 1 else stops[0])
    end_turn: list[Vec] = []
    if u.final is not None and len(stops) > 1:
        # (flown backwards from the final state: a straight run into it first, so that the flown
        # reference settles on the final heading after its last turn instead of ending in it)
        back = turn(stops[-1], (-u.final[2], -u.final[3]), _route(m, stops[-1], stops[-2])[1],
                    leads=(0.5, 1.0, 2.0, 0.0))
        end_turn = back[::-1]
    hits = []
    for i in range(len(stops) - 1):
        last = i == len(stops) - 2
        goal = end_turn[0] if last and end_turn else stops[i + 1]
        path += _route(m, path[-1], goal)[1:]
        if last and end_turn:
            path += end_turn[1:] + [stops[-1]]
        hits.append(len(path) - 1)
        if not last:
            heading = np.subtract(path[-1], path[-2]) if len(path) > 1 else (0.0, 0.0)
            path += turn(path[-1], heading, _route(m, stops[i + 1], stops[i + 2])[1])
    return path, hits


def _length(route: list[Vec]) -> float:
    return sum(math.dist(route[i], route[i + 1]) for i in range(len(route) - 1))


def assign_orders(m: Model) -> list[list[list[int]]]:
    """Candidate waypoint orders per UAV (best first): nearest start shares them out for several
    UAVs, then each share's orders by straight-line tour length (the two best are tried)."""
    pr = m.problem
    n_w = len(pr.waypoints)
    if len(pr.uavs) == 1 or pr.planner.order == "fixed":
        share = [list(range(n_w))] + [[] for _ in pr.uavs[1:]]
    else:
        share = [[] for _ in pr.uavs]
        for c, w in enumerate(pr.waypoints):
            loads = [sum(math.dist(pr.waypoints[i].at, w.at) for i in s) for s in share]
            p = min(range(len(pr.uavs)), key=lambda q: math.dist(pr.uavs[q].start[:2], w.at) + 0.5 * loads[q])
            share[p].append(c)
    out = []
    for p, s in enumerate(share):
        if pr.planner.order == "fixed" or len(s) > 6:
            out.append([s])
            continue
        u = pr.uavs[p]

        def length(perm: tuple[int, ...], u=u) -> float:
            pts = [u.start[:2]] + [pr.waypoints[c].at for c in perm] + ([u.target] if u.target else [])
            return sum(math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))

        out.append([list(q) for q in sorted(itertools.permutations(s), key=length)[:2]])
    if m.orders is not None and pr.planner.order != "fixed":
        # the caller's tour first; each UAV's own options stay behind it
        out = [[list(h)] + [o for o in opts if o != list(h)] for h, opts in zip(m.orders, out, strict=True)]
    return out


def earliest_reference_step(m: Model) -> int:
    """No warm-start reference arrives before this step: each flies its UAV's stops (start, its
    share of the waypoints, target) in one of the orders of assign_orders, and the straight lines
    between them at top speed are a floor on that flight."""
    pr = m.problem
    options = assign_orders(m)
    variants = [[opts[min(i, len(opts) - 1)] for opts in options] for i in range(max(map(len, options)))]
    v, a = pr.vehicle.v_max_outer, pr.vehicle.a_max_outer
    best = math.inf
    for orders in variants:
        need = 0.0
        for u, order in zip(pr.uavs, orders, strict=True):
            pts = [u.start[:2]] + [pr.waypoints[c].at for c in order] + ([u.target] if u.target else [])
            length, s0 = _length(pts), min(math.hypot(*u.start[2:]), v)
            stop = v if u.base is not None else 0.0  # a base: at rest there
            t = length / v
            if length >= (v * v - s0 * s0 + stop * stop) / (2 * a):  # room to reach top speed and brake
                t += ((v - s0) ** 2 + stop * stop) / (2 * a * v)
            need = max(need, t / pr.planner.dt)
        best = min(best, need)
    return int(best) if math.isfinite(best) else 0


_A_TURN = 0.9  # share of the force a reference turn plans for, leaving the rest for corrections
Reference = tuple[np.ndarray, dict[int, int], int | None]


def turn_acceleration(m: Model) -> float:
    """Sideways acceleration a reference turn plans for (radius = v^2 / this)."""
    veh = m.problem.vehicle
    return _A_TURN * veh.f_max / veh.mass * math.cos(math.pi / veh.polygon_sides)


def fly(m: Model, p: int, order: list[int], cruise: float, turn_radius: float, steps: int | None = None,
         loops: tuple[int, list[Vec]] = (0, [])):
    """UAV p's route flown through the vehicle model (planning/milp/route_warm_start.py) for the horizon;
    `loops`: that many times round a loiter circle through the target at the end."""
    pr, n = m.problem, m.n_steps if steps is None else steps
    u, veh = pr.uavs[p], pr.vehicle
    path, hits = stops_route(m, p, order, turn_radius)
    if len(path) == 1:
        path.append(path[0])
    k, circle = loops
    if k:  # the circles start and end on the route's last leg, at circle[-1]
        end = [] if circle[-1] == path[-1] else [circle[-1], path[-1]]
        path = path[:-1] + end[:1] + circle * k + end[1:]
    tol = min([pr.planner.waypoint_tolerance] + [pr.tolerance(pr.waypoints[c]) for c in order])
    return warm_start_trajectory(
        path, start_velocity=u.start[2:], v_max=veh.v_max, v_min=veh.v_min, f_max=veh.f_max, mass=veh.mass,
        dt=m.dt, steps=n, cruise_speed=cruise, corner_tolerance=max(1.0, tol), hit_vertices=hits[:-1],
        polygon_sides=veh.polygon_sides, arrival_tolerance=max(1.0, tol), stop_at_end=u.lands(veh.v_min),
        wind=pr.wind.velocity)


def reference_steps(m: Model, cap: int) -> int | None:
    """A horizon (steps) the UAVs' turning references fit in, from m.n_steps: at least what the
    slowest UAV needs to reach its target, with the landing phase and room to brake where it lands
    (None: it does not arrive within `cap`); and, for a min-fuel target met at the last step, not
    so much more than its slowest flight that it must wait without room for a loiter circle.

    The automatic horizon flies the plain route; one that must turn into a final velocity, or back
    after a waypoint, can need far longer, and with a horizon too short for every reference the
    warm start has nothing that fits (a final state beside an obstacle, pointing at it: the route
    arrives from the other side and the reference must loop round to come in on the heading).
    A min-fuel target reached five steps early even at the lowest speed is as bad: a circle takes
    twenty.
    """
    pr, n = m.problem, m.n_steps
    acc = turn_acceleration(m)
    options = assign_orders(m)
    veh = pr.vehicle
    need = 0
    slowest = _slowest(m)
    early: dict[int, tuple[int, float]] = {}  # end-kind UAV -> (slowest arrival, steps of a circle)
    for p, u in enumerate(pr.uavs):
        if m.arrival_kind(p) is None:
            continue
        lands = u.lands(veh.v_min)
        best = None
        # (a fast reference flies a turning route badly: it overshoots the turns and comes back)
        for c in (veh.v_max, 0.6 * veh.v_max, 0.35 * veh.v_max):
            ws = fly(m, p, options[p][0], c, c * c / acc)
            if ws.arrival_index is None and cap > n:
                ws = fly(m, p, options[p][0], c, c * c / acc, steps=cap)
            if ws.arrival_index is None:
                continue
            a = ws.arrival_index + pr.planner.landing_steps
            if lands:  # and room to brake to a stop from the speed it arrives at
                speed = math.hypot(ws.vx[ws.arrival_index], ws.vy[ws.arrival_index])
                a += math.ceil(speed / (veh.f_max / veh.mass * m.dt) - 1e-9)
            best = a if best is None else min(best, a)
        if best is None:
            return None
        need = max(need, best)
        if m.arrival_kind(p) == "end" and slowest > 0:
            slow = fly(m, p, options[p][0], slowest, slowest * slowest / acc).arrival_index
            if slow is not None:
                early[p] = (slow, 2 * math.pi * _tightest_radius(m) / slowest / m.dt)
    out = max(n, need)
    stuck = [slow + 1 for slow, lap in early.values() if slow + 1 < out < slow + lap]
    if stuck:
        shorter = max(need, *stuck)
        if all(not slow + 1 < shorter < slow + lap for slow, lap in early.values()):
            out = shorter
    return out


def _slowest(m: Model) -> float:
    """The lowest cruise speed a reference flies at (a hair above what the MILP's minimum needs)."""
    veh = m.problem.vehicle
    return veh.v_min / math.cos(math.pi / veh.polygon_sides) * 1.05


def matched(m: Model, p: int, order: list[int], cruise: float, turn_radius: float = 0.0) -> Reference:
    """Like timed, at the cruise speed (found by bisection) that arrives just before the last step.

    A target met at the last step (min fuel) needs a reference that is there then: one flown at a
    fixed cruise arrives early and circles, or arrives late, and either way its binaries do not fit.
    """
    if m.arrival_kind(p) != "end":
        return timed(m, p, order, cruise, turn_radius)
    veh, n = m.problem.vehicle, m.n_steps
    lo, hi = _slowest(m), veh.v_max
    loops = _loiter(m, p, order, lo, hi, turn_radius)
    a = fly(m, p, order, lo, turn_radius, loops=loops).arrival_index
    if a is not None:  # in time at the slowest: that is the closest to the last step there is
        return timed(m, p, order, lo, turn_radius, loops=loops)
    best = cruise
    for _ in range(7):
        mid = 0.5 * (lo + hi)
        a = fly(m, p, order, mid, turn_radius, loops=loops).arrival_index
        if a is None:
            lo = mid  # too slow to arrive within the horizon
        else:
            best = mid
            if a >= n - 1:
                break
            hi = mid  # arrives early: slower
    return timed(m, p, order, best, turn_radius, loops=loops)


def _loiter(m: Model, p: int, order: list[int], slowest: float, fastest: float,
            turn_radius: float) -> tuple[int, list[Vec]]:
    """Circles to fly at the target when even the slowest flight gets there well before the last
    step: enough to use up the spare time if some flight still arrives in time with them (the
    cruise speed then takes up the rest), on a circle clear of the obstacles."""
    key = ("loiter", p, tuple(order), turn_radius, m.n_steps)
    if key in m.routes:
        return m.routes[key]
    n, dt = m.n_steps, m.dt
    out: tuple[int, list[Vec]] = (0, [])
    if slowest <= 0:  # no minimum speed: the reference stops at the target and waits
        m.routes[key] = out
        return out
    slow = fly(m, p, order, slowest, turn_radius).arrival_index
    path, _ = stops_route(m, p, order, turn_radius)
    if slow is not None and slow < n - 1 and len(path) > 1:
        a, b = np.asarray(path[-2], dtype=float), np.asarray(path[-1], dtype=float)
        polys, clearance, inside = _room(m)
        for radius in (2.0 * _tightest_radius(m), _tightest_radius(m)):
            lap = 2 * math.pi * radius / slowest / dt  # steps, at the slowest
            k_up = math.ceil((n - 1 - slow) / lap)
            # at the target, or where there is room, further back along the last leg
            circle = next((c for back in (0.0, 0.3, 0.6) if (c := loiter_circle(
                tuple(float(v) for v in b + back * (a - b)), b - a, radius, polys, clearance, inside))), [])
            if not circle:
                continue
            for k in (k_up, k_up - 1):
                # the flown route's arrival is not monotone in the cruise speed (a fast one can
                # overshoot a waypoint and come back), so a few speeds
                if k >= 1 and any(fly(m, p, order, f * fastest, turn_radius, loops=(k, circle)).arrival_index
                                  is not None for f in (0.3, 0.45, 0.6)):
                    out = (k, circle)
                    break
            if out[0]:
                break
    m.routes[key] = out
    return out


def timed(m: Model, p: int, order: list[int], cruise: float, turn_radius: float = 0.0,
           loops: tuple[int, list[Vec]] = (0, [])) -> Reference:
    """Reference positions at every step (flown through the vehicle model), visit steps, arrival."""
    n = m.n_steps
    ws = fly(m, p, order, cruise, turn_radius, loops=loops)
    ref = np.stack([ws.x, ws.y], axis=1)
    visit = {c: max(1, min(n, ws.hit_indices[i])) for i, c in enumerate(order)}
    arrival = ws.arrival_index if m.arrival_kind(p) == "arrival" else None
    if m.arrival_kind(p) == "arrival" and arrival is None:
        arrival = n
    return ref, visit, arrival


def uniform(m: Model, p: int, order: list[int], cruise: float, turn_radius: float = 0.0) -> Reference:
    """Reference spread evenly along the route (fuel: over the horizon; time: at `cruise`)."""
    pr, n, dt = m.problem, m.n_steps, m.dt
    pts, hits = stops_route(m, p, order, turn_radius)
    marks = [_length(pts[: i + 1]) for i in hits]
    total = max(_length(pts), 1e-6)
    kind = m.arrival_kind(p)
    if kind == "arrival" and pr.planner.cost != "fuel":
        t_end = total / cruise + cruise / (pr.vehicle.f_max / pr.vehicle.mass)
        k_end = min(n, max(1, math.ceil(t_end / dt)))
    elif kind == "arrival":
        k_end = n - max(2, pr.planner.landing_steps)
    else:
        k_end = n
    cum = np.concatenate([[0.0], np.cumsum([math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1)])])
    arr = np.array(pts)
    s = total * np.minimum(1.0, np.arange(n + 1) / k_end)
    ref = np.stack([np.interp(s, cum, arr[:, 0]), np.interp(s, cum, arr[:, 1])], axis=1)
    visit = {c: max(1, min(n, round(marks[i] / total * k_end))) for i, c in enumerate(order)}
    return ref, visit, (k_end if kind == "arrival" else None)


def cruise_speeds(m: Model) -> list[float]:
    """Slow enough to be cheap and to turn, fast enough to finish in the horizon."""
    veh = m.problem.vehicle
    lo = max(_slowest(m), 1.0)
    if m.problem.planner.cost == "fuel":
        return sorted({max(lo, f * veh.v_max) for f in (0.35, 0.5, 0.25)})
    return sorted({max(lo, f * veh.v_max) for f in (0.5, 0.3, 0.75)}, reverse=True)
