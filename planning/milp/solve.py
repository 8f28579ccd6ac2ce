"""`solve(problem) -> Plan`: size the horizon, build, warm-start, run HiGHS, check, explain."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from planning.milp import min_time
from planning.milp.budget import Budget
from planning.milp.build import build
from planning.milp.cuts import add_cuts
from planning.milp.diagnose import UNEXPLAINED, diagnose, quick_reason
from planning.milp.extract import fuel_used, make_plan
from planning.milp.horizon import auto_horizon_s
from planning.milp.improve import improve
from planning.milp.model import BuildTimeout, Model, horizon_steps
from planning.milp.options import Formulation
from planning.milp.references import reference_steps
from planning.milp.run import ProbeCap, RunResult, SolveProgress, run
from planning.milp.track_reference import FlownTrack
from planning.milp.warmstart import mip_start
from planning.plan import Plan
from planning.problem import Problem, ProblemError
from planning.safety import check_plan


def _check(problem: Problem) -> None:
    if problem.planner.cost != "fuel":
        for i, u in enumerate(problem.uavs):
            if u.target is None:
                raise ProblemError(f"uav[{i}]", f"cost '{problem.planner.cost}' needs a goal, final state or "
                                   "base for every UAV (the time to minimise is the arrival)")


# Shares of the budget: the warm start's LPs answer in milliseconds when the route's fixings fit, so
# its share (large, since a first plan matters most under a short limit) is only spent when they do
# not; the tour bound and the improvement pass take part of what is left, and the rest goes to the
# full search that proves the bound (and may improve on the start).
WARM_SHARE = 0.7
WARM_CAP_S = 6.0
IMPROVE_SHARE = 0.4
CAP_MIN_S = 2.0  # the capped rebuild (build(fuel_cap=...)) is worth its build time only with more left
TOUR_SHARE, TOUR_CAP_S = 0.3, 6.0  # the tour bound's LPs (cuts.tour_bound); cut short, still valid


def solve(problem: Problem, *, time_limit: float | None = None,
          progress: Callable[[SolveProgress], None] | None = None, warm_start: bool = True,
          formulation: Formulation | None = None, horizon_steps_override: int | None = None,
          explain: bool = True, clock: Callable[[], float] = time.monotonic,
          orders: Sequence[Sequence[int]] | None = None,
          tracks: Sequence[FlownTrack] | None = None,
          enough: Callable[[SolveProgress], str | None] | None = None,
          probe_cap: ProbeCap | None = None, useful_below_s: float | None = None) -> Plan:
    """Optimal plan for `problem` (status optimal / feasible with gap / infeasible / no_solution).

    Every HiGHS run (warm start, improvement, search, and the diagnosis of an infeasible model)
    takes its time from one budget of `time_limit` seconds, and so does building the model, so the
    call returns within about that (a build the limit cuts short is a no_solution plan whose
    extra["stopped"] says how far it got). explain=False leaves the diagnosis of an infeasible plan
    to `explain()`.
    `orders` (waypoint indices per UAV, each waypoint once: a heuristic tour) is the warm start's
    first route; `tracks` (one per UAV: the path that tour flew, with its timing) its first
    reference, so that the search starts next to the tour. `enough` is asked after each step of a
    min-time search with its incumbent and proven bound: a sentence stops the search there (the
    plan so far is returned, feasible, with the sentence as extra["stopped"]), and `probe_cap`
    caps each of its probes, so that an anytime caller hears from it every few seconds.
    `useful_below_s`: a plan arriving later than that is of no use to the caller (it has a faster
    one), so the min-time search neither looks for one nor starts from a warm start.
    """
    _check(problem)
    hint = _orders(problem, orders)
    if tracks is not None and len(tracks) != len(problem.uavs):
        raise ProblemError("tracks", f"must give one flown track per UAV ({len(problem.uavs)}), "
                           f"not {len(tracks)}")
    f = formulation or Formulation()
    if not warm_start and f.warm_start:
        f = dataclasses.replace(f, warm_start=False)
    limit = problem.planner.time_limit if time_limit is None else time_limit
    budget = Budget(limit, clock)
    auto = problem.planner.horizon is None and horizon_steps_override is None
    routes: dict = {}
    if horizon_steps_override is not None:
        n = horizon_steps_override
    elif not auto:
        n = horizon_steps(problem, problem.planner.horizon)
    elif f.warm_start:
        # The warm start's turning references fly the tour anyway (they need no built model):
        # the horizon they fit in, from the thesis's estimate, instead of flying the plain route
        # first for auto_horizon_s (a third of a second of a one-second re-plan, on two UAVs).
        n = horizon_steps(problem, auto_horizon_s(problem, fly=False))
        sizing = Model(problem=problem, n_steps=n, formulation=f, orders=hint)
        # (a tour that doubles back flies two to three times the estimate; 60 steps more at least)
        n = reference_steps(sizing, cap=max(3 * n, n + 60)) or horizon_steps(problem, auto_horizon_s(problem))
        routes = sizing.routes
    else:
        n = horizon_steps(problem, auto_horizon_s(problem))
    tries = 3 if auto else 1
    build_s = 0.0
    for attempt in range(tries):
        t_build = clock()
        try:
            m = build(problem, n, f, with_cuts=False, deadline=budget.deadline, clock=clock)
        except BuildTimeout as exc:
            return _out_of_time(problem, n, f, str(exc), limit, budget)
        m.routes = routes  # the same problem's routes, whatever the horizon
        m.orders = hint
        m.tracks = list(tracks) if tracks is not None else None
        build_s += clock() - t_build
        start = None
        warm_s = 0.0
        if m.blocked and auto and attempt < tries - 1 and not budget.expired():
            n = int(n * 1.4) + 1
            continue
        if m.blocked:
            r = RunResult("infeasible", None, None, None, None, 0.0, None, "pruned")
        else:
            r, start, warm_s, m = _search(m, f, budget, problem.planner.mip_gap, progress, enough,
                                              probe_cap, useful_below_s)
        if r.status == "infeasible" and auto and attempt < tries - 1 and not budget.expired():
            n = int(n * 1.4) + 1
            continue
        break
    extra = {
        "planner": "milp",
        "horizon_steps": m.n_steps,
        "binaries": len(m.b.integer),
        "rows": m.b.n_rows,
        "columns": m.b.n_cols,
        "formulation": f.describe(),
        "corner_cutting": problem.planner.corner_cutting,
        "cost": problem.planner.cost,
        "model_status": r.model_status,
        "build_time_s": round(build_s, 4),
        "warm_start_found": start is not None,
        "first_feasible_s": warm_s if start is not None else r.first_feasible_s,
        "time_limit_s": limit,
        "nodes": r.nodes,
    }
    if r.stopped:
        extra["stopped"] = r.stopped
    if r.status == "infeasible":
        quick = quick_reason(m, budget)
        if quick is None and not explain:
            quick = (UNEXPLAINED, "proven infeasible; which constraint family makes it so was not looked for "
                     "(planning.milp.explain finds it)")
        family, sentence = quick or diagnose(m, budget)
        extra.update(infeasible_family=family, infeasible_reason=sentence)
    plan = make_plan(m, status=r.status, x=r.x, objective=r.objective, bound=r.bound, gap=r.gap,
                     solve_time_s=round(budget.elapsed(), 4), extra=extra)
    return verify(problem, plan)


def _out_of_time(problem: Problem, n: int, f: Formulation, why: str, limit: float, budget: Budget) -> Plan:
    """No plan: the time limit ran out before the model was built (nothing was solved)."""
    empty = Model(problem=problem, n_steps=n, formulation=f)
    extra = {"planner": "milp", "horizon_steps": n, "formulation": f.describe(), "time_limit_s": limit,
             "model_status": "build time limit", "stopped": why}
    return make_plan(empty, status="no_solution", x=None, objective=None, bound=None, gap=None,
                     solve_time_s=round(budget.elapsed(), 4), extra=extra)


def _orders(problem: Problem, orders: Sequence[Sequence[int]] | None) -> list[list[int]] | None:
    if orders is None:
        return None
    out = [[int(c) for c in o] for o in orders]
    listed = sorted(c for o in out for c in o)
    if len(out) != len(problem.uavs) or listed != list(range(len(problem.waypoints))):
        raise ProblemError("orders", f"must list every one of the {len(problem.waypoints)} waypoints exactly "
                           f"once, in one list per UAV ({len(problem.uavs)})")
    return out


def _search(m: Model, f: Formulation, budget: Budget, mip_gap: float,
            progress: Callable[[SolveProgress], None] | None,
            enough: Callable[[SolveProgress], str | None] | None = None,
            probe_cap: ProbeCap | None = None, useful_below_s: float | None = None,
            ) -> tuple[RunResult, np.ndarray | None, float, Model]:
    """Warm start, improvement and the full search of one built model, all within `budget`."""
    clock = budget.clock
    found: list[float] = []

    def on_found(x: np.ndarray) -> None:
        found.append(budget.elapsed())
        if progress:
            progress(SolveProgress(found[0], float(np.dot(m.b.cost, x)), None, None, "incumbent"))

    start = None
    # A caller with a faster plan in hand (useful_below_s) gains nothing from a start: every warm
    # start is slower than the tour it could fly (by the inscribed polygon's 5 % at least), and the
    # horizon search is capped below the tour anyway. Skipping it saved 0.1-2.1 s on the thesis
    # cases and the polygon field, and found 6.10.4's 69 s in 3.9 s instead of 72 s in 6 s.
    if f.warm_start and not (useful_below_s is not None and min_time.applies(m)):
        warm = budget.sub(budget.slice(WARM_CAP_S, WARM_SHARE))
        # The horizon search only needs the start's arrival as its first upper bound (its probes
        # soon beat it): not worth the 1.5 s of trying every other reference for a cheaper one.
        polish = 0.0 if min_time.applies(m) else 1.5
        start = mip_start(m, warm, on_found=on_found, polish=polish)
        capping = f.fuel_cap and m.problem.planner.cost == "fuel" and budget.left() > CAP_MIN_S
        if start is not None and capping:
            m, start = _capped(m, start, warm)
    warm_s = found[0] if found else 0.0
    if min_time.applies(m):
        r, m = min_time.earliest_arrival(m, start, budget, mip_gap, progress, enough, probe_cap,
                                         useful_below_s)
        return r, start, warm_s, m
    if f.cuts:
        # after the warm start, whose LPs do not need them
        add_cuts(m, budget.sub(budget.slice(TOUR_CAP_S, TOUR_SHARE)))
    if start is not None and f.improve:
        start = improve(m, start, budget.sub(budget.slice(share=IMPROVE_SHARE)))
        if progress:
            progress(SolveProgress(budget.elapsed(), float(np.dot(m.b.cost, start)), None, None, "incumbent"))
    r = run(m.b, time_limit=budget.slice(), mip_gap=mip_gap, start=start, progress=progress,
            clock_offset=budget.elapsed(), clock=clock,
            sub_mip_heuristics=f.solver_heuristics or start is None)
    if r.x is None and start is not None:
        # the search had no time left to read the start back: the start is the plan, bound unknown
        obj = float(np.dot(m.b.cost, start))
        r = RunResult("feasible", start, obj, None, None, r.time_s, None, r.model_status)
    return r, start, warm_s, m


def _capped(m: Model, start: np.ndarray, budget: Budget) -> tuple[Model, np.ndarray]:
    """The model again with the warm start's fuel as a cap (build(fuel_cap=...)), and its own start.

    The first start satisfies every row the cap adds, so the route's fixings that found it find it
    again; if they do not within the budget, the uncapped model and start are kept.
    """
    cap = float(np.dot(m.b.cost, start))
    cap = cap * (1 + 1e-6) + 1e-9
    try:
        capped = build(m.problem, m.n_steps, m.formulation, with_cuts=False, fuel_cap=cap,
                       deadline=budget.deadline, clock=budget.clock)
    except BuildTimeout:
        return m, start
    if capped.blocked:
        return m, start
    capped.routes = m.routes  # same problem, same routes
    again = mip_start(capped, budget.sub(budget.slice(share=0.5)), polish=0.0)
    return (capped, again) if again is not None else (m, start)


def explain(problem: Problem, *, time_limit: float = 30.0, formulation: Formulation | None = None,
            horizon_steps_override: int | None = None,
            clock: Callable[[], float] = time.monotonic) -> tuple[str, str]:
    """(family, sentence): which constraint family makes `problem` infeasible, found within time_limit."""
    f = formulation or Formulation()
    n = horizon_steps_override or horizon_steps(problem, problem.planner.horizon or auto_horizon_s(problem))
    m = build(problem, n, f, with_cuts=False)
    return diagnose(m, Budget(time_limit, clock))


def verify(problem: Problem, plan: Plan) -> Plan:
    """Add fuel, arrival times and the independent continuous-time safety check to a plan."""
    if not plan.uavs:
        return plan
    extra = dict(plan.extra)
    extra["fuel"] = [round(fuel_used(u), 6) for u in plan.uavs]
    extra["arrival_time_s"] = [None if u.arrival_index is None else u.arrival_index * problem.planner.dt
                               for u in plan.uavs]
    sep = problem.planner.separation if len(plan.uavs) > 1 and problem.planner.separation > 0 else None
    report = check_plan(plan, [o.polygon for o in problem.known_obstacles], separation=sep)
    extra["safety"] = report.summary()
    return dataclasses.replace(plan, safe=report.safe, extra=extra)

