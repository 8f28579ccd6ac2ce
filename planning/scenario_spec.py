"""A whole scenario as typed values: the Problem, the [search] spec when there is one, and the raw
tables for the keys the ground station and the simulator read themselves ([[uav]] connect/sysid,
[radar]).

Pure: TOML text in, values out; reading the file is the caller's business.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planning.problem import Problem
from planning.radar_spec import RadarSpec, RadarSpecError, parse_radar
from planning.scenario_reader import field_error, load_scenario_tables, problem_from_tables
from planning.search.spec import SearchSpec, SearchSpecError, parse_search


@dataclass(frozen=True, kw_only=True)
class ScenarioSpec:
    problem: Problem
    search: SearchSpec | None = None  # a [search] table: the search planner flies it
    radar: RadarSpec | None = None  # a [radar] table: the simulator's sensor
    tables: dict[str, Any] = field(default_factory=dict)  # the TOML as parsed
    source: str = "<scenario>"  # the file it came from, for messages


def parse_scenario(text: str, source: str = "<scenario>") -> ScenarioSpec:
    """Parse once and check every table the planners read; ScenarioError names the file line and
    field (`source:line: table[index].field: message`)."""
    tables = load_scenario_tables(text, source)
    problem = problem_from_tables(tables, text=text, source=source)
    parsed: dict[str, Any] = {}
    readers = (("search", parse_search, SearchSpecError), ("radar", parse_radar, RadarSpecError))
    for name, parse, error in readers:
        if name in tables:
            try:
                parsed[name] = parse(tables[name])
            except error as exc:
                raise field_error(text, source, name, exc.field or None, exc.message) from exc
    search, radar = parsed.get("search"), parsed.get("radar")
    return ScenarioSpec(problem=problem, search=search, radar=radar, tables=tables, source=source)
