import json
import re

import pytest

import planning.plan as plan_module
from planning.plan import Plan, PlannedObstacle, PlanStatus, Sample, UavPath, Visit
from planning.site import Bounds, Home


def test_plan_json_round_trip_keeps_every_field_and_extras():
    plan = Plan(
        status="optimal", objective=1.5, bound=1.5, mip_gap=0.0, solve_time_s=0.2, dt=3.0,
        home=Home(lat=67.28, lon=14.4, alt=0.0), altitude=100.0,
        uavs=(UavPath(name="uav1", samples=(Sample(t=0, x=0, y=0, vx=4, vy=4),
                                            Sample(t=3, x=12, y=12, vx=4, vy=4, fx=0.1)),
                      visits=(Visit(waypoint=0, index=1),), arrival_index=1),),
        obstacles=(PlannedObstacle(polygon=((0, 0), (1, 0), (1, 1)),
                                   planned_polygon=((0, 0), (2, 0), (2, 2))),),
        safe=True, extra={"coverage": {"fraction": 0.99}},
    )
    back = Plan.from_json(plan.to_json())
    assert back == plan
    assert plan.to_dict()["coverage"] == {"fraction": 0.99}


def _plan(**kw) -> Plan:
    return Plan(status="optimal", objective=1.0, bound=1.0, mip_gap=0.0, solve_time_s=0.1, dt=3.0,
                home=Home(lat=63.4, lon=10.4, alt=0.0), altitude=50.0,
                uavs=(UavPath(name="uav1", samples=(Sample(t=0, x=0, y=0, vx=0, vy=0),)),), **kw)


def test_the_scenarios_bounds_bases_and_tolerance_round_trip_and_are_documented_fields():
    plan = _plan(bounds=Bounds(x_min=-100.0, y_min=-50.0, x_max=900.0, y_max=400.0),
                 bases=((0.0, 0.0), (400.0, 10.5)), waypoint_tolerance=4.0)
    d = json.loads(plan.to_json())
    assert d["bounds"] == {"x_min": -100.0, "y_min": -50.0, "x_max": 900.0, "y_max": 400.0}
    assert d["bases"] == [[0.0, 0.0], [400.0, 10.5]] and d["waypoint_tolerance"] == 4.0
    back = Plan.from_json(plan.to_json())
    assert back == plan and back.extra == {}
    assert back.bounds.corners() == ((-100.0, -50.0), (900.0, -50.0), (900.0, 400.0), (-100.0, 400.0))
    for name in ("bounds", "bases", "waypoint_tolerance"):
        assert f"`{name}`" in plan_module.__doc__


def test_a_plan_json_written_before_the_scenario_fields_still_loads_as_not_known():
    d = json.loads(_plan().to_json())
    for name in ("bounds", "bases", "waypoint_tolerance"):
        del d[name]
    back = Plan.from_dict(d)
    assert back.bounds is None and back.bases is None and back.waypoint_tolerance is None
    assert back == _plan()


@pytest.mark.parametrize(("field", "value", "message"), [
    ("bounds", {"x_min": 0, "y_min": 0, "x_max": 10}, "exactly x_min, y_min, x_max and y_max"),
    ("bounds", {"x_min": 5, "y_min": 0, "x_max": 1, "y_max": 3}, "x_min < x_max"),
    ("bounds", {"x_min": "a", "y_min": 0, "x_max": 1, "y_max": 3}, "bounds.x_min: must be a finite number"),
    ("bases", [[0, 0], [1]], "bases must be null or a list of [x, y] pairs"),
    ("waypoint_tolerance", -1, "waypoint_tolerance must be null or a number"),
])
def test_a_bad_scenario_field_in_plan_json_is_refused_naming_it(field, value, message):
    d = json.loads(_plan().to_json())
    d[field] = value
    with pytest.raises(ValueError, match=re.escape(message)):
        Plan.from_dict(d)


def test_a_plans_status_is_a_plan_status_kept_in_json_as_its_word():
    plan = _plan()
    assert plan.status is PlanStatus.OPTIMAL and plan.status.usable
    assert json.loads(plan.to_json())["status"] == "optimal"
    assert Plan.from_json(plan.to_json()).status is PlanStatus.OPTIMAL
    assert not PlanStatus("no_solution").usable and not PlanStatus.INFEASIBLE.usable
    assert PlanStatus.FEASIBLE.usable
    with pytest.raises(ValueError, match="bogus"):
        _plan().__class__(**{**_plan().__dict__, "status": "bogus"})
