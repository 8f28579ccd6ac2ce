"""The lawnmower of ch. 6: heuristic tour of the waypoints, and the MILP when it pays.

Computation time counts against the search (thesis 6.8): the MILP is only worth running while it
can still save flight time, so under planner = "auto" it is given at most the time it could save
(heuristic flight time minus a lower bound on any flight time) and its plan is kept only if plan
time + flight time beats the heuristic's. The result says which planner was used and why.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from shapely.geometry import LineString
from shapely.geometry import Point as ShapelyPoint
from shapely.ops import unary_union

from planning.milp.track_reference import FlownTrack
from planning.plan import Plan, Sample, UavPath
from planning.problem import PlannerSettings, Problem, Uav, Waypoint
from planning.search import lawnmower, patch, tour, tour_search
from planning.search.anytime import WorthWaiting
from planning.search.coverage import footprint
from planning.search.crossing import meets_obstacle
from planning.search.floor import makespan_floor
from planning.search.routing import (
    SAMPLE_DT,
    Point,
    SearchPlanError,
    ends,
    flight_time,
    known_region,
    path_with_visits,
    route,
    transit,
    turn_region,
)
from planning.search.separation import closest_approach
from planning.search.spec import SearchSpec
from planning.search.takeoff import departure, search_launches
from planning.search.timing import Limits, Track, flyover_polyline, rounded_polyline, timed
from planning.site import ProblemError

Solver = Callable[..., Plan]


# What planner = "auto" spends in all, the tour's time included. Judged by the one timing model both
# fly, the MILP's orders beat the searched tour on none of the thesis cases, the polygon field or the
# robustness bench's auto seeds given 30-60 s (seed 48's flew 3 % sooner but saw too little): it is a
# check that the tour is as good as it looks, and the operator should not wait longer for it than
# for a plan (under 5 s with the checks that follow). Asked for by name, planner = "milp" runs to
# the time limit.
AUTO_WAIT_S = 4.5

# Visit binaries (waypoints x time steps x UAVs) beyond which `auto` does not try the MILP: robustness
# seed 72 (421 waypoints, 1255 steps) spent 43 s building and solving under a 5 s limit for no plan,
# while the thesis cases (12-15 waypoints, 40-60 steps) have a few hundred to a few thousand.
MILP_VISIT_LIMIT = 20000


def _turn_check(limits: Limits, lane_spacing: float) -> tuple[list[str], str | None]:
    """Notes on lane turns, and a reason if they cannot be flown above v_min."""
    radius = limits.v_max ** 2 / limits.accel  # R = m v^2 / f_max, the whole force turning
    if limits.turn_radius() <= lane_spacing / 2:
        return [], None
    v_turn = limits.speed_for_radius(lane_spacing / 2)
    note = (f"turn radius {radius:.0f} m at {limits.v_max:g} m/s exceeds lane spacing {lane_spacing:.0f} m "
            f"(a lane turn needs radius {lane_spacing / 2:.0f} m): lane turns are flown at {v_turn:.1f} m/s")
    if v_turn < limits.v_min:
        return [note], note + f", below the minimum airspeed {limits.v_min:g} m/s"
    return [note], None


def free_lanes(problem: Problem, lanes: list[list[Point]],
               limits: Limits) -> tuple[list[list[Point]], list[Point]]:
    """The lanes without the waypoints a UAV cannot fly over (inside a known obstacle grown by the
    routing margin), and those left out; a lane an obstacle cuts in two becomes two lanes."""
    blocked = patch.blocked_region(problem, limits)
    if blocked is None:
        return lanes, []
    kept: list[list[Point]] = []
    dropped: list[Point] = []
    for lane in lanes:
        run: list[Point] = []
        for p in lane:
            if blocked.contains(ShapelyPoint(p)):
                dropped.append(p)
                if run:
                    kept.append(run)
                run = []
            else:
                run.append(p)
        if run:
            kept.append(run)
    return kept, dropped


def _patch_lanes(problem: Problem, spec: SearchSpec, lanes: list[list[Point]],
                 limits: Limits) -> list[list[Point]]:
    """Runs of extra waypoints over what the lanes cut by obstacles leave unseen, chained
    nearest-first from the last lane's end (the lanes as flown in order, legs between them routed)."""
    flown: list[Point] = []
    for lane in lanes:
        start = flown[-1] if flown else lane[0]
        flown.extend(route(start, lane[0], problem, limits)[1:] if flown else [lane[0]])
        flown.extend(lane[1:])
    miss = patch.unseen([flown], problem, spec, limits)
    runs = patch.patch_stops(miss, problem, spec, limits)
    if not runs:
        return []
    return patch.chain(runs, flown[-1])


