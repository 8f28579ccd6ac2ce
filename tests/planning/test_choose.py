"""The planner a scenario gets: the MILP for a plain one, the search planner for a [search] one."""

from pathlib import Path

from planning import choose
from planning.problem import PlannerSettings, Problem, Uav, Vehicle
from planning.scenario_spec import parse_scenario
from planning.site import Home

SCENARIOS = Path(__file__).parents[2] / "scenarios"
# Straight to a goal 200 m north: a MILP of ten steps, solved in well under a second.
PLAIN = Problem(home=Home(lat=67.28, lon=14.40, alt=0.0), vehicle=Vehicle(v_min=0.0, f_max=3.0),
                planner=PlannerSettings(dt=3.0, horizon=30.0),
                uavs=(Uav(name="uav1", start=(0.0, 0.0, 10.0, 0.0), goal=(200.0, 0.0)),))


def test_a_plain_scenario_is_solved_by_the_milp():
    plan = choose.plan(PLAIN, None, time_limit=10.0)
    assert plan.status in ("optimal", "feasible") and "pattern" not in plan.extra
    assert plan.bound is not None  # a MILP proves a bound; the search patterns carry none
    assert any(abs(s.x - 200.0) <= PLAIN.planner.waypoint_tolerance and abs(s.y) <= 5.0
               for s in plan.uavs[0].samples)


def test_a_search_scenario_is_flown_by_the_search_planner():
    spec = parse_scenario((SCENARIOS / "search_spiral.toml").read_text(), "spiral.toml")
    plan = choose.plan(spec.problem, spec.search)
    assert plan.extra["pattern"] == "spiral" and plan.extra["coverage"]["fraction"] >= 0.99
    assert plan.safe and plan.bound is None  # no MILP behind a spiral
