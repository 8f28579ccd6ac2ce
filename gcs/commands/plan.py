"""`gcs plan SCENARIO.toml --out plan.json [--plot plan.png] [--time-limit S]`.

Loads the scenario, runs the planner with a live progress line on stderr, writes plan.json, and
exits non-zero with a sentence when the plan is infeasible, missing or unsafe.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from gcs.errors import GcsError
from planning.milp import SolveProgress, solve
from planning.plan import Plan
from planning.problem import Problem, ProblemError
from planning.scenario import ScenarioError, load_scenario_tables, problem_from_tables


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("plan", help="plan an optimal obstacle-free mission from a scenario file")
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="where to write plan.json")
    p.add_argument("--plot", type=Path, help="also draw the plan as a PNG")
    p.add_argument("--time-limit", type=float, help="solver time limit in seconds (default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    tables, problem = load(args.scenario)
    plan = plan_for(tables, problem, time_limit=args.time_limit, progress=None if args.quiet else _Line())
    write(plan, args.out)
    if args.plot:
        _plot(plan, problem, args.plot)
    return verdict(plan)


def load(path: Path) -> tuple[dict[str, Any], Problem]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"cannot read the scenario file {path}: {exc.strerror}.") from exc
    try:
        tables = load_scenario_tables(text, str(path))
        if "search" in tables:  # check [search] here too, so its errors carry the file line
            from planning.search.spec import load_search_scenario

            load_search_scenario(text, str(path))
        return tables, problem_from_tables(tables, text=text, source=str(path))
    except ScenarioError as exc:
        raise GcsError(f"{exc}.") from exc


def plan_for(tables: dict[str, Any], problem: Problem, *, time_limit: float | None, progress) -> Plan:
    """The planner for this scenario (tables such as [search] choose other planners)."""
    try:
        if "search" in tables:
            return search_plan(tables, problem, time_limit=time_limit, progress=progress)
        # The solver's defaults: the improvement pass measured slower to a proof (bench/milp_bench.py).
        return solve(problem, time_limit=time_limit, progress=progress)
    except ProblemError as exc:
        raise GcsError(f"the scenario cannot be planned: {exc}.") from exc
    finally:
        if progress is not None:
            progress.done()


def write(plan: Plan, out: Path) -> None:
    try:
        out.write_text(plan.to_json() + "\n", encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"cannot write {out}: {exc.strerror}.") from exc


def verdict(plan: Plan) -> int:
    """Exit status and a sentence for the operator on anything short of a safe plan."""
    if plan.status == "infeasible":
        raise GcsError(f"no plan exists: {plan.extra.get('infeasible_reason', 'the problem is infeasible')}.")
    if plan.status not in ("optimal", "feasible"):
        raise GcsError(f"no plan found within the time limit ({plan.status}); allow more with --time-limit.")
    if not plan.safe:
        raise GcsError(f"the plan is unsafe and must not be flown: {plan.extra.get('safety', 'unchecked')}.")
    gap = "" if plan.mip_gap is None else f", gap {100 * plan.mip_gap:.1f} %"
    print(f"{plan.status} plan, objective {plan.objective:.3f}{gap}, {plan.solve_time_s:.1f} s, safe",
          file=sys.stderr)
    return 0


def search_plan(tables: dict[str, Any], problem: Problem, *, time_limit: float | None,
                progress: Any = None) -> Plan:
    """Search missions (planning/search): pattern or lawnmower MILP, with a coverage certificate."""
    from planning.search.plan_search import SearchPlanError, plan_search
    from planning.search.spec import SearchSpecError, parse_search

    try:
        plan = plan_search(problem, parse_search(tables["search"]), solver=solve, time_limit=time_limit,
                           progress=progress)
    except (SearchSpecError, SearchPlanError) as exc:
        raise GcsError(f"the search cannot be planned: {exc}.") from exc
    e, c = plan.extra, plan.extra["coverage"]
    print(f"\nsearch {e['pattern']} by {e['planner_used']}: plan {e['plan_time_s']:.1f} s + flight "
          f"{e['flight_time_s']:.0f} s, coverage {100 * c['fraction']:.2f} %, overlap "
          f"{100 * c['overlap_fraction']:.1f} %" + "".join(f"\n  {n}" for n in e.get("notes", ())),
          file=sys.stderr)
    return plan


def _plot(plan: Plan, problem: Problem, path: Path) -> None:
    from planning.plot import render_plan

    layers = {}
    if "search_area" in plan.extra:  # search plans: the area, camera circles and pattern points
        layers = {"search_area": plan.extra["search_area"], "camera_range": plan.extra["camera_range"],
                  "waypoints": plan.extra["search_waypoints"]}
    render_plan(plan, path, problem=problem, **layers)


class _Line:
    """One live stderr line: time, incumbent, bound, gap."""

    def __init__(self) -> None:
        self.shown = False

    def __call__(self, p: SolveProgress) -> None:
        inc = "-" if p.incumbent is None else f"{p.incumbent:.3f}"
        bound = "-" if p.bound is None else f"{p.bound:.3f}"
        gap = "-" if p.gap is None or p.incumbent is None else f"{100 * p.gap:.1f} %"
        sys.stderr.write(f"\r{p.elapsed_s:7.1f} s  incumbent {inc:>10}  bound {bound:>10}  gap {gap:>8}")
        sys.stderr.flush()
        self.shown = True

    def done(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            self.shown = False