def _routed(stops: list[Point], problem: Problem, limits: Limits) -> list[Point]:
    """The stops joined by legs that go around known obstacles (corner points added)."""
    if not problem.known_obstacles:
        return stops
    out = [stops[0]]
    for a, b in zip(stops, stops[1:], strict=False):
        out.extend(route(a, b, problem, limits)[1:])
    return out


def _fly_shares(problem: Problem, shares: list[list[Point]], index: dict[Point, int],
                limits: Limits, corners: Callable[..., Track]) -> list[UavPath]:
    paths = []
    claimed: set[Point] = set()  # a lane shared by two UAVs: its joint waypoint counts for the first
    launches, _ = search_launches(problem)
    for u, (start, base), share in zip(problem.uavs, ends(problem), shares, strict=True):
        straight = 0.0
        if not share:
            trk = transit(start, base, problem, limits)
        else:
            climb, origin, straight = departure(launches.get(u.name), start, limits)
            # One polyline from start to base, so every corner (also where a transit meets the
            # lanes) gets its turn arc instead of a jump in heading; after the climb-out, if any,
            # whose end turns onto it.
            trk = corners(_routed([origin, *share, base], problem, limits), limits)
            if climb is not None:
                trk = climb + trk
        samples = timed(trk, limits, SAMPLE_DT, mass=problem.vehicle.mass, avoid=turn_region(problem),
                        straight_until_m=straight)
        mine = list(dict.fromkeys(p for p in share if p not in claimed))  # a joint waypoint once
        claimed.update(mine)
        # Samples are SAMPLE_DT apart, so a passed waypoint is up to half a step from the nearest.
        reach = problem.planner.waypoint_tolerance + limits.v_max * SAMPLE_DT / 2
        paths.append(path_with_visits(u.name, samples, mine, [index[p] for p in mine], reach))
    return paths


def _seen_fraction(paths: Sequence[UavPath], spec: SearchSpec) -> float:
    seen = unary_union([footprint([(s.x, s.y) for s in p.samples], spec.camera_range, quad_segs=8)
                        for p in paths if p.samples])
    return float(seen.intersection(spec.area).area / spec.area.area)


def _clear_of_obstacles(paths: Sequence[UavPath], problem: Problem) -> bool:
    shapes = [o.shape for o in problem.obstacles]
    return not any(meets_obstacle([(s.x, s.y) for s in p.samples], shapes) for p in paths)


# Waypoints per UAV up to which fewer UAVs are tried too. The split's straight-line lengths do not
# tell: over the case-3 area (8 waypoints, three bases) two UAVs' longest route is 1.39x the three's
# and still flies sooner, 68 s against 73 s. At 10 per UAV (robustness seed 0, the 1.5 N vehicle)
# the extra candidates tripled the tour's time, to 1.25 s, and none of them won.
CREW_WAYPOINTS = 4


# Waypoints up to which each UAV alone is a candidate too when smaller crews are not: the sharing
# note needs the best single UAV's time to say what several saved (polygon field, 17 waypoints and
# three UAVs: 8 more flights of 0.01 s each).
SOLO_WAYPOINTS = 60


def _crews(n: int) -> list[tuple[int, ...]]:
    """The sets of UAVs (indices) the tour shares the work between: all of them, then every set of
    one fewer (and, for up to three UAVs, every smaller set too)."""
    sizes = range(n, 0, -1) if n <= 3 else (n, n - 1)
    return [c for k in sizes for c in itertools.combinations(range(n), k)]


