from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from gcs.cli import main
from missions.convert import ConvertOptions, plan_to_missions
from missions.fence_rally import plan_fence_and_rally
from missions.formats import read_mission_file
from missions.items import raw_items_equal
from missions.vehicle_missions import uav_missions
from planning.geodesy import LocalFrame
from tests.missions.plans import path_along, plan_of, square

PLAN = plan_of(path_along([(0, 0), (200, 130), (400, 0), (600, 0)], arrival=True),
               obstacles=[square(200, 0, 60)])


@pytest.fixture()
def plan_json(tmp_path):
    path = tmp_path / "plan.json"
    path.write_text(PLAN.to_json())
    return path


def test_export_plan_writes_what_the_converter_gives(plan_json, tmp_path, capsys):
    out = tmp_path / "m.plan"
    assert main(["export", str(plan_json), "--format", "plan", "--out", str(out)]) == 0
    back = read_mission_file(out)
    expected = uav_missions(PLAN, "uav1", ConvertOptions()).mission_set
    assert raw_items_equal(expected.fence, plan_fence_and_rally(PLAN, home=PLAN.home).fence)
    for part in ("mission", "fence", "rally"):
        assert raw_items_equal(getattr(back, part), getattr(expected, part)), part
    assert len(back.fence) == 5 and len(back.rally) == 1  # obstacle polygon + return point; the base
    assert "waypoints kept" in capsys.readouterr().err


def test_export_waypoints_with_side_files_and_options(plan_json, tmp_path, capsys):
    out = tmp_path / "m.waypoints"
    assert main(["export", str(plan_json), "--out", str(out), "--no-thin", "--autopilot", "px4",
                 "--end", "loiter"]) == 0
    printed = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[1] for p in printed] == ["m.waypoints", "m.fence.waypoints", "m.rally.waypoints"]
    back = read_mission_file(out)
    expected = uav_missions(PLAN, "uav1", ConvertOptions(thin=False, autopilot="px4", end="loiter"))
    assert raw_items_equal(back.mission, expected.converted.items)
    assert len(back.fence) == 5 and len(back.rally) == 1


def test_export_geojson_and_kml(plan_json, tmp_path):
    assert main(["export", str(plan_json), "--format", "geojson", "--out", str(tmp_path / "m.geojson")]) == 0
    doc = json.loads((tmp_path / "m.geojson").read_text())
    kinds = {f["properties"]["kind"] for f in doc["features"]}
    assert {"path", "route", "mission_item", "obstacle", "fence_exclusion", "rally"} <= kinds
    assert main(["export", str(plan_json), "--out", str(tmp_path / "m.kml"), "--no-fence"]) == 0
    root = ET.parse(tmp_path / "m.kml").getroot()
    assert root.tag.endswith("kml") and "Geofence" not in (tmp_path / "m.kml").read_text()


def test_several_uavs_get_one_file_each_or_the_one_asked_for(tmp_path, capsys):
    a = path_along([(0, 0), (300, 0), (300, 200)], name="a", arrival=True)
    b = path_along([(0, 50), (300, 50), (300, -200)], name="uav/b", arrival=True)
    two = plan_of(a, b, obstacles=[square(150, 25, 10)])
    source = tmp_path / "two.json"
    source.write_text(two.to_json())
    assert main(["export", str(source), "--out", str(tmp_path / "x.plan")]) == 0
    printed = [p.rsplit("/", 1)[1] for p in capsys.readouterr().out.split()]
    assert printed == ["x-a.plan", "x-uav_b.plan"] and not (tmp_path / "x.plan").exists()
    ends = {"a": (a.samples[-1].x, a.samples[-1].y), "uav/b": (b.samples[-1].x, b.samples[-1].y)}
    for name, file in (("a", "x-a.plan"), ("uav/b", "x-uav_b.plan")):
        back = read_mission_file(tmp_path / file)
        assert raw_items_equal(back.mission, uav_missions(two, name, ConvertOptions()).converted.items), name
        other = [e for n, e in ends.items() if n != name]
        expected = plan_fence_and_rally(two, home=two.home, bases=[ends[name], *other])
        assert raw_items_equal(back.fence, expected.fence) and raw_items_equal(back.rally, expected.rally)
        assert back.fence[-1].command == 5000 and back.rally[0].x == back.fence[-1].x  # own base first
        assert len(back.rally) == 2  # every base is a rally point for every UAV
    assert main(["export", str(source), "--out", str(tmp_path / "one.waypoints"), "--uav", "uav/b"]) == 0
    assert raw_items_equal(read_mission_file(tmp_path / "one.waypoints").mission,
                           uav_missions(two, "uav/b", ConvertOptions()).converted.items)
    assert main(["export", str(source), "--out", str(tmp_path / "x.geojson")]) == 0
    uavs = {f["properties"].get("uav") for f in json.loads((tmp_path / "x.geojson").read_text())["features"]}
    assert {"a", "uav/b"} <= uavs


