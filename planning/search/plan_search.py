"""Search missions end to end: [search] spec + Problem -> Plan with a coverage certificate.

Computation time counts against the search (thesis 6.8): for the lawnmower the MILP of ch. 6 is
only worth running while it can still save flight time, so under planner = "auto" it is given at
most the time it could save (heuristic flight time minus a lower bound on any flight time) and
its plan is kept only if plan time + flight time beats the heuristic's. Plan.extra says which.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from shapely.geometry import LineString
from shapely.ops import unary_union

from planning.plan import Plan, Sample, UavPath, Visit
from planning.problem import PlannerSettings, Problem, Uav, Waypoint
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


def _transit(a: Point, b: Point, problem: Problem, limits: Limits) -> Track:
    """Line of sight, or the shortest way around known obstacles when they block it."""
    polys = [o.polygon for o in problem.known_obstacles]
    if not polys or math.dist(a, b) < 1e-6:
        return line(a, b, limits)
    try:
        from planning.visibility import shortest_path
    except ImportError as exc:  # pragma: no cover - depends on the geometry module being present
        raise SearchPlanError("obstacles need planning.visibility for transits, which is missing") from exc
    route = shortest_path(a, b, polys, margin=max(limits.turn_radius() * 0.1, 10.0))
    return rounded_polyline(route, limits)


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
    radius = limits.turn_radius()
    if radius <= lane_spacing / 2:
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
    for u, (start, base), share in zip(problem.uavs, _ends(problem), shares, strict=True):
        if not share:
            trk = _transit(start, base, problem, limits)
        elif problem.known_obstacles:
            trk = (_transit(start, share[0], problem, limits) + rounded_polyline(share, limits)
                   + _transit(share[-1], base, problem, limits))
        else:
            trk = rounded_polyline([start, *share, base], limits)
        samples = timed(trk, limits, SAMPLE_DT)
        paths.append(_path(u.name, samples, share, [index[p] for p in share]))
    return paths


def _seen_fraction(paths: Sequence[UavPath], spec: SearchSpec) -> float:
    lines = [LineString([(s.x, s.y) for s in p.samples]) for p in paths if len(p.samples) > 1]
    seen = unary_union([ln.buffer(spec.camera_range, quad_segs=8) for ln in lines])
    return float(seen.intersection(spec.area).area / spec.area.area)


def _heuristic_lawnmower(problem: Problem, spec: SearchSpec, wps: list[Point],
                         limits: Limits) -> list[UavPath]:
    """Zig-zag shares; with a free order also the 2-opt shortening, kept only if it sees as much.

    Waypoints 2*r_cam*gamma apart only guarantee coverage when flown lane by lane (for gamma > 0.71
    a grid cell's centre is beyond r_cam of all four corners), so a reordered tour must prove it."""
    ends = _ends(problem)
    index = {p: i for i, p in enumerate(wps)}
    zigzag = _fly_shares(problem, tour.tour(wps, ends, free_order=False), index, limits)
    if spec.order != "free":
        return zigzag
    shorter = _fly_shares(problem, tour.tour(wps, ends, free_order=True), index, limits)
    if _flight_time(shorter) < _flight_time(zigzag) and \
            _seen_fraction(shorter, spec) >= _seen_fraction(zigzag, spec) - 1e-4:
        return shorter
    return zigzag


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
    return max((p.samples[-1].t - p.samples[0].t for p in paths if p.samples), default=0.0)


def _lower_bound(problem: Problem, wps: Sequence[Point], limits: Limits) -> float:
    """No plan can be faster than the farthest waypoint's out-and-back at v_max (a loose floor)."""
    ends = _ends(problem)
    far = max(min(math.dist(s, p) + math.dist(p, b) for s, b in ends) for p in wps)
    return far / limits.v_max


def _milp_problem(problem: Problem, spec: SearchSpec, wps: Sequence[Point], horizon: float) -> Problem:
    uavs = tuple(Uav(name=u.name, start=u.start, base=u.target or (u.start[0], u.start[1]))
                 for u in problem.uavs)
    planner: PlannerSettings = replace(problem.planner, cost="time", order=spec.order, horizon=horizon,
                                       waypoint_tolerance=problem.planner.waypoint_tolerance)
    return replace(problem, uavs=uavs, waypoints=tuple(Waypoint(at=p) for p in wps), planner=planner)


def horizon_for(problem: Problem, wps: Sequence[Point], limits: Limits, heuristic_flight: float) -> float:
    """Horizon T (6.25): Γ * s_path / v_max for the longest per-UAV share of the zig-zag route,
    but never below Γ times a flight the heuristic has shown to be flyable with these turns."""
    ends = _ends(problem)
    shares = tour.tour(wps, ends, free_order=False)
    s_path = max(lawnmower.path_length([s, *sh, b]) for (s, b), sh in zip(ends, shares, strict=True))
    gamma = problem.planner.horizon_factor
    return gamma * max(s_path / limits.v_max, heuristic_flight)


def _lawnmower(problem: Problem, spec: SearchSpec, limits: Limits, solver: Solver | None,
               clock: Callable[[], float], progress: Callable[..., Any] | None,
               time_limit: float | None) -> tuple[list[UavPath], dict[str, Any], Plan | None]:
    t0 = clock()
    wps = lawnmower.waypoints(spec.area, spec.camera_range, spec.gamma)
    notes, reason = _turn_check(spec, limits, lawnmower.spacing(spec.camera_range, spec.gamma))
    if reason:
        raise SearchPlanError(reason)
    heur = _heuristic_lawnmower(problem, spec, wps, limits)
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
    horizon = horizon_for(problem, wps, limits, heur_flight)
    sub = _milp_problem(problem, spec, wps, horizon)
    t1 = clock()
    plan = solver(sub, time_limit=limit, progress=progress)
    milp_time = clock() - t1
    info["milp"] = {"status": plan.status, "plan_time_s": milp_time, "horizon_s": horizon,
                    "time_limit_s": limit}
    if plan.status in ("optimal", "feasible") and plan.uavs:
        milp_flight = _flight_time(plan.uavs)
        info["milp"]["flight_time_s"] = milp_flight
        if spec.planner == "milp" or milp_time + milp_flight < heur_time + heur_flight:
            used = {**info, "planner_used": "milp", "plan_time_s": heur_time + milp_time}
            return list(plan.uavs), used, plan
        info["notes"].append(
            f"MILP plan kept the heuristic: {milp_time:.1f} s planning + {milp_flight:.0f} s flight is not "
            f"less than {heur_time:.1f} s + {heur_flight:.0f} s")
    else:
        if spec.planner == "milp":
            why = plan.extra.get("reason") or plan.status
            hint = f"; {notes[0]}" if notes else ""
            raise SearchPlanError(f"the lawnmower MILP found no plan ({why}){hint}")
        info["notes"].append(f"MILP gave no plan within {limit:.1f} s ({plan.status}); heuristic tour used")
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
            samples = timed(line(start, base, limits), limits, SAMPLE_DT)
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
        full = _transit(start, p0, problem, limits) + piece + back
        samples = timed(full, limits, SAMPLE_DT)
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
    return Plan(
        status="feasible",
        objective=flight,
        bound=None,
        mip_gap=None,
        solve_time_s=info["plan_time_s"],
        dt=SAMPLE_DT,
        home=problem.home,
        altitude=problem.vehicle.altitude,
        uavs=tuple(paths),
        extra=extra,
    )
