"""Which planner a scenario gets: the search planner for a [search] mission, the MILP for the rest.

Pure, like the planners it picks: a problem description in, a Plan out.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from planning.launch import plan_with_launch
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
        # A UAV on the ground flies its take-off's climb-out first (planning/search/takeoff.py).
        return plan_search(problem, search, solver=solve, time_limit=time_limit, progress=progress)
    # The solver's defaults: the improvement pass measured slower to a proof (bench/milp_bench.py).
    def trajectory(p: Problem) -> Plan:
        p.check_starts_apart()  # after the launches: one runway for two gets its own sentence
        return solve(p, time_limit=time_limit, progress=progress)

    return plan_with_launch(problem, trajectory, verify)
