"""A mission checked as ArduPlane's guidance flies it: an obstacle just past a sharp corner, clear
of the plan's straight lines, is entered by the predicted track; one farther out is not."""

from __future__ import annotations

import math

import pytest

from gcs.flight import FlightError
from gcs.flight.as_flown_check import check_as_flown
from missions.as_flown import as_flown
from missions.items import MissionSet, RawItem
from planning.geodesy import LocalFrame
from planning.plan import Plan, PlannedObstacle, Sample, UavPath
from planning.site import Home

HOME = Home(lat=63.43, lon=10.39, alt=0.0)
CORNER, AFTER = (800.0, 0.0), (800.0, 800.0)  # north, then a right angle east


def _plan(obstacle_north: float) -> Plan:
    samples = tuple(Sample(t=3.0 * k, x=min(66.0 * k, 800.0), y=max(0.0, 66.0 * k - 800.0), vx=22.0 if
                           66.0 * k < 800 else 0.0, vy=0.0 if 66.0 * k < 800 else 22.0) for k in range(25))
    # a square 60 m wide straddling the line of the first leg, beyond the corner
    n = obstacle_north
    square = ((n, -30.0), (n + 60.0, -30.0), (n + 60.0, 30.0), (n, 30.0))
    return Plan(status="optimal", objective=0.0, bound=0.0, mip_gap=0.0, solve_time_s=0.0, dt=3.0,
                home=HOME, altitude=100.0, uavs=(UavPath(name="uav1", samples=samples),),
                obstacles=(PlannedObstacle(polygon=square, planned_polygon=square),), safe=True)


def _mission() -> tuple[RawItem, ...]:
    frame = LocalFrame(HOME.lat, HOME.lon, HOME.alt)
    out = [RawItem(seq=0, frame=0, command=16, x=int(HOME.lat * 1e7), y=int(HOME.lon * 1e7), z=0.0)]
    for seq, (n, e) in enumerate((CORNER, AFTER), start=1):
        lat, lon = frame.point_to_geodetic(n, e)
        out.append(RawItem(seq=seq, frame=3, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=100.0,
                           param2=5.0))
    return tuple(out)


def test_an_obstacle_in_the_corners_overshoot_is_entered_as_flown():
    flown = as_flown(_plan(obstacle_north=815.0), "uav1", _mission())
    assert flown.entry is not None and flown.entry[0] == 0 and flown.entry[1] > 5.0
    assert "would enter obstacle 0" in flown.sentence()
    # the straight lines the plan certifies never reach it: it lies beyond the corner
    assert max(CORNER[0], AFTER[0]) < 815.0


def test_an_obstacle_beyond_the_overshoot_is_clear_and_the_clearance_is_said():
    flown = as_flown(_plan(obstacle_north=1000.0), "uav1", _mission())
    assert flown.entry is None and 50.0 < flown.clearance_m < 200.0
    assert math.isfinite(flown.clearance_m) and "keeps" in flown.sentence()


def test_plan_and_upload_refuses_a_mission_entering_an_obstacle_as_flown_and_suggests_room():
    said: list[str] = []
    with pytest.raises(FlightError) as caught:
        check_as_flown(_plan(815.0), "uav1", MissionSet(mission=_mission()), said.append, clearance=0.0)
    message = str(caught.value)
    assert "Nothing was uploaded to uav1" in message and "[planner] clearance = " in message
    check_as_flown(_plan(1000.0), "uav1", MissionSet(mission=_mission()), said.append, clearance=0.0)
    assert said and "keeps" in said[-1]


def test_plan_and_upload_plans_again_with_room_until_the_mission_clears_as_flown():
    from gcs.flight import UavTarget
    from gcs.flight.as_flown_check import room_to_fly
    from planning.scenario_spec import parse_scenario

    problem = parse_scenario(SCENARIO, "s.toml").problem
    asked: list[float] = []

    def replan(p):
        asked.append(p.planner.clearance)
        return _plan(obstacle_north=1000.0)  # with the room asked for, the corner clears

    said: list[str] = []
    target = UavTarget(index=0, name="uav1", connect="tcp:127.0.0.1:5760")
    out = room_to_fly(_plan(815.0), problem, [target], lambda p, t: MissionSet(mission=_mission()),
                      replan, said.append)
    assert len(asked) == 1 and asked[0] > problem.planner.clearance + 5.0
    assert out.extra["clearance_m"] == asked[0] and out.obstacles[0].polygon[0][0] == 1000.0
    assert any("Planning again with" in s for s in said)
    # a plan that clears at once is kept as it is
    assert room_to_fly(_plan(1000.0), problem, [target], lambda p, t: MissionSet(mission=_mission()),
                       replan, None).extra == {}



