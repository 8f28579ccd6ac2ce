"""Search missions end to end: [search] spec + Problem -> Plan with a coverage certificate.

Computation time counts against the search (thesis 6.8): for the lawnmower the MILP of ch. 6 is
only worth running while it can still save flight time, so under planner = "auto" it is given at
most the time it could save (heuristic flight time minus a lower bound on any flight time) and
its plan is kept only if plan time + flight time beats the heuristic's. Plan.extra says which.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from shapely.geometry import LineString
from shapely.ops import unary_union

from planning.plan import Plan, PlannedObstacle, Sample, UavPath, Visit
from planning.problem import PlannerSettings, Problem, Uav, Waypoint
from planning.safety import check_plan
from planning.search import iamsar, lawnmower, spiral, tour
from planning.search.coverage import certify
from planning.search.flight import Limits, Track, line, rounded_polyline, timed
from planning.search.spec import SearchSpec

Point = tuple[float, float]
SAMPLE_DT = 1.0  # s between samples of heuristic and pattern plans
Solver = Callable[..., Plan]


class SearchPlanError(ValueError):
    """The search cannot be flown; the message says which limit makes it so."""


def limits_of(problem: Problem) -> Limits:
    v = problem.vehicle
    return Limits(v_max=v.v_max, v_min=v.v_min, accel=v.f_max / v.mass)


def _ends(problem: Problem) -> list[tuple[Point, Point]]:
    out = []
    for u in problem.uavs:
        start = (u.start[0], u.start[1])
        out.append((start, u.target or start))
    return out


def _route(a: Point, b: Point, problem: Problem, limits: Limits) -> list[Point]:
    """Corner points from a to b: line of sight, or the shortest way around known obstacles."""
    polys = [o.polygon for o in problem.known_obstacles]
    if not polys or math.dist(a, b) < 1e-6:
        return [a, b]
    from planning.visibility import shortest_path

    return shortest_path(a, b, polys, margin=max(limits.turn_radius() * 0.1, 10.0))


def _transit(a: Point, b: Point, problem: Problem, limits: Limits) -> Track:
    return rounded_polyline(_route(a, b, problem, limits), limits)


def _path(name: str, samples: list[Sample], visit_points: Sequence[Point],
          waypoint_ids: Sequence[int]) -> UavPath:
    xy = np.array([(s.x, s.y) for s in samples])
    visits = []
    for wid, p in zip(waypoint_ids, visit_points, strict=True):
        k = int(np.argmin(np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])))
        visits.append(Visit(waypoint=wid, index=k))
    visits.sort(key=lambda v: v.index)
    return UavPath(name=name, samples=tuple(samples), visits=tuple(visits), arrival_index=len(samples) - 1)


def _turn_check(spec: SearchSpec, limits: Limits, lane_spacing: float) -> tuple[list[str], str | None]:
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


def _fly_shares(problem: Problem, shares: list[list[Point]], index: dict[Point, int],
                limits: Limits) -> list[UavPath]:
    paths = []
    claimed: set[Point] = set()  # a lane shared by two UAVs: its joint waypoint counts for the first
    for u, (start, base), share in zip(problem.uavs, _ends(problem), shares, strict=True):
        if not share:
            trk = _transit(start, base, problem, limits)
        elif problem.known_obstacles:
            trk = (_transit(start, share[0], problem, limits) + rounded_polyline(share, limits)
                   + _transit(share[-1], base, problem, limits))
        else:
            trk = rounded_polyline([start, *share, base], limits)
        samples = timed(trk, limits, SAMPLE_DT, mass=problem.vehicle.mass)
        mine = [p for p in share if p not in claimed]
        claimed.update(mine)
        paths.append(_path(u.name, samples, mine, [index[p] for p in mine]))
    return paths


def _seen_fraction(paths: Sequence[UavPath], spec: SearchSpec) -> float:
    lines = [LineString([(s.x, s.y) for s in p.samples]) for p in paths if len(p.samples) > 1]
    seen = unary_union([ln.buffer(spec.camera_range, quad_segs=8) for ln in lines])
    return float(seen.intersection(spec.area).area / spec.area.area)


def _heuristic_lawnmower(problem: Problem, spec: SearchSpec, wps: list[Point],
                         limits: Limits) -> list[UavPath]:
    """The fastest of a few tours that see (within 0.1 %) as much as the best of them.

    Candidates: shares cut only between lanes; shares cut anywhere, where a UAV starting
    mid-lane first flies to the previous UAV's last waypoint so the lane stays whole; and, with a
    free order, both shortened by 2-opt. Waypoints 2*r_cam*gamma apart only guarantee coverage
    when flown lane by lane (for gamma > 0.71 a grid cell's centre is beyond r_cam of all four
    corners), so a reordered tour must prove itself with the seen fraction."""
    ends = _ends(problem)
    index = {p: i for i, p in enumerate(wps)}
    lane_starts = set(itertools.accumulate([0] + [len(run) for run in
                                                  lawnmower.lanes(spec.area, spec.camera_range, spec.gamma)]))
    candidates = []
    for cuts in (sorted(lane_starts), None):
        ranges = tour.split(wps, ends, cuts, lanes_from=lane_starts)
        shares = []
        for a, b in ranges:
            share = list(wps[a:b])
            if share and a not in lane_starts:
                share.insert(0, wps[a - 1])  # finish the lane the previous UAV left
            shares.append(share)
        candidates.append(shares)
        if spec.order == "free":
            candidates.append([tour.two_opt(s, sh, b) if len(sh) > 2 else sh
                               for (s, b), sh in zip(ends, shares, strict=True)])
    flown = [_fly_shares(problem, c, index, limits) for c in candidates]
    seen = [_seen_fraction(f, spec) for f in flown]
    good = [k for k in range(len(flown)) if seen[k] >= max(seen) - 1e-3]
    return flown[min(good, key=lambda k: _flight_time(flown[k]))]


def _airborne(path: UavPath) -> tuple[float, float]:
    """Times between leaving the start and landing (a UAV at rest at either end is on the ground)."""
    moving = [s.t for s in path.samples if math.hypot(s.vx, s.vy) > 1e-6]
    if not moving:
        return (math.inf, -math.inf)
    return moving[0] - SAMPLE_DT, moving[-1] + SAMPLE_DT


def closest_approach(paths: Sequence[UavPath]) -> float:
    """Smallest distance between any two UAVs at equal times while both are airborne."""
    best = math.inf
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            a, b = paths[i].samples, paths[j].samples
            (a0, a1), (b0, b1) = _airborne(paths[i]), _airborne(paths[j])
            lo, hi = max(a0, b0), min(a1, b1)
            if hi <= lo:
                continue
            t = np.arange(lo, hi, 0.25)
            pa = [np.interp(t, [s.t for s in a], [getattr(s, k) for s in a]) for k in ("x", "y")]
            pb = [np.interp(t, [s.t for s in b], [getattr(s, k) for s in b]) for k in ("x", "y")]
            best = min(best, float(np.min(np.hypot(pa[0] - pb[0], pa[1] - pb[1]))))
    return best


def _delayed(path: UavPath, delay: float) -> UavPath:
    first = path.samples[0]
    held = [replace(first, t=first.t + k) for k in np.arange(0.0, delay, SAMPLE_DT)]
    moved = [replace(s, t=s.t + delay) for s in path.samples]
    shift = len(held)
    return replace(path, samples=tuple(held + moved),
                   visits=tuple(replace(v, index=v.index + shift) for v in path.visits),
                   arrival_index=None if path.arrival_index is None else path.arrival_index + shift)


def separate(paths: list[UavPath], separation: float) -> tuple[list[UavPath], list[str]]:
    """Hold later UAVs on the ground until no two come closer than `separation` (shared bases)."""
    notes = []
    for i in range(1, len(paths)):
        delay = 0.0
        while closest_approach(paths[: i + 1]) < separation and delay < 600.0:
            delay += 5.0
            paths[i] = _delayed(paths[i], 5.0)
        if delay:
            notes.append(f"{paths[i].name} takes off {delay:.0f} s later to keep {separation:g} m separation")
    return paths, notes


def _flight_time(paths: Sequence[UavPath]) -> float:
    """Until the last UAV is home (its arrival sample; MILP paths idle at the base after it)."""
    out = 0.0
    for p in paths:
        if p.samples:
            k = p.arrival_index if p.arrival_index is not None else len(p.samples) - 1
            out = max(out, p.samples[k].t - p.samples[0].t)
    return out


def _lower_bound(problem: Problem, wps: Sequence[Point], limits: Limits) -> float:
    """No plan can be faster than the farthest waypoint's out-and-back at v_max (a loose floor)."""
    ends = _ends(problem)
    far = max(min(math.dist(s, p) + math.dist(p, b) for s, b in ends) for p in wps)
    return far / limits.v_max


