"""Search missions end to end: [search] spec + Problem -> Plan with a coverage certificate.

The lawnmower goes through lawnmower_plan (heuristic tour, or the ch. 6 MILP when it pays);
the spiral and the IAMSAR patterns through pattern_plan. Every plan gets the same certificate
(coverage.py) and the same continuous-time safety check as MILP plans.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from planning.plan import Plan, PlannedObstacle, UavPath
from planning.problem import Problem
from planning.safety import check_plan
from planning.search import patch, spiral
from planning.search.coverage import certify
from planning.search.lawnmower_plan import Solver, plan_lawnmower, sharing_note
from planning.search.pattern_plan import fly_pattern, pattern_track, with_patches
from planning.search.routing import SAMPLE_DT, SearchPlanError, flight_time, limits_of, route_margin
from planning.search.separation import closest_approach, separate
from planning.search.spec import SearchSpec
from planning.search.takeoff import launch_entries, search_launches, with_launch_notes
from planning.search.timing import Limits
from planning.search.track_bypass import bypass_obstacles
from planning.site import Bounds
from planning.visibility import NoPathError

__all__ = ["SearchPlanError", "closest_approach", "plan_search"]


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
    except (spiral.SpiralError, NoPathError) as exc:  # NoPathError: obstacles close the way
        raise SearchPlanError(str(exc)) from exc


def _plan_search(problem: Problem, spec: SearchSpec, *, solver: Solver | None, time_limit: float | None,
                 progress: Callable[..., Any] | None, clock: Callable[[], float]) -> Plan:
    limits = limits_of(problem)
    t0 = clock()
    milp_plan: Plan | None = None
    if spec.pattern == "lawnmower":
        paths, info, milp_plan = plan_lawnmower(problem, spec, limits, solver, clock, progress, time_limit)
    else:
        trk, info = pattern_track(problem, spec, limits)
        trk, bypasses = bypass_obstacles(trk, problem, limits)
        if bypasses:
            info.setdefault("notes", []).append(
                f"the pattern goes around known obstacles in {bypasses} place(s); the coverage figure "
                "shows what the camera still saw")
        trk, added = with_patches(trk, problem, spec, limits)
        if added:
            info.setdefault("notes", []).append(
                f"{added} stop(s) added after the pattern to see what it left unseen")
        paths = fly_pattern(problem, trk, limits)
        info["planner_used"] = "heuristic"
        info["plan_time_s"] = clock() - t0
    if milp_plan is None and len(paths) > 1:
        paths, held = separate(paths, problem.planner.separation)
        info.setdefault("notes", []).extend(held)
        if closest_approach(paths) < problem.planner.separation:
            raise SearchPlanError(
                f"the UAVs come within {closest_approach(paths):.0f} m of each other, less than the "
                f"separation {problem.planner.separation:g} m, even with staggered take-offs")
    launches, why_not = search_launches(problem)
    info.setdefault("notes", []).extend(why_not)
    entries = launch_entries(paths, launches) if milp_plan is None else []
    cov = certify(paths, spec.area, spec.camera_range)
    flight = flight_time(paths)
    shared = sharing_note(paths, info["heuristic"]) if spec.pattern == "lawnmower" else None
    if shared:
        info.setdefault("notes", []).append(shared)
    blind = patch.blind_region(problem, spec, limits)
    out_of_reach = float(blind.area / spec.area.area) if blind is not None else 0.0
    extra: dict[str, Any] = {
        **(with_launch_notes(info, entries) if entries else info),
        "pattern": spec.pattern,
        "camera_range": spec.camera_range,
        "search_area": [list(p) for p in spec.area.exterior.coords],
        "flight_time_s": flight,
        "total_time_s": info["plan_time_s"] + flight,
        "coverage": {**cov.to_dict(), "out_of_reach_fraction": out_of_reach},
    }
    extra.setdefault("notes", []).extend(_coverage_notes(cov.fraction, out_of_reach, spec, limits))
    slow, lowest = below_v_min(paths, limits.v_min)
    extra["below_v_min_s"] = slow
    if slow > 0:
        extra["notes"].append(
            f"the path slows below the minimum airspeed {limits.v_min:g} m/s for {slow:.0f} s between "
            f"take-off and landing (down to {lowest:.1f} m/s), in turns tighter than the vehicle turns "
            "at v_min: a fixed-wing flies those turns wider than planned")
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
        wind=problem.wind.velocity,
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
    outside = bounds_excursion(paths, problem.bounds)
    if outside is not None:
        summary += (f"; {outside[0]} leaves the area bounds by {outside[1]:.0f} m at "
                    f"({outside[2][0]:.0f}, {outside[2][1]:.0f}), where the inclusion fence would stop it")
    return replace(plan, safe=report.safe and sep_ok and outside is None,
                   extra={**extra, "safety": summary})


def bounds_excursion(paths: list[UavPath], bounds: Bounds | None,
                     tolerance: float = 1.0) -> tuple[str, float, tuple[float, float]] | None:
    """The UAV, distance and place of the farthest sample outside the area bounds, if any is more
    than `tolerance` out (the bounds are a box, so segments between inside samples stay inside).
    Search tracks are not confined to the bounds the way the MILP's samples are."""
    worst: tuple[str, float, tuple[float, float]] | None = None
    if bounds is None:
        return None
    for p in paths:
        for s in p.samples:
            out = max(bounds.x_min - s.x, s.x - bounds.x_max, bounds.y_min - s.y, s.y - bounds.y_max)
            if out > tolerance and (worst is None or out > worst[1]):
                worst = (p.name, out, (s.x, s.y))
    return worst


def _coverage_notes(fraction: float, out_of_reach: float, spec: SearchSpec, limits: Limits) -> list[str]:
    """Why the certificate is below 100 %: the part no safe flight can see, and any shortfall beyond."""
    notes = []
    if out_of_reach > 1e-3:
        notes.append(f"{100 * out_of_reach:.1f} % of the area lies deeper inside known obstacles than the "
                     f"camera ({spec.camera_range:.0f} m) reaches from the {route_margin(limits):.0f} m the "
                     "UAVs keep from them: it cannot be seen")
    short = (1.0 - out_of_reach) - fraction
    if short > 1 - spec.coverage_goal:
        notes.append(f"{100 * short:.1f} % of the area that could be seen was not (coverage "
                     f"{100 * fraction:.1f} % of a possible {100 * (1 - out_of_reach):.1f} %)")
    return notes


def below_v_min(paths: list[UavPath], v_min: float) -> tuple[float, float]:
    """Seconds the UAVs spend below v_min once airborne (after first reaching v_min and before last
    leaving it: take-off and landing are the v_min = 0 phases of 6.21-6.23), and the lowest speed."""
    slow, lowest = 0.0, math.inf
    for p in paths:
        v = np.array([math.hypot(s.vx, s.vy) for s in p.samples])
        t = np.array([s.t for s in p.samples])
        fast = np.flatnonzero(v >= v_min)
        if len(fast) < 2:
            continue
        mid = slice(fast[0], fast[-1] + 1)
        under = v[mid] < v_min - 1e-6
        if under.any():
            dt = np.diff(t[mid], append=t[mid][-1])
            slow += float(dt[under].sum())
            lowest = min(lowest, float(v[mid][under].min()))
    return slow, (lowest if slow else v_min)