def test_when_no_plan_has_the_room_the_last_one_is_kept_and_then_refused():
    from gcs.flight import UavTarget
    from gcs.flight.as_flown_check import room_to_fly
    from planning.scenario_spec import parse_scenario

    problem = parse_scenario(SCENARIO, "s.toml").problem

    def replan(p):
        raise FlightError("No plan to fly: obstacle blocks the way.")

    said: list[str] = []
    target = UavTarget(index=0, name="uav1", connect="tcp:127.0.0.1:5760")
    first = _plan(815.0)
    out = room_to_fly(first, problem, [target], lambda p, t: MissionSet(mission=_mission()), replan,
                      said.append)
    assert out is first and any("there is no plan" in s for s in said)
    with pytest.raises(FlightError, match="would enter obstacle 0"):
        check_as_flown(out, "uav1", MissionSet(mission=_mission()), None, clearance=0.0)


SCENARIO = """
[home]
lat = 63.43
lon = 10.39
[[uav]]
name = "uav1"
start = [0.0, 0.0, 22.0, 0.0]
goal = [800.0, 800.0]
"""


def test_a_track_that_clears_by_less_than_the_model_error_is_planned_again_then_refused():
    from gcs.flight import UavTarget
    from gcs.flight.as_flown_check import room_to_fly
    from missions.as_flown import MODEL_ERROR_M
    from planning.scenario_spec import parse_scenario

    close = _plan(obstacle_north=870.0)  # predicted clear, by 16.9 m: the real track may be 18 m off
    flown = as_flown(close, "uav1", _mission())
    assert flown.entry is None and 0.0 < flown.clearance_m < MODEL_ERROR_M
    assert flown.shortfall() == pytest.approx(MODEL_ERROR_M - flown.clearance_m)
    problem = parse_scenario(SCENARIO, "s.toml").problem
    asked: list[float] = []

    def replan(p):
        asked.append(p.planner.clearance)
        return _plan(obstacle_north=880.0)

    target = UavTarget(index=0, name="uav1", connect="tcp:127.0.0.1:5760")
    out = room_to_fly(close, problem, [target], lambda p, t: MissionSet(mission=_mission()), replan, None)
    assert asked == [pytest.approx(problem.planner.clearance + flown.shortfall() + 5.0)]
    assert out.obstacles[0].polygon[0][0] == 880.0
    with pytest.raises(FlightError, match="closer than the 18 m the prediction may be off by") as caught:
        check_as_flown(close, "uav1", MissionSet(mission=_mission()), None, clearance=0.0)
    assert "[planner] clearance = 7 " in str(caught.value)


def test_more_room_that_flies_worse_keeps_the_plan_that_lacks_least():
    from gcs.flight import UavTarget
    from gcs.flight.as_flown_check import ROOM_REPLANS, room_to_fly
    from planning.scenario_spec import parse_scenario

    close = _plan(obstacle_north=870.0)  # 16.9 m as flown: 1.1 m short
    problem = parse_scenario(SCENARIO, "s.toml").problem
    asked: list[float] = []

    def replan(p):
        asked.append(p.planner.clearance)
        return _plan(obstacle_north=845.0)  # another way round, with a sharper turn: closer still

    said: list[str] = []
    target = UavTarget(index=0, name="uav1", connect="tcp:127.0.0.1:5760")
    out = room_to_fly(close, problem, [target], lambda p, t: MissionSet(mission=_mission()), replan,
                      said.append)
    assert len(asked) == ROOM_REPLANS and out is close
    assert "Keeping the plan that comes nearest" in said[-1]


def test_room_that_closes_the_way_is_halved_until_a_plan_exists():
    from gcs.flight import UavTarget
    from gcs.flight.as_flown_check import room_to_fly
    from planning.scenario_spec import parse_scenario

    problem = parse_scenario(SCENARIO, "s.toml").problem
    asked: list[float] = []

    def replan(p):
        asked.append(p.planner.clearance)
        if p.planner.clearance > 30.0:  # a gap 30 m wide each side: more closes it
            raise FlightError("No plan to fly: obstacle blocks the way.")
        return _plan(obstacle_north=1000.0)

    said: list[str] = []
    target = UavTarget(index=0, name="uav1", connect="tcp:127.0.0.1:5760")
    out = room_to_fly(_plan(815.0), problem, [target], lambda p, t: MissionSet(mission=_mission()), replan,
                      said.append)
    assert asked[0] > 30.0 and asked[-1] <= 30.0 and asked[1:] == sorted(asked[1:], reverse=True)
    assert out.obstacles[0].polygon[0][0] == 1000.0 and out.extra["clearance_m"] == asked[-1]
    assert any("trying" in s for s in said)