def _milp_problem(problem: Problem, spec: SearchSpec, uavs: Sequence[Uav], wps: Sequence[Point],
                  horizon: float) -> Problem:
    uavs = tuple(Uav(name=u.name, start=u.start, base=u.target or (u.start[0], u.start[1])) for u in uavs)
    planner: PlannerSettings = replace(problem.planner, cost="time", order=spec.order, horizon=horizon)
    return replace(problem, uavs=uavs, waypoints=tuple(Waypoint(at=p) for p in wps), planner=planner)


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


def _solve_milp(problem: Problem, spec: SearchSpec, wps: list[Point], heur: Sequence[UavPath],
                limits: Limits, solver: Solver, limit: float,
                progress: Callable[..., Any] | None) -> tuple[Plan, float]:
    """The centralised MILP of ch. 6 over all UAVs; with a fixed order and several UAVs (6.10.5)
    each UAV gets its contiguous part of the list (as the heuristic split it) and its own MILP."""
    ends = _ends(problem)
    shares = [[wps[v.waypoint] for v in sorted(p.visits, key=lambda v: v.index)] for p in heur]
    routes = [[s, *sh, b] for (s, b), sh in zip(ends, shares, strict=True)]
    horizon = horizon_for(problem, routes, limits, _flight_time(heur))
    if spec.order == "fixed" and len(problem.uavs) > 1:
        index = {p: i for i, p in enumerate(wps)}
        plans, ids = [], []
        for u, share in zip(problem.uavs, shares, strict=True):
            if not share:
                continue
            t_each = limit * len(share) / len(wps)
            plans.append(solver(_milp_problem(problem, spec, [u], share, horizon), time_limit=t_each,
                                progress=progress))
            ids.append([index[p] for p in share])
        return _merge(plans, ids), horizon
    plan = solver(_milp_problem(problem, spec, problem.uavs, wps, horizon), time_limit=limit,
                  progress=progress)
    left = limit - plan.solve_time_s
    if plan.status == "infeasible" and left > 1.0:  # proven too short: one longer try (6.26's margin)
        horizon *= problem.planner.horizon_factor
        plan = solver(_milp_problem(problem, spec, problem.uavs, wps, horizon), time_limit=left,
                      progress=progress)
    return plan, horizon


