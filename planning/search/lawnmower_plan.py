"""The lawnmower of ch. 6: the heuristic tour (lawnmower_tour.py), checked by the MILP when it may pay.

Computation time counts against the search (thesis 6.8): under planner = "auto" the MILP gets at
most the flight time it could save (the tour's less the floor of floor.py) and at most AUTO_WAIT_S
in all, and stops when its bound says the rest is not worth the wait (anytime.py). Its visiting
order is then flown as the tour is, and the faster flight kept: the planning time is spent either
way. The result says which planner was used and why.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from planning.milp.track_reference import FlownTrack
from planning.plan import Plan, Sample, UavPath
from planning.problem import PlannerSettings, Problem, Uav, Waypoint
from planning.search import lawnmower
from planning.search.anytime import WorthWaiting
from planning.search.floor import makespan_floor
from planning.search.lawnmower_tour import fly_best, free_lanes, heuristic_tour, patch_lanes
from planning.search.routing import (
    SAMPLE_DT,
    Point,
    SearchPlanError,
    ends,
    flight_time,
)
from planning.search.separation import closest_approach
from planning.search.spec import SearchSpec
from planning.search.takeoff import search_launches
from planning.search.timing import Limits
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
        out.append(list(dict.fromkeys(wps[v.waypoint] for v in mine)))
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
    move) flies any order some 1-8 % faster than the tour's flyer does (thesis cases 3 and 1: its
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
    extra = patch_lanes(problem, spec, lanes, limits) if dropped else []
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
    heur, shares, how = heuristic_tour(problem, spec, lanes, limits, polish=skip == 1)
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
    budget = heur_flight - how["floor_s"]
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
