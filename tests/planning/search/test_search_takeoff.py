"""A search from the ground starts with its take-off's climb-out, which is planned and checked."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from shapely.geometry import LineString, Point, Polygon

from missions.as_flown import as_flown
from missions.commands import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from missions.convert import plan_to_all_missions
from planning.choose import plan
from planning.launch import LaunchError
from planning.scenario_spec import parse_scenario

SCENARIOS = Path(__file__).parents[3] / "scenarios"


def scenario(name: str, heading: float | None, extra: str = ""):
    text = (SCENARIOS / f"{name}.toml").read_text(encoding="utf-8")
    if heading is not None:
        text = text.replace("alt = 0.0\n", f"alt = 0.0\nheading = {heading:g}\n", 1)
    return parse_scenario(text + extra, name)


def on_line(launch: dict) -> LineString:
    return LineString([launch["start"], launch["end"]])


@pytest.mark.parametrize("name, heading", [("search_spiral", 200.0), ("search_parallel_track", 270.0),
                                           ("search_thesis_case1", 135.0)])
def test_the_search_flies_its_climb_out_along_the_heading_and_turns_only_at_its_end(name, heading):
    sc = scenario(name, heading)
    p = plan(sc.problem, sc.search, time_limit=20)
    assert p.safe, p.extra.get("safety")
    launch = next(e for e in p.extra["launch"] if e["uav"] == "uav1")
    assert launch["heading_deg"] == heading and launch["length_m"] > 100.0
    path = p.uavs[0]
    steps = launch["steps"]
    line = on_line(launch)
    # from rest at the base, along the heading, up to the climb-out's end: no turn before it
    assert (path.samples[0].x, path.samples[0].y) == pytest.approx(launch["start"])
    for s in path.samples[:steps]:
        assert line.distance(Point(s.x, s.y)) < 0.5
        if math.hypot(s.vx, s.vy) > 0.5:
            assert math.degrees(math.atan2(s.vy, s.vx)) % 360.0 == pytest.approx(heading, abs=1.0)
    assert math.dist((path.samples[steps].x, path.samples[steps].y), launch["end"]) < 25.0
    assert any(f"takes off along {heading:03.0f} deg" in n for n in p.extra["notes"])
    assert p.extra["coverage"]["fraction"] > 0.99


def test_the_mission_takes_off_first_and_its_waypoints_begin_after_the_climb_out():
    sc = scenario("search_spiral", 200.0)
    p = plan(sc.problem, sc.search, time_limit=20)
    launch = p.extra["launch"][0]
    mission = plan_to_all_missions(p)["uav1"].items
    takeoff = next(it for it in mission if it.command == MAV_CMD_NAV_TAKEOFF)
    first_wp = next(it for it in mission if it.command == MAV_CMD_NAV_WAYPOINT and it.seq > takeoff.seq)
    assert takeoff.z == pytest.approx(launch["altitude_m"])
    # As the autopilot flies it, the track starts where the climb-out ends, on its heading.
    flown = as_flown(p, "uav1", mission)
    assert tuple(flown.track[0]) == pytest.approx(launch["end"], abs=1.0)
    assert first_wp.seq > takeoff.seq


def test_a_climb_out_across_a_known_obstacle_is_refused_with_the_obstacle_and_headings_that_clear_it():
    block = "\n[[obstacle]]\nname = \"hangar\"\ncorners = [-140, -40, -60, 40]\n"  # south of the base
    sc = scenario("search_spiral", 180.0, block)
    with pytest.raises(LaunchError) as err:
        plan(sc.problem, sc.search, time_limit=5)
    text = str(err.value)
    assert "obstacle 'hangar'" in text and "along 180 deg" in text and "headings that clear it" in text


def test_the_lawnmower_milp_is_skipped_for_a_take_off_and_says_so():
    sc = scenario("search_thesis_case1", 90.0)
    p = plan(sc.problem, sc.search, time_limit=20)
    assert p.extra["planner_used"] == "heuristic" and p.extra["launch"]
    assert any("does not plan a search's take-off yet" in n for n in p.extra["notes"])


def test_without_a_heading_a_search_starts_at_its_base_as_before():
    sc = scenario("search_spiral", None)
    p = plan(sc.problem, sc.search, time_limit=20)
    assert "launch" not in p.extra
    assert not any("takes off" in n for n in p.extra["notes"])


def test_the_climb_out_clears_an_obstacle_beside_the_runway():
    beside = "\n[[obstacle]]\nname = \"shed\"\ncorners = [-300, 60, -100, 140]\n"  # east of a south runway
    sc = scenario("search_spiral", 180.0, beside)
    p = plan(sc.problem, sc.search, time_limit=20)
    launch = p.extra["launch"][0]
    shed = Polygon(sc.problem.obstacles[0].polygon)
    track = LineString([(s.x, s.y) for s in p.uavs[0].samples])
    assert p.safe and not track.intersects(shed)
    assert on_line(launch).distance(shed) > 10.0
