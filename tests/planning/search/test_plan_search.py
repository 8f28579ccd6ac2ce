import math

import pytest

from planning.plan import Plan
from planning.search.plan_search import SearchPlanError, closest_approach, plan_search
from planning.search.spec import parse_search
from tests.planning.search.conftest import make_problem

THESIS = {"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 178.0, "planner": "heuristic"}


def test_two_uav_heuristic_lawnmower_visits_all_and_returns(two_uavs):
    spec = parse_search(THESIS)
    plan = plan_search(two_uavs, spec)
    n = len(plan.extra["search_waypoints"])
    visited = sorted(v.waypoint for u in plan.uavs for v in u.visits)
    assert visited == list(range(n))
    for u, p in zip(two_uavs.uavs, plan.uavs, strict=True):
        assert math.dist((p.samples[-1].x, p.samples[-1].y), u.base) < 1e-6
        assert math.hypot(p.samples[-1].vx, p.samples[-1].vy) < 1e-6  # landed
        assert all(math.hypot(s.vx, s.vy) <= 20.0 + 1e-6 for s in p.samples)
    assert closest_approach(plan.uavs) >= two_uavs.planner.separation
    assert plan.extra["planner_used"] == "heuristic"
    cov = plan.extra["coverage"]
    assert cov["fraction"] >= 0.99 and 0 <= cov["overlap_fraction"] < 1
    assert cov["first_seen_s"] <= cov["last_seen_s"] <= plan.extra["flight_time_s"]
    # The certificate travels in plan.json.
    again = Plan.from_json(plan.to_json())
    assert again.extra["coverage"] == cov and again.extra["pattern"] == "lawnmower"


def test_two_uavs_finish_sooner(one_uav, two_uavs):
    spec = parse_search(THESIS)
    t1 = plan_search(one_uav, spec).extra["flight_time_s"]
    t2 = plan_search(two_uavs, spec).extra["flight_time_s"]
    assert t2 < 0.7 * t1


def test_slow_turns_are_explained_or_refused():
    spec = parse_search(THESIS)
    plan = plan_search(make_problem((0.0, 0.0), f_max=1.5), spec)  # R = 747 m at 20 m/s
    assert any("turn radius 747 m at 20 m/s exceeds lane spacing 285 m" in n for n in plan.extra["notes"])
    with pytest.raises(SearchPlanError, match="below the minimum airspeed"):
        plan_search(make_problem((0.0, 0.0), f_max=0.2), spec)