def _lawnmower(problem: Problem, spec: SearchSpec, limits: Limits, solver: Solver | None,
               clock: Callable[[], float], progress: Callable[..., Any] | None,
               time_limit: float | None) -> tuple[list[UavPath], dict[str, Any], Plan | None]:
    t0 = clock()
    wps = lawnmower.waypoints(spec.area, spec.camera_range, spec.gamma)
    notes, reason = _turn_check(spec, limits, lawnmower.spacing(spec.camera_range, spec.gamma))
    if reason:
        raise SearchPlanError(reason)
    heur = _heuristic_lawnmower(problem, spec, wps, limits)
    assert [p for run in lawnmower.lanes(spec.area, spec.camera_range, spec.gamma) for p in run] == wps
    heur_time = clock() - t0
    heur_flight = _flight_time(heur)
    info: dict[str, Any] = {"notes": notes,
                            "heuristic": {"plan_time_s": heur_time, "flight_time_s": heur_flight}}
    want_milp = spec.planner == "milp" or (spec.planner == "auto" and solver is not None)
    if not want_milp:
        return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
    if solver is None:
        raise SearchPlanError("planner = 'milp' was asked for but the MILP solver is not available")
    budget = heur_flight - _lower_bound(problem, wps, limits)
    limit = time_limit if time_limit is not None else problem.planner.time_limit
    if spec.planner == "auto":
        limit = min(limit, budget)
        if limit < 1.0:
            info["notes"].append(f"MILP skipped: it could save at most {max(budget, 0):.1f} s of flight")
            return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time}, None
    t1 = clock()
    plan, horizon = _solve_milp(problem, spec, wps, heur, limits, solver, limit, progress)
    milp_time = clock() - t1
    info["milp"] = {"status": plan.status, "plan_time_s": milp_time, "horizon_s": horizon,
                    "time_limit_s": limit}
    if plan.status in ("optimal", "feasible") and plan.uavs:
        milp_flight = _flight_time(plan.uavs)
        info["milp"].update(flight_time_s=milp_flight, mip_gap=plan.mip_gap)
        gap = closest_approach(plan.uavs)
        if gap < problem.planner.separation:
            info["notes"].append(f"MILP plan discarded: UAVs come within {gap:.0f} m "
                                 f"(separation {problem.planner.separation:g} m)")
        elif spec.planner == "milp" or milp_time + milp_flight < heur_time + heur_flight:
            used = {**info, "planner_used": "milp", "plan_time_s": heur_time + milp_time}
            return list(plan.uavs), used, plan
        else:
            info["notes"].append(
                f"MILP plan kept the heuristic: {milp_time:.1f} s planning + {milp_flight:.0f} s flight "
                f"is not less than {heur_time:.1f} s + {heur_flight:.0f} s")
    else:
        if spec.planner == "milp":
            why = plan.extra.get("infeasible_reason") or plan.status
            hint = f"; {notes[0]}" if notes else ""
            raise SearchPlanError(f"the lawnmower MILP found no plan ({why}){hint}")
        why = plan.extra.get("infeasible_reason")
        info["notes"].append(f"MILP gave no plan within {limit:.1f} s ({plan.status}"
                             + (f": {why}" if why else "") + "); heuristic tour used")
    return heur, {**info, "planner_used": "heuristic", "plan_time_s": heur_time + milp_time}, None


