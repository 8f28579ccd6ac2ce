"""One parse of a scenario's text gives the Problem and, for search missions, the checked [search] spec."""

from pathlib import Path

import pytest

from planning.scenario_reader import ScenarioError
from planning.scenario_spec import parse_scenario

SCENARIOS = Path(__file__).parents[2] / "scenarios"


def test_a_plain_scenario_has_no_search_spec_and_keeps_its_tables():
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text()
    spec = parse_scenario(text, "fig.toml")
    assert spec.search is None and spec.source == "fig.toml"
    assert spec.problem.uavs and spec.tables["uav"][0]["name"] == spec.problem.uavs[0].name


def test_a_search_scenario_carries_its_checked_spec():
    spec = parse_scenario((SCENARIOS / "search_spiral.toml").read_text(), "spiral.toml")
    assert spec.search is not None and spec.search.pattern == "spiral" and spec.search.radius == 400.0
    assert spec.problem.uavs[0].name == "uav1"


def test_a_bad_search_field_names_the_file_line_and_field():
    text = (SCENARIOS / "search_spiral.toml").read_text().replace("radius = 400.0", "radius = -4.0")
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.startswith("radius"))
    with pytest.raises(ScenarioError, match=rf"^s\.toml:{line}: search\.radius: "):
        parse_scenario(text, "s.toml")


def test_a_bad_problem_field_is_reported_before_the_search_table():
    text = (SCENARIOS / "search_spiral.toml").read_text().replace("mass = 2.8", "mass = -1.0")
    with pytest.raises(ScenarioError, match=r"s\.toml:\d+: vehicle\.mass: "):
        parse_scenario(text, "s.toml")


def test_a_search_key_where_the_table_belongs_names_its_line():
    text = (SCENARIOS / "search_spiral.toml").read_text()
    text = text[: text.index("[search]")] + text[text.index("[[uav]]"):]
    text = "# a search value, not a table\nsearch = 3\n" + text
    with pytest.raises(ScenarioError, match=r"^s\.toml:2: search: must be a table \[search\]$"):
        parse_scenario(text, "s.toml")