def test_a_search_plan_for_two_uavs_is_fenced_in_around_its_area(tmp_path, capsys):
    out = tmp_path / "track.waypoints"
    scenario = Path(__file__).parents[2] / "scenarios" / "search_parallel_track.toml"
    assert main(["export", str(scenario), "--out", str(out), "--fence-margin", "80"]) == 0
    names = sorted(p.rsplit("/", 1)[1] for p in capsys.readouterr().out.split())
    assert names == sorted(f"track-{u}{kind}.waypoints" for u in ("uav1", "uav2")
                           for kind in ("", ".fence", ".rally"))
    for uav, base in (("uav1", (0.0, 0.0)), ("uav2", (400.0, 0.0))):
        ms = read_mission_file(tmp_path / f"track-{uav}.waypoints")
        inclusion = [i for i in ms.fence if i.command == 5001]
        assert len(inclusion) == 4 and all(i.param1 == 4 for i in inclusion)
        home = ms.mission[0]
        frame = LocalFrame(home.lat_deg, home.lon_deg, home.z)
        ring = Polygon([frame.point_to_local(i.lat_deg, i.lon_deg) for i in inclusion])
        area = Polygon([(0, 100), (1200, 100), (1200, 700), (700, 700), (600, 400), (500, 700), (0, 700)])
        assert ring.buffer(-79.9).covers(area)  # the search area, 80 m in
        nav = [i for i in ms.mission[1:] if i.command in (16, 21, 22)]
        assert all(ring.buffer(-79.9).covers(Point(frame.point_to_local(i.lat_deg, i.lon_deg))) for i in nav)
        assert len(ms.rally) == 2
        assert np.allclose(frame.point_to_local(ms.rally[0].lat_deg, ms.rally[0].lon_deg), base, atol=0.05)


@pytest.mark.parametrize(("change", "args", "message"), [
    ({"safe": False}, [], "not marked safe"),
    ({"status": "infeasible", "uavs": ()}, [], "no path to fly"),
    ({}, ["--format", "plan"], "must be named *.plan"),
    ({}, ["--uav", "nobody"], "no UAV 'nobody'"),
])
def test_refusals_are_sentences_and_write_nothing(tmp_path, capsys, change, args, message):
    source = tmp_path / "p.json"
    source.write_text(dataclasses.replace(PLAN, **change).to_json())
    out = tmp_path / "out.waypoints"
    assert main(["export", str(source), "--out", str(out), *args]) == 1
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_an_unsafe_plan_can_be_looked_at_but_only_when_asked(tmp_path):
    source = tmp_path / "p.json"
    source.write_text(dataclasses.replace(PLAN, safe=False).to_json())
    assert main(["export", str(source), "--out", str(tmp_path / "look.kml"), "--allow-unsafe"]) == 0


