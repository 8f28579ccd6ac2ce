"""`gcs export plan.json` writes what `gcs export SCENARIO.toml` writes: plan.json carries the
scenario's bounds (the inclusion fence), bases (rally points) and waypoint tolerance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.cli import main
from missions.formats import read_mission_file
from missions.items import raw_items_equal
from planning.geodesy import LocalFrame

BOUNDED = """
[home]
lat = 63.43
lon = 10.39
alt = 20.0

[planner]
dt = 3.0
horizon = 60.0
time_limit = 20.0
waypoint_tolerance = 3.0

[bounds]
corners = [-150.0, -200.0, 600.0, 250.0]

[[uav]]
name = "uav1"
start = [0.0, 0.0, 10.0, 0.0]
base = [400.0, 0.0]

[[obstacle]]
at = [200.0, 0.0]
half_size = 40.0
"""
SEARCH = Path(__file__).parents[2] / "scenarios" / "search_parallel_track.toml"


def _export(source: Path, out: Path):
    assert main(["export", str(source), "--out", str(out)]) == 0
    return read_mission_file(out)


def test_export_from_plan_json_gives_the_scenarios_fence_rally_and_mission(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(BOUNDED)
    assert main(["plan", str(scenario), "--out", str(tmp_path / "plan.json"), "--quiet"]) == 0
    assert json.loads((tmp_path / "plan.json").read_text())["bounds"] == {
        "x_min": -150.0, "y_min": -200.0, "x_max": 600.0, "y_max": 250.0}
    from_scenario = _export(scenario, tmp_path / "a.plan")
    from_plan = _export(tmp_path / "plan.json", tmp_path / "b.plan")
    for part in ("fence", "rally", "mission"):
        assert raw_items_equal(getattr(from_plan, part), getattr(from_scenario, part)), part
    inclusion = [i for i in from_plan.fence if i.command == 5001]
    home = from_plan.mission[0]
    frame = LocalFrame(home.lat_deg, home.lon_deg, home.z)
    corners = [c for i in inclusion for c in frame.point_to_local(i.lat_deg, i.lon_deg)]
    assert corners == pytest.approx([-150, -200, 600, -200, 600, 250, -150, 250], abs=0.02)
    assert len(from_plan.rally) == 1
    assert frame.point_to_local(from_plan.rally[0].lat_deg, from_plan.rally[0].lon_deg) == pytest.approx(
        (400.0, 0.0), abs=0.02)
    assert all(i.param2 <= 3.0 for i in from_plan.mission[1:] if i.command == 16)  # the scenario's Δ


def test_a_plan_json_from_before_the_bounds_were_stored_has_no_inclusion_fence(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(BOUNDED)
    assert main(["plan", str(scenario), "--out", str(tmp_path / "plan.json"), "--quiet"]) == 0
    d = json.loads((tmp_path / "plan.json").read_text())
    for name in ("bounds", "bases", "waypoint_tolerance"):
        del d[name]
    (tmp_path / "old.json").write_text(json.dumps(d))
    assert main(["export", str(tmp_path / "old.json"), "--out", str(tmp_path / "old.plan")]) == 0
    fence = read_mission_file(tmp_path / "old.plan").fence
    assert fence and all(i.command in (5002, 5000) for i in fence)  # the obstacle, no operating area


def test_a_search_plan_json_exports_the_fence_around_the_scenarios_bases(tmp_path, capsys):
    assert main(["plan", str(SEARCH), "--out", str(tmp_path / "plan.json"), "--quiet"]) == 0
    for source, folder in ((SEARCH, "a"), (tmp_path / "plan.json", "b")):
        (tmp_path / folder).mkdir()
        assert main(["export", str(source), "--out", str(tmp_path / folder / "t.waypoints")]) == 0
    for uav in ("uav1", "uav2"):
        a = read_mission_file(tmp_path / "a" / f"t-{uav}.waypoints")
        b = read_mission_file(tmp_path / "b" / f"t-{uav}.waypoints")
        assert [i.command for i in a.fence].count(5001) == 4
        for part in ("fence", "rally", "mission"):
            assert raw_items_equal(getattr(a, part), getattr(b, part)), (uav, part)