def _pattern_track(problem: Problem, spec: SearchSpec, limits: Limits) -> tuple[Track, dict[str, Any]]:
    r, g = spec.camera_range, spec.gamma
    base = _ends(problem)[0][0]
    centre = spec.center
    if spec.pattern == "spiral":
        assert centre is not None and spec.radius is not None
        sp = spiral.design(centre, spec.radius, r, base, target_speed=spec.target_speed, v_lap=limits.v_max)
        trk = sp.track(limits)
        sampled = trk.length
        info = {"spiral": {"rho": sp.rho, "a": sp.a, "b": sp.b, "psi_rad": sp.psi,
                           "theta_max_rad": sp.theta_max, "beta_m": sp.beta,
                           "length_closed_form_m": sp.length, "length_sampled_m": sampled,
                           "entry_tangent": sp.entry_tangent}}
        if not sp.entry_tangent:
            info["notes"] = ["the base lies inside the spiral's first lap: no straight tangent entry exists"]
        info["search_waypoints"] = [list(p) for p in sp.waypoints(spec.tolerance)]
        return trk, info
    heading = math.radians(spec.heading_deg) if spec.heading_deg is not None else None
    if spec.pattern in ("expanding_square", "sector"):
        assert centre is not None and spec.radius is not None
        h = heading if heading is not None else math.atan2(centre[1] - base[1], centre[0] - base[0])
        if spec.pattern == "expanding_square":
            pts = iamsar.expanding_square(centre, spec.area, r, g, h)
        else:
            pts = iamsar.sector(centre, spec.radius, h)
    else:
        pts = iamsar.parallel_tracks(spec.area, r, g, along_major=spec.pattern == "parallel_track")
    return rounded_polyline(pts, limits), {"search_waypoints": [list(p) for p in pts]}