def test_export_from_a_scenario_plans_first(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text("""
[home]
lat = 63.43
lon = 10.39
alt = 20.0

[planner]
dt = 3.0
horizon = 45.0
time_limit = 20.0

[[uav]]
name = "uav1"
start = [0.0, 0.0, 10.0, 0.0]
goal = [400.0, 0.0]

[[obstacle]]
at = [200.0, 0.0]
half_size = 40.0
""")
    out = tmp_path / "s.plan"
    assert main(["export", str(scenario), "--out", str(out)]) == 0
    ms = read_mission_file(out)
    assert ms.mission[1].command == 22 and len(ms.fence) == 4 and ms.rally == ()  # a goal is not a base


def test_a_search_scenario_is_planned_by_the_search_planner(tmp_path):
    scenario = tmp_path / "spiral.toml"
    scenario.write_text("""
[home]
lat = 63.43
lon = 10.39

[vehicle]
f_max = 15.0

[search]
pattern = "spiral"
center = [900.0, 600.0]
radius = 400.0
camera_half_angle_deg = 45.0
altitude = 100.0

[[uav]]
name = "uav1"
start = [0.0, 0.0, 0.0, 0.0]
base = [0.0, 0.0]
""")
    out = tmp_path / "spiral.geojson"
    assert main(["export", str(scenario), "--out", str(out)]) == 0
    features = json.loads(out.read_text())["features"]
    assert any(f["properties"]["kind"] == "area" for f in features)  # the search area the planner reported
    items = [f for f in features if f["properties"]["kind"] == "mission_item"]
    assert len(items) > 20 and items[-1]["properties"]["command"] == 21  # the spiral, then land at base
    rally = [f for f in features if f["properties"]["kind"] == "rally"]
    assert len(rally) == 1


def test_mission_files_convert_between_formats_exactly(plan_json, tmp_path):
    first = tmp_path / "m.waypoints"
    assert main(["export", str(plan_json), "--out", str(first)]) == 0
    original = read_mission_file(first)
    assert main(["export", str(first), "--out", str(tmp_path / "m.plan")]) == 0
    assert main(["export", str(tmp_path / "m.plan"), "--out", str(tmp_path / "again.waypoints")]) == 0
    again = read_mission_file(tmp_path / "again.waypoints")
    for part in ("mission", "fence", "rally"):
        assert raw_items_equal(getattr(again, part), getattr(original, part)), part
    assert main(["export", str(tmp_path / "m.plan"), "--out", str(tmp_path / "m.kml")]) == 0
    assert "altitudeMode" in (tmp_path / "m.kml").read_text()


def test_a_broken_mission_file_names_line_and_field(tmp_path, capsys):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95.0\t10.0\t0\t1\n")
    assert main(["export", str(bad), "--out", str(tmp_path / "x.plan")]) == 1
    assert "bad.waypoints, line 2, field LAT" in capsys.readouterr().err
    assert not (tmp_path / "x.plan").exists()


def test_loiter_and_speed_options_reach_the_mission(tmp_path):
    visits = path_along([(0, 0), (300, 0), (300, 300), (600, 300)], visits=(5, 12), arrival=True)
    source = tmp_path / "v.json"
    source.write_text(plan_of(visits).to_json())
    out = tmp_path / "v.plan"
    assert main(["export", str(source), "--out", str(out), "--loiter-time", "45", "--loiter-radius", "-70",
                 "--speed-change", "0.5"]) == 0
    loiters = [i for i in read_mission_file(out).mission if i.command == 19]
    assert [(i.param1, i.param3) for i in loiters] == [(45.0, -70.0), (45.0, -70.0)]
    assert main(["export", str(source), "--out", str(out), "--takeoff-alt", "25"]) == 0
    takeoff = [i for i in read_mission_file(out).mission if i.command == 22]
    assert [i.z for i in takeoff] == [25.0]  # as plan-and-upload --takeoff-alt
    for bad in (["--loiter-time", "45", "--loiter-turns", "2"],
                ["--loiter-turns", "2", "--loiter-radius", "0"]):
        assert main(["export", str(source), "--out", str(out), *bad]) == 1


def test_a_px4_plan_becomes_waypoints_with_its_planned_home_on_line_0(plan_json, tmp_path, capsys):
    px4 = tmp_path / "px4.plan"
    assert main(["export", str(plan_json), "--out", str(px4), "--autopilot", "px4"]) == 0
    assert main(["export", str(px4), "--out", str(tmp_path / "m.waypoints")]) == 0
    assert "plannedHomePosition goes first" in capsys.readouterr().err
    wpl = read_mission_file(tmp_path / "m.waypoints").mission
    assert (wpl[0].command, wpl[0].frame) == (16, 0)
    assert (wpl[0].lat_deg, wpl[0].lon_deg, wpl[0].z) == (PLAN.home.lat, PLAN.home.lon, PLAN.home.alt)
    shifted = [dataclasses.replace(i, seq=i.seq + 1) for i in read_mission_file(px4).mission]
    assert raw_items_equal(wpl[1:], shifted)


def test_exported_waypoints_are_accepted_within_the_planners_tolerance(tmp_path):
    # What plan-and-upload flies: a fixed-wing switching legs half a step early cuts the corner
    # towards the obstacle the plan bends around, so every planned waypoint is accepted within Δ.
    source = tmp_path / "p.json"
    source.write_text(dataclasses.replace(PLAN, waypoint_tolerance=3.0).to_json())
    out = tmp_path / "m.waypoints"
    assert main(["export", str(source), "--out", str(out)]) == 0
    back = read_mission_file(out).mission
    raw = plan_to_missions(PLAN, options=ConvertOptions(waypoint_tolerance_m=3.0)).items
    assert max(i.param2 for i in raw if i.command == 16) > 3.0  # half a step's travel, as converted
    assert [(i.command, i.x, i.y, i.z) for i in back] == [(i.command, i.x, i.y, i.z) for i in raw]
    assert all(0 < i.param2 <= 3.0 for i in back[1:] if i.command == 16)


def test_plan_only_options_on_a_mission_file_are_refused_not_ignored(plan_json, tmp_path, capsys):
    mission = tmp_path / "m.waypoints"
    assert main(["export", str(plan_json), "--out", str(mission)]) == 0
    capsys.readouterr()
    out = tmp_path / "again.plan"
    assert main(["export", str(mission), "--out", str(out), "--altitude", "50", "--no-thin"]) != 0
    err = capsys.readouterr().err
    assert "--altitude, --no-thin shape a mission made from a plan" in err and "Nothing was written" in err
    assert not out.exists()
    assert main(["export", str(mission), "--out", str(out)]) == 0 and out.exists()