def _heuristic_tour(problem: Problem, spec: SearchSpec, lanes: list[list[Point]],
                    limits: Limits,
                    polish: bool = True) -> tuple[list[UavPath], list[list[Point]], dict[str, Any]]:
    """The fastest of a few tours that sees at least `spec.coverage_goal` of the area (else the
    one that sees most), and how it was chosen.

    Candidates: shares cut only between lanes, or anywhere (a UAV starting mid-lane first flies
    to the previous UAV's last waypoint so the lane stays whole); with a free order also both
    shortened by 2-opt (not for a skip order: 2-opt would join the columns it keeps apart); each
    flown fly-over (through every waypoint, then turning) and fly-by
    (corners cut by the turn arc). Waypoints 2*r_cam*gamma apart only guarantee coverage when
    flown lane by lane (for gamma > 0.71 a grid cell's centre is beyond r_cam of all four
    corners), so every candidate must prove itself with the seen fraction."""
    uav_ends = ends(problem)
    wps = [p for lane in lanes for p in lane]
    index = {p: i for i, p in enumerate(wps)}
    # The split balances straight-line lengths, not flight times: on a small area a third UAV's
    # share can cost more in transit and a staggered take-off than it saves (thesis case-3 area,
    # three bases: 73 s against two UAVs' 66 s). So fewer UAVs are candidates too, the rest idle.
    # Flying a candidate is most of the tour's time (0.6 s each on 500 waypoints), and a smaller
    # crew only pays where transit and take-off weigh as much as the lanes: a few waypoints per UAV.
    everyone = tuple(range(len(uav_ends)))
    crews = _crews(len(uav_ends)) if len(wps) <= CREW_WAYPOINTS * len(uav_ends) else [everyone]
    if len(uav_ends) > 1 and len(wps) <= SOLO_WAYPOINTS and len(crews) == 1:
        crews += [(k,) for k in everyone]  # each alone too, so the notes can say what sharing saved
    free = spec.order == "free" and polish  # 2-opt would join columns a skip order keeps apart
    orders = _split_orders(lanes, uav_ends, crews, free)
    if free:
        orders += _searched_orders(orders, lanes, uav_ends, crews,
                                   lawnmower.spacing(spec.camera_range, spec.gamma))
    paths, order, chosen = fly_best(problem, spec, orders, index, limits)
    return paths, order, {**chosen, "candidates": 2 * len(orders)}


def _split_orders(lanes: list[list[Point]], uav_ends: Sequence[tuple[Point, Point]],
                  crews: Sequence[tuple[int, ...]], polish: bool) -> list[list[list[Point]]]:
    """Per crew, the lanes' list cut into one run per UAV between lanes, or anywhere (a UAV starting
    mid-lane first flies to the previous UAV's last waypoint so the lane stays whole), and with
    `polish` each of those shortened by 2-opt."""
    wps = [p for lane in lanes for p in lane]
    lane_starts = set(itertools.accumulate([0] + [len(run) for run in lanes]))
    orders = []
    for crew in crews:
        for cuts in (sorted(lane_starts), None):
            ranges = tour.split(wps, [uav_ends[p] for p in crew], cuts, lanes_from=lane_starts)
            shares: list[list[Point]] = [[] for _ in uav_ends]
            for p, (a, b) in zip(crew, ranges, strict=True):
                share = list(wps[a:b])
                if share and a not in lane_starts:
                    share.insert(0, wps[a - 1])  # finish the lane the previous UAV left
                shares[p] = share
            orders.append(shares)
            if polish:
                orders.append([tour.two_opt(s, sh, b) if len(sh) > 2 else sh
                               for (s, b), sh in zip(uav_ends, shares, strict=True)])
    return orders


# Starting orders the local search improves, and searched orders flown beside the split's: each
# search costs up to tour_search.MOVE_BUDGET moves and each flight 0.6 s on 500 waypoints.
SEARCH_STARTS = 3
SEARCHED_FLIGHTS = 3


def _makespan(order: Sequence[Sequence[Point]],
              uav_ends: Sequence[tuple[Point, Point]]) -> tuple[float, float]:
    lengths = [tour_search.route_length(a, sh, b) for (a, b), sh in zip(uav_ends, order, strict=True)]
    return max(lengths), sum(lengths)


def _searched_orders(orders: list[list[list[Point]]], lanes: list[list[Point]],
                     uav_ends: Sequence[tuple[Point, Point]], crews: Sequence[tuple[int, ...]],
                     step: float) -> list[list[list[Point]]]:
    """Orders the split does not reach: the waypoints swept in rows instead of columns
    (lawnmower.rows), and the straight-line-best few of all after moving stops between and within
    UAVs (tour_search). The best few of these by straight-line makespan, none already in `orders`.
    Weighing corners by what the flyer loses in them ranked no better: over the robustness bench's
    80 fields it saved 0.1 % of flight time and cost up to 12 s of planning."""
    rows = _split_orders(lawnmower.rows(lanes, step), uav_ends, crews, True)
    starts = _distinct(sorted(orders + rows, key=lambda o: _makespan(o, uav_ends)))[:SEARCH_STARTS]
    searched = [tour_search.improve(o, uav_ends) for o in starts]
    fresh = [o for o in _distinct(rows + searched) if o not in orders]
    return sorted(fresh, key=lambda o: _makespan(o, uav_ends))[:SEARCHED_FLIGHTS]


