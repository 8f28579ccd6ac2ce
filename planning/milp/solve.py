"""`solve(problem) -> Plan`: size the horizon, build, warm-start, run HiGHS, check, explain."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from planning.milp.cuts import add_cuts
from planning.milp.diagnose import diagnose
from planning.milp.extract import fuel_used, make_plan
from planning.milp.horizon import auto_horizon_s
from planning.milp.improve import improve
from planning.milp.model import Model, build, horizon_steps
from planning.milp.options import Formulation
from planning.milp.run import RunResult, SolveProgress, run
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


def solve(problem: Problem, *, time_limit: float | None = None,
          progress: Callable[[SolveProgress], None] | None = None, warm_start: bool = True,
          formulation: Formulation | None = None, horizon_steps_override: int | None = None) -> Plan:
    """Optimal plan for `problem` (status optimal / feasible with gap / infeasible / no_solution)."""
    _check(problem)
    f = formulation or Formulation()
    if not warm_start and f.warm_start:
        f = dataclasses.replace(f, warm_start=False)
    limit = problem.planner.time_limit if time_limit is None else time_limit
    t0 = time.monotonic()
    auto = problem.planner.horizon is None and horizon_steps_override is None
    if horizon_steps_override is not None:
        n = horizon_steps_override
    else:
        n = horizon_steps(problem, problem.planner.horizon or auto_horizon_s(problem))
    tries = 3 if auto else 1
    for attempt in range(tries):
        m = build(problem, n, f, with_cuts=False)
        build_s = time.monotonic() - t0
        start = None
        warm_s = 0.0
        if m.blocked and auto and attempt < tries - 1:
            n = int(n * 1.4) + 1
            continue
        if m.blocked:
            r = RunResult("infeasible", None, None, None, None, 0.0, None, "pruned")
        else:
            found: list[float] = []

            def on_found(x: np.ndarray, found: list[float] = found, m: Model = m) -> None:
                found.append(time.monotonic() - t0)
                if progress:
                    progress(SolveProgress(found[0], float(np.dot(m.b.cost, x)), None, None, "incumbent"))

            start = mip_start(m, on_found=on_found) if f.warm_start else None
            warm_s = found[0] if found else 0.0
            if f.cuts:
                add_cuts(m)  # after the warm start, whose LPs do not need them
            if start is not None and f.improve:
                budget = 0.4 * max(0.0, limit - (time.monotonic() - t0))
                start = improve(m, start, budget=budget)
                if progress:
                    progress(SolveProgress(time.monotonic() - t0, float(np.dot(m.b.cost, start)), None, None,
                                           "incumbent"))
            remaining = max(0.5, limit - (time.monotonic() - t0))
            r = run(m.b, time_limit=remaining, mip_gap=problem.planner.mip_gap, start=start,
                    progress=progress, clock_offset=time.monotonic() - t0)
        if r.status == "infeasible" and auto and attempt < tries - 1:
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
    }
    if r.status == "infeasible":
        family, sentence = diagnose(m, time_limit=max(5.0, min(30.0, limit)))
        extra.update(infeasible_family=family, infeasible_reason=sentence)
    plan = make_plan(m, status=r.status, x=r.x, objective=r.objective, bound=r.bound, gap=r.gap,
                     solve_time_s=round(time.monotonic() - t0, 4), extra=extra)
    return verify(problem, plan)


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

