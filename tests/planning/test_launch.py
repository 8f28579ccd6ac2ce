"""The take-off's climb-out along the launch heading is the plan's first leg, and is checked."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import LineString, Polygon

from missions.commands import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from missions.convert import ConvertOptions, plan_to_missions
from missions.items import MissionItem
from planning.choose import plan
from planning.geodesy import LocalFrame
from planning.launch import LaunchError, climb_samples, launch_lines, make_launch
from planning.problem import LaunchModel, ProblemError
from planning.scenario_reader import ScenarioError
from planning.scenario_spec import parse_scenario

# A plane whose planner turn is about what ArduPlane flies at a 30 degree bank (2.8 kg, 16 N).
BASE = """
[home]
lat = 63.43
lon = 10.39
{home_extra}
[vehicle]
altitude = 100.0
f_max = 16.0
v_max = 22.0
[planner]
cost = "time"
time_limit = 20
[[uav]]
name = "u"
start = [0, 0, 0, 0]
goal = {goal}
{uav_extra}
{obstacles}
"""
RUNWAY_BLOCK = """
[[obstacle]]
name = "mast"
corners = [250, -60, 350, 60]
"""


def scenario(home_extra: str = "heading = 0.0", goal: str = "[200, 700]", obstacles: str = RUNWAY_BLOCK,
             uav_extra: str = ""):
    return parse_scenario(BASE.format(home_extra=home_extra, goal=goal, obstacles=obstacles,
                                      uav_extra=uav_extra))


def climb_line(p, launch):
    return LineString([launch["start"], launch["end"]])


def test_climb_out_is_the_plans_first_leg_and_is_lowered_to_clear_the_runway_obstacle():
    sc = scenario()
    p = plan(sc.problem, time_limit=20)
    assert p.status in ("optimal", "feasible") and p.safe, p.extra.get("safety")
    (launch,) = p.extra["launch"]
    # The mission altitude's climb-out (55 m + 100 / 0.36 = 333 m) would run into the mast at 250 m.
    assert LaunchModel().length(100.0) > 250.0
    assert launch["altitude_m"] < 100.0
    assert launch["length_m"] < 250.0 - 5.0
    mast = Polygon(sc.problem.obstacles[0].polygon)
    assert climb_line(p, launch).distance(mast) >= 5.0
    samples = p.uavs[0].samples
    # rest at home, then straight north along the heading up to the climb-out's end
    assert (samples[0].x, samples[0].y, samples[0].vx, samples[0].vy) == (0.0, 0.0, 0.0, 0.0)
    for s in samples[1:launch["steps"] + 1]:
        assert abs(s.y) < 1e-9 and s.vy == pytest.approx(0.0, abs=1e-9) and s.vx >= 0.0
    end = samples[launch["steps"]]
    assert (end.x, end.y) == pytest.approx(tuple(launch["end"]), abs=1e-6)
    assert [s.t for s in samples] == pytest.approx([k * p.dt for k in range(len(samples))])
    # the arrival time counts from standstill on the runway
    assert p.extra["arrival_time_s"][0] == p.uavs[0].arrival_index * p.dt
    assert p.uavs[0].arrival_index > launch["steps"]
    assert launch_lines(p) == [f"u: takes off along 000 deg to {launch['altitude_m']:g} m, "
                               f"{launch['length_m']:.0f} m of climb-out before its first turn"]


def test_a_climb_out_that_no_altitude_clears_is_refused_with_the_obstacle_and_a_heading_that_works():
    near = """