def _distinct(orders: Sequence[list[list[Point]]]) -> list[list[list[Point]]]:
    out: list[list[list[Point]]] = []
    for o in orders:
        if o not in out:
            out.append(o)
    return out


def fly_best(problem: Problem, spec: SearchSpec, orders: Sequence[list[list[Point]]], index: dict[Point, int],
             limits: Limits) -> tuple[list[UavPath], list[list[Point]], dict[str, Any]]:
    """Each order (the stops each UAV visits) flown fly-over and fly-by by the one timing model all
    lawnmower plans share; the fastest that is clear of known obstacles and sees at least
    `spec.coverage_goal` of the area (else the one that sees most), and how it was chosen."""
    styles = {"fly-over": functools.partial(flyover_polyline, avoid=known_region(problem)),
              "fly-by": rounded_polyline}
    flown, labels, used = [], [], []
    for order in orders:
        for name, corners in styles.items():
            flown.append(_fly_shares(problem, order, index, limits, corners))
            labels.append(name)
            used.append(order)
    # Fly-by arcs can cut into an obstacle next to a routed corner: such candidates go last.
    safe = [k for k in range(len(flown)) if _clear_of_obstacles(flown[k], problem)] or list(range(len(flown)))
    seen = {k: _seen_fraction(flown[k], spec) for k in safe}
    good = [k for k in safe if seen[k] >= spec.coverage_goal] or [max(safe, key=lambda k: seen[k])]
    best = min(good, key=lambda k: flight_time(flown[k]))
    by_crew: dict[str, float] = {}  # fastest candidate per number of UAVs with a share (JSON keys)
    for k in good:
        crew = str(sum(1 for sh in used[k] if sh))
        by_crew[crew] = min(by_crew.get(crew, math.inf), flight_time(flown[k]))
    # A UAV given no share sits on its base: one sample, no line.
    track = unary_union([LineString([(s.x, s.y) for s in u.samples]) if len(u.samples) > 1
                         else ShapelyPoint(u.samples[0].x, u.samples[0].y) for u in flown[best]])
    miss = max(track.distance(ShapelyPoint(p)) for p in index)
    return flown[best], used[best], {"corners": labels[best], "waypoint_miss_max_m": miss,
                                     "waypoints_visited": sum(len(u.visits) for u in flown[best]),
                                     "flight_by_crew_s": by_crew, "seen_fraction": seen[best]}


def milp_orders(plan: Plan, problem: Problem, wps: Sequence[Point]) -> list[list[Point]]:
    """The stops each UAV of `problem` visits in the MILP's plan, in the order it visits them; a
    waypoint two UAVs pass counts for the first to reach it."""
    by_name = {u.name: u for u in plan.uavs}
    first: dict[int, tuple[float, str]] = {}
    for u in plan.uavs:
        for v in u.visits:
            t = u.samples[v.index].t
            if v.waypoint not in first or t < first[v.waypoint][0]:
                first[v.waypoint] = (t, u.name)
    out = []
    for u in problem.uavs:
        path = by_name.get(u.name)
        mine = [] if path is None else sorted(
            (v for v in path.visits if first[v.waypoint][1] == u.name), key=lambda v: v.index)
        stops: list[Point] = []
        for v in mine:
            if wps[v.waypoint] not in stops:
                stops.append(wps[v.waypoint])
        out.append(stops)
    return out


