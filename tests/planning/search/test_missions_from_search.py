"""Search plans become missions, and the thinned mission the autopilot flies still sees the area."""

from pathlib import Path

import pytest

from missions.convert import plan_to_all_missions
from planning.plan import UavPath
from planning.scenario_spec import parse_scenario
from planning.search.coverage import certify
from planning.search.plan_search import plan_search

SCENARIOS = Path(__file__).parents[3] / "scenarios"


@pytest.mark.parametrize("name", ["search_spiral", "search_thesis_case4", "search_creeping_line"])
def test_thinned_mission_keeps_coverage(name):
    scenario = parse_scenario((SCENARIOS / f"{name}.toml").read_text(encoding="utf-8"), name)
    problem, spec = scenario.problem, scenario.search
    assert spec is not None
    plan = plan_search(problem, spec)
    missions = plan_to_all_missions(plan)
    assert set(missions) == {u.name for u in plan.uavs}
    flown = []
    for u in plan.uavs:
        m = missions[u.name]
        assert len(m.items) >= 3
        kept = [u.samples[0]] + [u.samples[k] for k in m.kept_samples]
        assert len(kept) < len(u.samples)  # thinned
        flown.append(UavPath(name=u.name, samples=tuple(kept)))
    full = plan.extra["coverage"]["fraction"]
    assert certify(flown, spec.area, spec.camera_range).fraction >= full - 0.01