[[obstacle]]
name = "hangar"
corners = [60, -40, 140, 40]
"""
    sc = scenario(obstacles=near)
    with pytest.raises(LaunchError) as err:
        plan(sc.problem, time_limit=5)
    text = str(err.value)
    assert "obstacle 'hangar'" in text and "along 000 deg" in text and "lowest take-off altitude" in text
    hinted = float(text.split("headings that clear it: ")[1].split(" deg")[0])
    assert 20.0 <= abs((hinted + 180.0) % 360.0 - 180.0) < 90.0  # the nearest ones just miss it
    turned = scenario(home_extra=f"heading = {hinted:g}", obstacles=near, goal="[0, 700]" if hinted < 180
                      else "[0, -700]")
    p = plan(turned.problem, time_limit=20)
    assert p.safe and p.extra["launch"][0]["heading_deg"] == hinted


def test_without_a_heading_the_plan_starts_where_it_stands_as_before():
    sc = scenario(home_extra="", obstacles="")
    p = plan(sc.problem, time_limit=10)
    assert "launch" not in p.extra and p.safe


def test_a_uav_heading_overrides_the_homes():
    sc = scenario(home_extra="heading = 0.0", obstacles="", uav_extra="heading = 90.0")
    p = plan(sc.problem, time_limit=20)
    (launch,) = p.extra["launch"]
    assert launch["heading_deg"] == 90.0
    assert launch["end"][0] == pytest.approx(0.0, abs=1e-6) and launch["end"][1] > 100.0


def test_an_airborne_start_gets_no_launch():
    sc = parse_scenario(BASE.format(home_extra="heading = 0.0", goal="[200, 700]", obstacles="",
                                    uav_extra="").replace("start = [0, 0, 0, 0]", "start = [0, 0, 18, 0]"))
    p = plan(sc.problem, time_limit=10)
    assert "launch" not in p.extra


@pytest.mark.parametrize(("text", "needle"), [
    ("heading = 360.0", "home.heading: must be in degrees true"),
    ("heading = \"north\"", "home.heading: must be a number"),
])
def test_bad_headings_are_named_with_their_line(text, needle):
    with pytest.raises(ScenarioError) as err:
        scenario(home_extra=text)
    assert needle in str(err.value) and ":5:" in str(err.value)


def test_launch_table_is_checked():
    with pytest.raises(ScenarioError, match=r"launch.climb_gradient: must be at most 1"):
        parse_scenario(BASE.format(home_extra="", goal="[0, 700]", obstacles="", uav_extra="")
                       + "[launch]\nclimb_gradient = 2.0\n")
    with pytest.raises(ScenarioError, match=r"launch.runway: unknown key"):
        parse_scenario(BASE.format(home_extra="", goal="[0, 700]", obstacles="", uav_extra="")
                       + "[launch]\nrunway = 2.0\n")
    sc = parse_scenario(BASE.format(home_extra="", goal="[0, 700]", obstacles="", uav_extra="")
                        + "[launch]\nground_roll = 80.0\nmin_altitude = 30.0\n")
    assert sc.problem.launch.ground_roll == 80.0 and sc.problem.launch.min_altitude == 30.0
    with pytest.raises(ProblemError):
        LaunchModel(climb_speed=0.0)


def test_two_take_offs_from_one_runway_are_refused_not_planned_into_each_other():
    text = BASE.format(home_extra="heading = 0.0", goal="[200, 700]", obstacles="", uav_extra="")
    text += "[[uav]]\nname = \"v\"\nstart = [0, 0, 0, 0]\ngoal = [300, -700]\n"
    with pytest.raises(ProblemError, match="takes off from where 'u' does"):
        plan(parse_scenario(text).problem, time_limit=5)


def test_climb_samples_start_at_rest_and_end_at_the_climb_out_end_with_the_plans_speed():
    sc = scenario(obstacles="")
    for altitude in (20.0, 55.0, 100.0):
        launch, airborne = make_launch(sc.problem, sc.problem.uavs[0], 30.0, altitude, LaunchModel())
        speed = math.hypot(airborne.start[2], airborne.start[3])
        samples = climb_samples(launch, speed, 3.0)
        assert len(samples) == launch.steps and samples[0].x == 0.0 and samples[0].vx == 0.0
        along = [math.hypot(s.x, s.y) for s in samples] + [launch.length]
        assert along == sorted(along)  # never backwards
        # the last climb sample's next step reaches the end at the climb speed: average speed in range
        assert (launch.length - along[-2]) / 3.0 <= speed + 1e-9
        assert math.degrees(math.atan2(airborne.start[3], airborne.start[2])) == pytest.approx(30.0)
        assert launch.steps * 3.0 >= LaunchModel().duration(altitude) - 1e-9


def test_the_mission_takes_off_to_the_planned_altitude_and_flies_to_the_climb_outs_end_first():
    sc = scenario()
    p = plan(sc.problem, time_limit=20)
    (launch,) = p.extra["launch"]
    frame = LocalFrame(p.home.lat, p.home.lon, p.home.alt)
    for autopilot in ("ardupilot", "px4"):
        m = plan_to_missions(p, options=ConvertOptions(autopilot=autopilot))
        items = [MissionItem.from_raw(i) for i in m.items]
        takeoff = next(i for i in items if i.command == MAV_CMD_NAV_TAKEOFF)
        assert takeoff.alt_m == pytest.approx(launch["altitude_m"])
        end = pytest.approx(tuple(launch["end"]), abs=0.05)
        assert frame.point_to_local(takeoff.lat_deg, takeoff.lon_deg) == end
        first_wp = next(i for i in items if i.command == MAV_CMD_NAV_WAYPOINT and i.frame != 0)
        assert frame.point_to_local(first_wp.lat_deg, first_wp.lon_deg) == end
        assert m.sample_of_seq[items.index(takeoff)] == launch["steps"]