def sharing_note(paths: Sequence[UavPath], heuristic: dict[str, Any]) -> str | None:
    """How much sooner several UAVs finish than one alone would (by the tour), and what the area
    allows: no plan ends before the floor of `floor.makespan_floor`."""
    one = heuristic.get("flight_by_crew_s", {}).get("1")
    if len(paths) < 2 or not one:
        return None
    flight, floor = flight_time(paths), heuristic["floor_s"]
    idle = [p.name for p in paths if not p.visits]
    note = (f"{len(paths)} UAVs finish {100 * (1 - flight / one):.0f} % sooner than the best one alone "
            f"would by the tour ({flight:.0f} s against {one:.0f} s); no plan can finish in under "
            f"{floor:.0f} s (in straight lines at top speed, the farthest waypoint's out-and-back, or the "
            f"route of the two waypoints one UAV must share among any {len(paths) + 1}), so this area and "
            f"these bases allow at most {100 * (1 - floor / one):.0f} %")
    if idle:
        verb = "stays on its base" if len(idle) == 1 else "stay on their bases"
        note += f"; {', '.join(idle)} {verb}: a share of the work would have finished later"
    return note


def _lower_bound(problem: Problem, wps: Sequence[Point], limits: Limits) -> float:
    """No plan can finish sooner (floor.py: out-and-backs, and pairs one UAV must share)."""
    return makespan_floor(ends(problem), wps, limits.v_max)


def _milp_problem(problem: Problem, spec: SearchSpec, uavs: Sequence[Uav], wps: Sequence[Point],
                  horizon: float) -> Problem:
    uavs = tuple(Uav(name=u.name, start=u.start, base=u.target or (u.start[0], u.start[1])) for u in uavs)
    planner: PlannerSettings = replace(problem.planner, cost="time", order=spec.order, horizon=horizon)
    # The tour may pass a waypoint as far off as the camera allows (fly-by, certified by coverage);
    # the MILP held to the planner's few metres solved another, slower problem (thesis 6.10.1: its
    # proven 120 s against the tour's 118 s).
    tol = max(problem.planner.waypoint_tolerance, lawnmower.visit_tolerance(spec.camera_range, spec.gamma))
    return replace(problem, uavs=uavs, waypoints=tuple(Waypoint(at=p, tolerance=tol) for p in wps),
                   planner=planner)


def horizon_for(problem: Problem, routes: Sequence[Sequence[Point]], limits: Limits,
                heuristic_flight: float) -> float:
    """Horizon T of 6.25, T = Γ s_path / v_max, with s_path the longest UAV route (start, its
    waypoints, base) of the heuristic tour, and with Γ also over the heuristic's own flight time,
    which already pays for take-off, landing and slowing down in the lane turns (the MILP must
    in addition put a sample on each waypoint, so it needs the margin)."""
    s_path = max(lawnmower.path_length(r) for r in routes)
    return problem.planner.horizon_factor * max(s_path / limits.v_max, heuristic_flight)


def _merge(plans: Sequence[Plan], ids: Sequence[Sequence[int]]) -> Plan:
    """One plan from per-UAV MILPs; waypoint indices mapped back to the full list."""
    order = ("optimal", "feasible", "no_solution", "infeasible")
    worst = max((p.status for p in plans), key=lambda st: order.index(st) if st in order else len(order))
    uavs = []
    for p, share in zip(plans, ids, strict=True):
        for u in p.uavs:
            uavs.append(replace(u, visits=tuple(replace(v, waypoint=share[v.waypoint]) for v in u.visits)))
    ok = all(p.objective is not None for p in plans)
    reasons = [p.extra.get("infeasible_reason") for p in plans if p.extra.get("infeasible_reason")]
    return replace(plans[0], status=worst, uavs=tuple(uavs),
                   objective=max(p.objective for p in plans) if ok else None,
                   bound=None, mip_gap=max((p.mip_gap or 0.0) for p in plans) if ok else None,
                   solve_time_s=sum(p.solve_time_s for p in plans),
                   extra={**plans[0].extra, "infeasible_reason": reasons[0] if reasons else None,
                          "per_uav": [p.extra for p in plans]})


def _orders(wps: Sequence[Point], shares: Sequence[Sequence[Point]]) -> list[list[int]]:
    """The heuristic's tour as waypoint indices per UAV, the MILP's first warm start: a lane the
    previous UAV left unfinished lists its joint waypoint in both shares, it counts for the first."""
    index = {p: i for i, p in enumerate(wps)}
    seen: set[int] = set()
    out = []
    for share in shares:
        mine = list(dict.fromkeys(index[p] for p in share if index[p] not in seen))
        seen.update(mine)
        out.append(mine)
    return out


