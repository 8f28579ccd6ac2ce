"""A steady wind ([wind] speed, from_deg): the MILP's speed limits hold for the airspeed, the
mission commands airspeeds, and the tracking model drifts with the air."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from missions.commands import MAV_CMD_DO_CHANGE_SPEED
from missions.convert import ConvertOptions, plan_to_missions
from planning.choose import plan as plan_scenario
from planning.milp.motion import directions
from planning.plan import Plan
from planning.scenario_reader import ScenarioError
from planning.scenario_spec import parse_scenario
from planning.tracking import Guidance, Leg, fly

SCENARIO = """[home]
lat = 63.0
lon = 10.0
[vehicle]
v_max = 24.0
v_min = 16.0
f_max = 16.0
[planner]
dt = 3.0
cost = "time"
time_limit = 20.0
{wind}
[[uav]]
start = [0.0, 0.0, 20.0, 0.0]
goal = [1200.0, 0.0]
[[obstacle]]
at = [600.0, 30.0]
half_size = 80.0
"""


def wind_table(speed: float, from_deg: float) -> str:
    return f"[wind]\nspeed = {speed}\nfrom_deg = {from_deg}"


def test_the_wind_blows_from_where_it_says_and_a_bad_one_is_named_with_its_line():
    north = parse_scenario(SCENARIO.format(wind=wind_table(8.0, 0.0)), "s.toml").problem.wind
    assert np.allclose(north.velocity, (-8.0, 0.0))  # from the north: the air moves south
    west = parse_scenario(SCENARIO.format(wind=wind_table(5.0, 270.0)), "s.toml").problem.wind
    assert np.allclose(west.velocity, (0.0, 5.0))
    with pytest.raises(ScenarioError, match=r"s.toml:\d+: wind.speed: 30 m/s is not below vehicle.v_max"):
        parse_scenario(SCENARIO.format(wind=wind_table(30.0, 0.0)), "s.toml")
    with pytest.raises(ScenarioError, match="wind.from_deg"):
        parse_scenario(SCENARIO.format(wind=wind_table(5.0, 400.0)), "s.toml")
    with pytest.raises(ScenarioError, match="wind"):
        parse_scenario(SCENARIO.format(wind="[wind]\nspeed = 5.0\ndirection = 10.0"), "s.toml")


def _plan(speed: float, from_deg: float) -> tuple[Plan, np.ndarray]:
    problem = parse_scenario(SCENARIO.format(wind=wind_table(speed, from_deg)), "s.toml").problem
    return plan_scenario(problem), np.array(problem.wind.velocity)


@pytest.mark.parametrize("from_deg", [0.0, 180.0, 90.0, 225.0])
def test_the_airspeed_not_the_ground_speed_stays_within_the_limits(from_deg):
    plan, wind = _plan(8.0, from_deg)
    assert plan.status in ("optimal", "feasible") and plan.safe
    assert plan.wind == pytest.approx(tuple(wind))
    d = directions(10)
    s = plan.uavs[0].samples
    arrival = plan.uavs[0].arrival_index
    for q in s[1:arrival + 1]:
        air = np.array([q.vx, q.vy]) - wind
        assert (d @ air).max() <= 24.0 + 1e-6  # the speed polygon, on the airspeed
        assert (d @ air).max() >= 16.0 - 1e-6  # the minimum speed, likewise
    ground = [math.hypot(q.vx, q.vy) for q in s[1:arrival + 1]]
    if from_deg == 180.0:  # with the wind behind, faster over the ground than the vehicle's v_max
        assert max(ground) > 24.0 / math.cos(math.pi / 10)


def test_a_headwind_takes_longer_than_calm_air_and_a_tailwind_less():
    def arrival_s(speed: float, from_deg: float) -> float:
        plan, _ = _plan(speed, from_deg)
        return plan.uavs[0].samples[plan.uavs[0].arrival_index].t

    calm, head, tail = arrival_s(0.0, 0.0), arrival_s(8.0, 0.0), arrival_s(8.0, 180.0)
    # 1200 m at about 24 m/s of airspeed: 16 m/s over the ground upwind, 32 downwind
    assert head > calm + 15.0 and tail < calm - 9.0


def test_the_plan_keeps_its_wind_through_json_and_the_mission_commands_airspeed():
    plan, wind = _plan(8.0, 0.0)  # a headwind: ground speed about 16, airspeed about 24
    again = Plan.from_json(plan.to_json())
    assert again.wind == pytest.approx(plan.wind)
    m = plan_to_missions(again, options=ConvertOptions(autopilot="ardupilot"))
    speeds = [it.param2 for it in m.items if it.command == MAV_CMD_DO_CHANGE_SPEED]
    assert speeds and min(speeds) > 20.0  # the airspeed it must hold, not the 15-17 m/s over the ground


def test_the_tracking_model_crabs_into_a_crosswind_and_holds_the_leg():
    legs = [Leg((2000.0, 0.0))]
    calm = fly(legs, (0.0, 0.0), 0.0, 22.0, Guidance.arduplane())
    windy = fly(legs, (0.0, 0.0), 0.0, 22.0, Guidance.arduplane(), wind=(0.0, 8.0))  # from the west
    assert np.abs(calm.points[:, 1]).max() < 1.0
    # blown east at first, then back on the leg: L1 steers by the ground track
    assert windy.points[:, 1].max() > 5.0 and abs(windy.points[-1, 1]) < 3.0
    assert windy.reached == [len(windy.points) - 1]
    # a headwind makes the same leg take longer
    head = fly(legs, (0.0, 0.0), 0.0, 22.0, Guidance.arduplane(), wind=(-8.0, 0.0))
    assert head.times[-1] > calm.times[-1] * 1.4


def test_a_tailwind_lengthens_the_planned_climb_out_and_a_crosswind_widens_its_corridor():
    from planning.launch import climb_length, corridor, make_launch

    text = SCENARIO.replace("start = [0.0, 0.0, 20.0, 0.0]", "start = [0.0, 0.0, 0.0, 0.0]")
    text = text.replace("[planner]", "[launch]\naltitude = 60.0\n[planner]")
    text = text.replace("[home]\n", "[home]\nheading = 0.0\n")
    calm = parse_scenario(text.format(wind=""), "s.toml").problem
    behind = parse_scenario(text.format(wind=wind_table(8.0, 180.0)), "s.toml").problem
    across = parse_scenario(text.format(wind=wind_table(8.0, 90.0)), "s.toml").problem
    into = parse_scenario(text.format(wind=wind_table(8.0, 0.0)), "s.toml").problem
    model = calm.launch
    base = climb_length(calm, model, 60.0, 0.0)
    # measured on ArduPlane 4.7 to 60 m: 213 m calm, 239 m with 8 m/s behind; planned longer, so
    # that the waypoint at its end is never behind the plane when the take-off ends
    assert climb_length(behind, model, 60.0, 0.0) == pytest.approx(base + 8.0 * model.wind_s)
    assert climb_length(behind, model, 60.0, 0.0) > 239.0
    assert climb_length(into, model, 60.0, 0.0) == pytest.approx(base)  # shorter is flown on straight
    assert climb_length(across, model, 60.0, 0.0) == pytest.approx(base, abs=1e-9)
    assert corridor(across, model, 0.0) == pytest.approx(model.lateral + 8.0 * model.wind_s)  # 27 m measured
    assert corridor(calm, model, 0.0) == model.lateral
    # the plan leaves the climb-out at the ground speed the wind gives the climb airspeed
    _, up = make_launch(into, into.uavs[0], 0.0, 60.0, model)
    _, down = make_launch(behind, behind.uavs[0], 0.0, 60.0, model)
    assert down.start[2] - up.start[2] == pytest.approx(16.0)


def test_a_plane_flying_upwind_slower_than_v_min_over_the_ground_is_airborne_not_taking_off():
    from planning.launch import launches_needed, on_ground

    text = SCENARIO.replace("[home]\n", "[home]\nheading = 0.0\n")
    problem = parse_scenario(text.format(wind=wind_table(8.0, 0.0)), "s.toml").problem
    upwind = dataclasses.replace(problem.uavs[0], start=(0.0, 0.0, 14.0, 0.0))  # 22 m/s of airspeed
    at_rest = dataclasses.replace(problem.uavs[0], start=(0.0, 0.0, 0.0, 0.0))  # 8 m/s of it
    assert not on_ground(upwind, problem) and on_ground(at_rest, problem)
    assert launches_needed(dataclasses.replace(problem, uavs=(upwind,))) == []
