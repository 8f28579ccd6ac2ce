"""Scenario files for the gcs commands (plan, export, plan-and-upload, fly, demo): each file read
once into a ScenarioSpec and planned by the planner it asks for (planning.choose), failures
worded for the operator."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.errors import GcsError
from planning import choose
from planning.plan import Plan
from planning.problem import Problem, ProblemError
from planning.scenario_reader import ScenarioError
from planning.scenario_spec import ScenarioSpec, parse_scenario
from planning.search.plan_search import SearchPlanError


def read_scenario(path: str | Path) -> ScenarioSpec:
    """The scenario in `path`; GcsError naming the file (and the line and field when the content is wrong)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"cannot read the scenario file {p}: {exc.strerror or exc}.") from None
    except UnicodeDecodeError as exc:
        line = exc.object[:exc.start].count(b"\n") + 1
        raise GcsError(f"{p}: line {line} is not UTF-8 text (byte {exc.object[exc.start]:#04x}); "
                       "a scenario is a TOML file in UTF-8.") from None
    try:
        return parse_scenario(text, str(p))
    except (ScenarioError, ProblemError) as exc:
        raise GcsError(f"{str(exc).rstrip('.')}.") from None


def plan_scenario(scenario: ScenarioSpec, *, time_limit: float | None = None,
                  progress: Callable[[Any], None] | None = None) -> Plan:
    """The scenario's plan, whatever its status (the caller judges it); a search plan's summary goes
    to stderr."""
    try:
        plan = choose.plan(scenario.problem, scenario.search, time_limit=time_limit, progress=progress)
    except ProblemError as exc:
        raise GcsError(f"the scenario cannot be planned: {exc}.") from exc
    except SearchPlanError as exc:
        raise GcsError(f"the search cannot be planned: {exc}.") from exc
    if scenario.search is not None:
        print(_search_summary(plan), file=sys.stderr)
    return with_scenario_area(plan, scenario.problem)


def with_scenario_area(plan: Plan, problem: Problem) -> Plan:
    """The plan carrying the scenario's bounds, bases and waypoint tolerance, so a mission made from
    plan.json later has the same geofence, rally points and acceptance radii as one made now."""
    return dataclasses.replace(
        plan, bounds=problem.bounds,
        bases=tuple((float(u.base[0]), float(u.base[1])) for u in problem.uavs if u.base is not None),
        waypoint_tolerance=float(problem.planner.waypoint_tolerance))


def _search_summary(plan: Plan) -> str:
    e, c = plan.extra, plan.extra["coverage"]
    # The leading newline ends a progress line left on stderr.
    return (f"\nsearch {e['pattern']} by {e['planner_used']}: plan {e['plan_time_s']:.1f} s + flight "
            f"{e['flight_time_s']:.0f} s, coverage {100 * c['fraction']:.2f} %, overlap "
            f"{100 * c['overlap_fraction']:.1f} %" + "".join(f"\n  {n}" for n in e.get("notes", ())))