def _flown(path: UavPath, share: Sequence[int], wps: Sequence[Point]) -> FlownTrack:
    """A heuristic path as the MILP warm start's reference, visiting the waypoints `share` (their
    indices in the MILP's list, whose points are `wps`, in the tour's order) where it passes nearest,
    each after the one before: a fly-by tour can pass a waypoint tens of metres off, seeing round it,
    where the MILP must come within its tolerance, and its nearest sample overall may lie on a
    neighbouring lane flown much earlier or later."""
    t = np.array([s.t for s in path.samples])
    xy = np.array([(s.x, s.y) for s in path.samples]).reshape(-1, 2)
    visits: dict[int, float] = {}
    k = 0
    for c in share:
        d = np.hypot(*(xy[k:] - np.asarray(wps[c])).T)
        k += int(np.argmin(d)) if len(d) else 0
        visits[c] = float(t[min(k, len(t) - 1)])
    arrival = path.samples[path.arrival_index].t if path.arrival_index is not None else None
    return FlownTrack(t=t, xy=xy, visits=visits, arrival_s=arrival)


def _solve_milp(problem: Problem, spec: SearchSpec, wps: list[Point], heur: Sequence[UavPath],
                shares: list[list[Point]],
                limits: Limits, solver: Solver, limit: float,
                progress: Callable[..., Any] | None, anytime: bool) -> tuple[Plan, float, list[WorthWaiting]]:
    """The centralised MILP of ch. 6 over all UAVs; with a fixed order and several UAVs (6.10.5)
    each UAV gets its contiguous part of the list (as the heuristic split it) and its own MILP.
    `anytime`: each MILP stops when its bound shows the rest is not worth the wait (anytime.py)."""
    uav_ends = ends(problem)
    routes = [[s, *sh, b] for (s, b), sh in zip(uav_ends, shares, strict=True)]
    horizon = horizon_for(problem, routes, limits, flight_time(heur))
    rules: list[WorthWaiting] = []
    if spec.order == "fixed" and len(problem.uavs) > 1:
        index = {p: i for i, p in enumerate(wps)}
        plans, ids = [], []
        for u, share in zip(problem.uavs, shares, strict=True):
            if not share:
                continue
            t_each = limit * len(share) / len(wps)
            own = next(h for h in heur if h.name == u.name)
            rule = WorthWaiting(flight_time(heur))  # the makespan: the merged plan is all-MILP
            rules.append(rule)
            plans.append(solver(_milp_problem(problem, spec, [u], share, horizon), time_limit=t_each,
                                progress=progress, tracks=[_flown(own, range(len(share)), share)],
                                **(rule.solve_options() if anytime else {})))
            ids.append([index[p] for p in share])
        merged = _merge(plans, ids)
        named = {u.name for u in merged.uavs}
        idle = tuple(UavPath(name=u.name, arrival_index=0,
                             samples=(Sample(t=0.0, x=u.start[0], y=u.start[1], vx=0.0, vy=0.0),))
                     for u in problem.uavs if u.name not in named)
        return replace(merged, uavs=merged.uavs + idle), horizon, rules  # idle: no share, stays on its base
    orders = _orders(wps, shares)
    tracks = [_flown(h, o, wps) for h, o in zip(heur, orders, strict=True)]
    rules.append(WorthWaiting(flight_time(heur)))
    stop = rules[0].solve_options() if anytime else {}
    plan = solver(_milp_problem(problem, spec, problem.uavs, wps, horizon), time_limit=limit,
                  progress=progress, orders=orders, tracks=tracks, **stop)
    left = limit - plan.solve_time_s
    if plan.status == "infeasible" and left > 1.0:  # proven too short: one longer try (6.26's margin)
        horizon *= problem.planner.horizon_factor
        plan = solver(_milp_problem(problem, spec, problem.uavs, wps, horizon), time_limit=left,
                      progress=progress, orders=orders, tracks=tracks, **stop)
    return plan, horizon, rules


