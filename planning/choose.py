"""Which planner a scenario gets: the search planner for a [search] mission, the MILP for the rest.

Pure, like the planners it picks: a problem description in, a Plan out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from planning.launch import launches_needed, plan_with_launch
from planning.milp import solve
from planning.milp.solve import verify
from planning.plan import Plan
from planning.problem import Problem
from planning.search.plan_search import plan_search
from planning.search.spec import SearchSpec


def plan(problem: Problem, search: SearchSpec | None = None, *, time_limit: float | None = None,
         progress: Callable[[Any], None] | None = None) -> Plan:
    """Raises ProblemError (a problem the MILP cannot take) or SearchPlanError (a search that
    cannot be flown); an infeasible or timed-out solve is a Plan with that status."""
    if search is not None:
        # The lawnmower's tour is a MILP too; the patterns around a datum need none.
        plan = plan_search(problem, search, solver=solve, time_limit=time_limit, progress=progress)
        if launches_needed(problem):
            notes = [*plan.extra.get("notes", ()), "the take-off's climb-out along the launch heading is "
                     "not part of search plans yet: the search starts airborne at its base, and the "
                     "climb-out is not checked against the obstacles"]
            plan = dataclasses.replace(plan, extra={**plan.extra, "notes": notes})
        return plan
    # The solver's defaults: the improvement pass measured slower to a proof (bench/milp_bench.py).
    def trajectory(p: Problem) -> Plan:
        p.check_starts_apart()  # after the launches: one runway for two gets its own sentence
        return solve(p, time_limit=time_limit, progress=progress)

    return plan_with_launch(problem, trajectory, verify)