def _fly_pattern(problem: Problem, trk: Track, limits: Limits) -> list[UavPath]:
    """Share the pattern among the UAVs by arc length and fly transit in, share, transit home."""
    ends = _ends(problem)
    stride = max(1, len(trk.xy) // 400)
    idx = list(range(0, len(trk.xy), stride))
    if idx[-1] != len(trk.xy) - 1:
        idx.append(len(trk.xy) - 1)
    stops = [tuple(map(float, trk.xy[i])) for i in idx]
    ranges = tour.split(stops, ends) if len(ends) > 1 else [(0, len(stops))]
    paths = []
    for u, (start, base), (a, b) in zip(problem.uavs, ends, ranges, strict=True):
        if b <= a:
            samples = timed(line(start, base, limits), limits, SAMPLE_DT, mass=problem.vehicle.mass)
            paths.append(UavPath(name=u.name, samples=tuple(samples), arrival_index=len(samples) - 1))
            continue
        lo, hi = idx[a], idx[b - 1] + (stride if b < len(idx) else 0)
        hi = min(hi, len(trk.xy) - 1)
        piece = Track(trk.xy[lo:hi + 1], trk.v_limit[lo:hi + 1])
        p0, p1 = tuple(map(float, piece.xy[0])), tuple(map(float, piece.xy[-1]))
        if problem.known_obstacles:
            back = _transit(p1, base, problem, limits)
        else:
            d = piece.xy[-1] - piece.xy[-2] if len(piece.xy) > 1 else np.array([1.0, 0.0])
            back = spiral.los_return(p1, math.atan2(d[1], d[0]), base, limits)
        d0 = piece.xy[1] - piece.xy[0] if len(piece.xy) > 1 else np.array([1.0, 0.0])
        h0 = math.atan2(d0[1], d0[0])
        # Arrive on the pattern's heading: the last leg is steered in by line of sight.
        route = _route(start, p0, problem, limits)
        inbound = spiral.los_entry(route[-2], p0, h0, limits)
        if len(route) > 2:
            inbound = rounded_polyline(route[:-1], limits) + inbound
        full = inbound + piece + back
        samples = timed(full, limits, SAMPLE_DT, mass=problem.vehicle.mass)
        paths.append(UavPath(name=u.name, samples=tuple(samples), arrival_index=len(samples) - 1))
    return paths


def plan_search(
    problem: Problem,
    spec: SearchSpec,
    *,
    solver: Solver | None = None,
    time_limit: float | None = None,
    progress: Callable[..., Any] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Plan:
    """Plan the search of `spec` with the UAVs and vehicle limits of `problem`.

    `solver` is the MILP (`planning.milp.solve`); without it the lawnmower uses the heuristic tour.
    """
    try:
        return _plan_search(problem, spec, solver=solver, time_limit=time_limit, progress=progress,
                            clock=clock)
    except spiral.SpiralError as exc:
        raise SearchPlanError(str(exc)) from exc
    except ValueError as exc:
        if type(exc).__name__ == "NoPathError":  # planning.visibility: obstacles close the way
            raise SearchPlanError(str(exc)) from exc
        raise


def _plan_search(problem: Problem, spec: SearchSpec, *, solver: Solver | None, time_limit: float | None,
                 progress: Callable[..., Any] | None, clock: Callable[[], float]) -> Plan:
    limits = limits_of(problem)
    t0 = clock()
    milp_plan: Plan | None = None
    if spec.pattern == "lawnmower":
        paths, info, milp_plan = _lawnmower(problem, spec, limits, solver, clock, progress, time_limit)
        wps = lawnmower.waypoints(spec.area, spec.camera_range, spec.gamma)
        info["search_waypoints"] = [list(p) for p in wps]
    else:
        trk, info = _pattern_track(problem, spec, limits)
        paths = _fly_pattern(problem, trk, limits)
        info["planner_used"] = "heuristic"
        info["plan_time_s"] = clock() - t0
    if milp_plan is None and len(paths) > 1:
        paths, held = separate(paths, problem.planner.separation)
        info.setdefault("notes", []).extend(held)
        if closest_approach(paths) < problem.planner.separation:
            raise SearchPlanError(
                f"the UAVs come within {closest_approach(paths):.0f} m of each other, less than the "
                f"separation {problem.planner.separation:g} m, even with staggered take-offs")
    cov = certify(paths, spec.area, spec.camera_range)
    flight = _flight_time(paths)
    extra: dict[str, Any] = {
        **info,
        "pattern": spec.pattern,
        "camera_range": spec.camera_range,
        "search_area": [list(p) for p in spec.area.exterior.coords],
        "flight_time_s": flight,
        "total_time_s": info["plan_time_s"] + flight,
        "coverage": cov.to_dict(),
    }
    extra.setdefault("notes", [])
    if milp_plan is not None:
        return replace(milp_plan, extra={**milp_plan.extra, **extra})
    obstacles = tuple(PlannedObstacle(polygon=o.polygon, planned_polygon=o.polygon)
                      for o in problem.obstacles)
    plan = Plan(
        status="feasible",
        objective=flight,
        bound=None,
        mip_gap=None,
        solve_time_s=info["plan_time_s"],
        dt=SAMPLE_DT,
        home=problem.home,
        altitude=problem.vehicle.altitude,
        uavs=tuple(paths),
        obstacles=obstacles,
        extra=extra,
    )
    # Same continuous-time check as MILP plans get (against every obstacle, radar-only ones too);
    # separation is judged airborne only, since UAVs sharing a base sit on it together.
    report = check_plan(plan, [o.polygon for o in problem.obstacles])
    gap = closest_approach(paths)
    sep_ok = gap >= problem.planner.separation
    summary = report.summary() + ("" if len(paths) < 2 else
                                  f"; closest airborne approach {gap:.0f} m (separation "
                                  f"{problem.planner.separation:g} m)")
    return replace(plan, safe=report.safe and sep_ok, extra={**extra, "safety": summary})