def _milp_or_tour(problem: Problem, spec: SearchSpec, plan: Plan, wps: Sequence[Point],
                  heur: Sequence[UavPath], how: dict[str, Any], limits: Limits, info: dict[str, Any],
                  stops: Sequence[str]) -> tuple[list[UavPath], Plan | None] | None:
    """The MILP's plan against the tour, both flown by one timing model: the MILP's own model (a
    speed polygon around v_max, visits at 3-s samples within the camera's tolerance, arrival on the
    move) flies any order some 1-8 % faster than the tour's flyer does (thesis cases 1 and 3: its
    108 and 114 s orders are the tour's own, 116.8 and 115.0 s flown). So what the MILP offers is
    its visiting order and sharing: they are flown as the tour is, and kept if that flies sooner.
    Asked for by name (planner = "milp"), its own trajectory is the plan. None: keep the tour."""
    model_flight = flight_time(plan.uavs)
    index = {p: i for i, p in enumerate(wps)}
    flown, _, flown_how = fly_best(problem, spec, [milp_orders(plan, problem, wps)], index, limits)
    milp_flight = flight_time(flown)
    info["milp"].update(model_flight_s=model_flight, flight_time_s=milp_flight, mip_gap=plan.mip_gap,
                        coverage=flown_how["seen_fraction"], corners=flown_how["corners"])
    heur_flight, heur_seen = flight_time(heur), how["seen_fraction"]
    if spec.planner == "milp":
        gap = closest_approach(plan.uavs)
        if gap < problem.planner.separation:
            info["notes"].append(f"MILP plan discarded: UAVs come within {gap:.0f} m "
                                 f"(separation {problem.planner.separation:g} m)")
            return None
        info["notes"].append(f"the MILP's trajectory flies {model_flight:.0f} s by its own model; its "
                             f"visiting order flown as the tour is flies {milp_flight:.0f} s, the tour "
                             f"{heur_flight:.0f} s")
        return list(plan.uavs), plan
    if flown_how["seen_fraction"] < min(spec.coverage_goal, heur_seen):
        info["notes"].append(f"MILP plan ({milp_flight:.0f} s) discarded: flown as the tour is, its camera "
                             f"sees {100 * flown_how['seen_fraction']:.2f} % of the area, the tour "
                             f"{100 * heur_seen:.2f} %")
        return None
    if milp_flight < heur_flight - SAMPLE_DT / 2:  # the flights' resolution: one sample
        # The planning time is spent either way: the faster flight is the better plan now.
        info["notes"].append(f"the MILP's visiting order, flown as the tour is, flies {milp_flight:.0f} s "
                             f"against the tour's {heur_flight:.0f} s ({model_flight:.0f} s by the MILP's "
                             "own model)")
        return flown, None
    why = f" (it stopped: {stops[0]})" if stops else ""
    info["notes"].append(
        f"heuristic tour kept: the MILP's best visiting order, flown as the tour is, flies "
        f"{milp_flight:.0f} s, not less than the tour's {heur_flight:.0f} s ({model_flight:.0f} s by the "
        f"MILP's own model){why}")
    return None


