import math
from pathlib import Path

import pytest

from planning.scenario_reader import ScenarioError
from planning.scenario_spec import parse_scenario
from planning.search.plan_search import plan_search

SCENARIOS = sorted((Path(__file__).parents[3] / "scenarios").glob("search_*.toml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_search_scenario_plans_with_a_certificate(path):
    scenario = parse_scenario(path.read_text(encoding="utf-8"), path.name)
    problem, spec = scenario.problem, scenario.search
    assert spec is not None
    plan = plan_search(problem, spec)  # no MILP solver given: the heuristic / pattern planner
    cov = plan.extra["coverage"]
    assert cov["area_m2"] > 0
    assert cov["fraction"] >= (0.85 if spec.pattern == "sector" else 0.95)
    veh = problem.vehicle
    for u, p in zip(problem.uavs, plan.uavs, strict=True):
        assert (round(p.samples[-1].x, 6), round(p.samples[-1].y, 6)) == u.base
        assert p.samples[0].t == 0.0 or p.samples[0].t > 0  # held UAVs start later, never earlier
        # Flyable: speed within v_max; force (turn plus speed change, each <= f_max) well bounded.
        assert max(math.hypot(s.vx, s.vy) for s in p.samples) <= veh.v_max + 1e-6
        assert max(math.hypot(s.fx, s.fy) for s in p.samples) <= 1.05 * veh.f_max


def test_search_errors_name_field_and_line():
    text = (SCENARIOS[0]).read_text().replace("camera_range = 100.0", "camera_range = -1.0", 1)
    assert "camera_range = -1.0" in text
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith("camera_range"))
    with pytest.raises(ScenarioError, match=rf"x.toml:{line}: search.camera_range: must be > 0 m"):
        parse_scenario(text, "x.toml")


def test_a_missing_search_field_points_at_the_search_header():
    text = SCENARIOS[0].read_text().replace("camera_range = 100.0\n", "", 1)
    assert "camera_range" not in text
    line = text.splitlines().index("[search]") + 1
    with pytest.raises(ScenarioError, match=rf"^x\.toml:{line}: search\.camera_range: missing"):
        parse_scenario(text, "x.toml")