def plan_lawnmower(problem: Problem, spec: SearchSpec, limits: Limits, solver: Solver | None,
               clock: Callable[[], float], progress: Callable[..., Any] | None,
               time_limit: float | None) -> tuple[list[UavPath], dict[str, Any], Plan | None]:
    t0 = clock()
    grid = lawnmower.lanes(spec.area, spec.camera_range, spec.gamma)
    step = lawnmower.spacing(spec.camera_range, spec.gamma)
    notes, reason = _turn_check(limits, step)
    skip = 1
    if reason:
        # The neighbouring column is too close to turn into above v_min: fly every skip-th column
        # in passes (no lane then needs a turn tighter than the v_min radius, with 10 % to spare).
        skip = math.ceil(2.2 * limits.turn_radius(limits.v_min) / step)
        columns = len({round(lane[0][0], 6) for lane in grid})
        if limits.v_min <= 0 or skip >= columns:
            raise SearchPlanError(reason)
        grid = lawnmower.skip_order(grid, skip)
        notes = [reason + f"; so the lanes are flown in {skip} passes, each taking every {skip}th "
                 f"column ({skip * step:.0f} m apart)"]
    lanes, dropped = free_lanes(problem, grid, limits)
    extra = _patch_lanes(problem, spec, lanes, limits) if dropped else []
    lanes = lanes + extra
    wps = [p for lane in lanes for p in lane]
    if not wps:
        raise SearchPlanError("every search waypoint lies inside a known obstacle")
    if dropped:
        notes.append(f"{len(dropped)} search waypoint(s) inside known obstacles left out; the tour goes "
                     "around the obstacles and the coverage figure shows what the camera still saw")
    if extra:
        notes.append(f"{sum(map(len, extra))} search waypoint(s) added around the obstacles to see what "
                     "the cut lanes leave unseen")
    heur, shares, how = _heuristic_tour(problem, spec, lanes, limits, polish=skip == 1)
    heur_time = clock() - t0
    heur_flight = flight_time(heur)
    how["floor_s"] = _lower_bound(problem, wps, limits)
    info: dict[str, Any] = {"notes": notes, "search_waypoints": [list(p) for p in wps],
                            "search_waypoints_dropped": [list(p) for p in dropped],
                            "heuristic": {"plan_time_s": heur_time, "flight_time_s": heur_flight, **how}}
    want_milp = spec.planner == "milp" or (spec.planner == "auto" and solver is not None)
    if not want_milp:
        return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
    if solver is None:
        raise SearchPlanError("planner = 'milp' was asked for but the MILP solver is not available")
    if search_launches(problem)[0]:
        info["notes"].append("MILP skipped: it does not plan a search's take-off yet; the tour flies "
                             "the climb-out from the ground")
        return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
    budget = heur_flight - _lower_bound(problem, wps, limits)
    limit = time_limit if time_limit is not None else problem.planner.time_limit
    if spec.planner == "auto":
        limit = min(limit, budget)
        if limit < 1.0:
            info["notes"].append(f"MILP skipped: it could save at most {max(budget, 0):.1f} s of flight")
            return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
        if AUTO_WAIT_S - heur_time < 1.0:
            info["notes"].append(f"MILP skipped: the tour took {heur_time:.1f} s of the {AUTO_WAIT_S:g} s "
                                 "planner = 'auto' waits in all")
            return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
        limit = min(limit, AUTO_WAIT_S - heur_time)
        steps = problem.planner.horizon_factor * heur_flight / problem.planner.dt
        visits = len(wps) * steps * len(problem.uavs)
        if visits > MILP_VISIT_LIMIT:
            info["notes"].append(
                f"MILP skipped: {len(wps)} waypoints x {steps:.0f} steps x {len(problem.uavs)} UAV(s) are "
                f"{visits:.0f} visit binaries, beyond the {MILP_VISIT_LIMIT} that build and solve in seconds")
            return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
    t1 = clock()
    try:
        plan, horizon, rules = _solve_milp(problem, spec, wps, heur, shares, limits, solver, limit,
                                           progress, anytime=spec.planner == "auto")
    except ProblemError as exc:
        # The search chose the MILP's horizon (6.25), not the user: say what is too large for it.
        why = (f"the lawnmower MILP cannot be built for this search ({exc}); the horizon is sized from "
               f"the tour's {heur_flight:.0f} s of flight")
        if spec.planner == "milp":
            raise SearchPlanError(why + ": plan it with planner = 'heuristic' or 'auto', or raise "
                                  "[planner] dt") from exc
        info["notes"].append(f"MILP skipped: {why}")
        return heur, {**info, "planner_used": "heuristic", "plan_time_s": clock() - t0}, None
    milp_time = clock() - t1
    info["milp"] = {"status": plan.status, "plan_time_s": milp_time, "horizon_s": horizon,
                    "time_limit_s": limit,
                    "progress": [[r.elapsed_s, r.incumbent, r.bound] for rule in rules for r in rule.history]}
    stops = [p.get("stopped") for p in plan.extra.get("per_uav", [plan.extra]) if p.get("stopped")]
    if stops:
        info["milp"]["stopped"] = stops[0]
    if plan.status.usable and plan.uavs:
        chosen = _milp_or_tour(problem, spec, plan, wps, heur, how, limits, info, stops)
        if chosen is not None:
            paths, milp_plan = chosen
            if stops:
                info["notes"].append(f"MILP stopped after {milp_time:.1f} s: {stops[0]}")
            return paths, {**info, "planner_used": "milp", "plan_time_s": heur_time + milp_time}, milp_plan
    else:
        if spec.planner == "milp":
            why = plan.extra.get("infeasible_reason") or plan.status
            hint = f"; {notes[0]}" if notes else ""
            raise SearchPlanError(f"the lawnmower MILP found no plan ({why}){hint}")
        why = plan.extra.get("infeasible_reason")
        if stops:
            info["notes"].append(f"heuristic tour kept: the MILP stopped after {milp_time:.1f} s without a "
                                 f"faster plan: {stops[0]}")
        else:
            info["notes"].append(f"MILP gave no plan within {limit:.1f} s ({plan.status}"
                                 + (f": {why}" if why else "") + "); heuristic tour used")
    return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time + milp_time}, None
