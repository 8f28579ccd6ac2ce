"""`gcs plan-and-upload` and `gcs fly` against the simulated autopilot over real loopback TCP."""

import json
import math
import socket
import time
from pathlib import Path

import pytest

from gcs.cli import main
from gcs.pipeline import convert, load, plan_problem
from gcs.transfer.compare import compare
from missions.commands import MAV_CMD_NAV_WAYPOINT
from planning.geodesy import LocalFrame
from sitl import Sitl, SitlConfig

HOME = (63.4186, 10.4020, 50.0)


def scenario(tmp_path: Path, uavs: str, obstacles: str = "", extra: str = "") -> Path:
    p = tmp_path / "s.toml"
    p.write_text(f"""
[home]
lat = {HOME[0]}
lon = {HOME[1]}
alt = {HOME[2]}
heading = 0.0
[vehicle]
v_min = 12.0
f_max = 16.8
altitude = 40.0
[planner]
dt = 3.0
time_limit = 10.0
{uavs}
{obstacles}
{extra}
""", encoding="utf-8")
    return p


def sim(**kw) -> Sitl:
    """Standing at HOME pointed north, as the scenarios' [home] heading says."""
    return Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", home=HOME, boot_no_space_s=0.0, heading_deg=0.0, **kw))


def test_plan_and_upload_verifies_the_mission_on_the_vehicle(tmp_path, capsys):
    path = scenario(tmp_path, '[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]',
                    '[[obstacle]]\nat = [0.0, 150.0]\nhalf_size = 30.0')
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path),
                     "--out", str(tmp_path / "plan.json"), "--plot", str(tmp_path / "plan.png")])
        stored = s.mission()
        fence = s.mission(1)
    out = capsys.readouterr().out
    assert code == 0
    assert "uploaded and verified" in out and "Plan: optimal" in out
    # What the vehicle holds is what the plan converts to, and the known obstacle became a fence.
    plan = plan_problem(load(path).problem)
    missions, _ = convert(plan, "uav1", autopilot="ardupilot", tolerance=5.0)
    assert compare(missions.mission, stored, autopilot="ardupilot") == []
    assert len(fence) == len(missions.fence) == 4
    assert (tmp_path / "plan.json").exists()
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


SEARCH = """
[search]
pattern = "expanding_square"
center = [300.0, 200.0]
radius = 150.0
camera_range = 60.0
"""


def test_a_search_scenario_is_planned_as_a_search_and_its_fence_replaces_a_stale_one(tmp_path, capsys):
    with sim() as s:
        # an earlier mission's fence, which the search (no obstacles) must not leave armed
        fenced = scenario(tmp_path, '[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]',
                          '[[obstacle]]\nat = [0.0, 150.0]\nhalf_size = 30.0')
        assert main(["plan-and-upload", str(fenced), "--connect", s.connect_url, "--state-dir",
                     str(tmp_path)]) == 0
        assert len(s.mission(1)) == 4
        path = scenario(tmp_path, '[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\nbase = [0.0, 0.0]', extra=SEARCH)
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path),
                     "--out", str(tmp_path / "search.json")])
        stored, fence = s.mission(), s.mission(1)
    out = capsys.readouterr().out
    assert code == 0 and "uploaded and verified" in out
    sc = load(path)
    plan = plan_problem(sc.problem, search=sc.search)
    assert plan.extra["pattern"] == "expanding_square" and plan.extra["coverage"]["fraction"] > 0.9
    missions, _ = convert(plan, "uav1", autopilot="ardupilot", tolerance=5.0)
    assert compare(missions.mission, stored, autopilot="ardupilot") == []
    assert len(stored) > 10
    # The stale obstacle is gone; the search's inclusion rectangle and its return point (the base)
    # are what `gcs export` writes for it.
    assert compare(missions.fence, fence, autopilot="ardupilot") == []
    assert [i.command for i in fence] == [5001] * 4 + [5000]


def test_live_replanning_of_a_search_is_refused_before_anything_is_sent(tmp_path, capsys):
    path = scenario(tmp_path, '[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\nbase = [0.0, 0.0]', extra=SEARCH)
    with sim() as s:
        code = main(["fly", str(path), "--connect", s.connect_url, "--replan", "--state-dir", str(tmp_path)])
        stored = s.mission()
    err = capsys.readouterr().err
    assert code == 1 and "Live re-planning of search patterns is not built yet" in err
    assert len(stored) == 1  # home only: nothing was uploaded


def test_two_uavs_upload_to_two_vehicles_each_named(tmp_path, capsys):
    with sim(sysid=1) as a, sim(sysid=2) as b:
        path = scenario(tmp_path, f"""
[[uav]]
name = "north"
start = [100.0, 0.0, 0.0, 0.0]
goal = [100.0, 250.0]
connect = "{a.connect_url}"
sysid = 1
[[uav]]
name = "south"
start = [-100.0, 0.0, 0.0, 0.0]
goal = [-100.0, 250.0]
connect = "{b.connect_url}"
sysid = 2
""")
        code = main(["plan-and-upload", str(path), "--state-dir", str(tmp_path)])
        ma, mb = a.mission(), b.mission()
    out = capsys.readouterr().out
    assert code == 0
    assert f"north ({a.connect_url}): uploaded and verified" in out
    assert f"south ({b.connect_url}): uploaded and verified" in out
    # Each vehicle holds its own UAV's path, to its goal, 200 m from the other's.
    # (Not compared item by item with a second solve: under a time limit two solves of the same
    # problem may end on different optimal plans.)
    frame = LocalFrame(*HOME)
    for stored, north in ((ma, 100.0), (mb, -100.0)):
        points = [frame.point_to_local(i.x / 1e7, i.y / 1e7) for i in stored
                  if i.command == MAV_CMD_NAV_WAYPOINT and i.seq > 0]
        assert math.dist(points[-1], (north, 250.0)) < 10.0


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_one_unreachable_vehicle_fails_loudly_naming_it_and_the_other_is_still_uploaded(tmp_path, capsys):
    dead = f"tcp:127.0.0.1:{closed_port()}"
    with sim() as a:
        path = scenario(tmp_path, f"""
[[uav]]
name = "up"
start = [100.0, 0.0, 0.0, 0.0]
goal = [100.0, 250.0]
connect = "{a.connect_url}"
[[uav]]
name = "down"
start = [-100.0, 0.0, 0.0, 0.0]
goal = [-100.0, 250.0]
connect = "{dead}"
""")
        t0 = time.monotonic()
        code = main(["plan-and-upload", str(path), "--state-dir", str(tmp_path), "--connect-timeout", "1.5"])
        elapsed = time.monotonic() - t0
        held = a.mission()
    err = capsys.readouterr().err
    assert code == 1
    assert "Traceback" not in err
    assert f"down ({dead}):" in err and "Uploaded and verified: up." in err
    assert len(held) > 2  # the reachable vehicle got its mission
    assert elapsed < 15.0


def test_unknown_scenario_key_names_file_line_and_field(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]\nspeeed = 3")
    assert main(["plan-and-upload", str(path), "--connect", "tcp:127.0.0.1:1"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert f"{path}:" in err and "uav[0].speeed: unknown key" in err


def test_missing_connect_is_a_clear_error(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    assert main(["plan-and-upload", str(path)]) == 1
    assert "has no vehicle to fly it: give --connect" in capsys.readouterr().err


def test_vehicle_refusing_to_arm_stops_the_flight_with_its_reason(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    with sim() as s:
        s.vehicle.arm = lambda: False  # the simulated autopilot's pre-arm checks fail
        code = main(["fly", str(path), "--connect", s.connect_url, "--arm", "--arm-wait", "3",
                     "--state-dir", str(tmp_path), "--log", str(tmp_path / "f.jsonl")])
        armed = s.state()["armed"]
        held = s.mission()
    err = capsys.readouterr().err
    assert code == 1 and not armed
    assert "refused to arm (MAV_RESULT_FAILED)" in err and "Traceback" not in err
    assert "Asking again" in err and "still after waiting 3 s for the vehicle to become ready" in err
    assert len(held) > 2  # the verified mission stays on the vehicle


def test_a_vehicle_still_in_its_pre_arm_checks_is_armed_once_ready(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    with sim(speedup=10.0) as s:
        real_arm, tries = s.vehicle.arm, []

        def settling() -> bool:  # refused twice, as a vehicle waiting for its GPS fix
            tries.append(1)
            return len(tries) > 2 and real_arm()

        s.vehicle.arm = settling
        code = main(["fly", str(path), "--connect", s.connect_url, "--arm", "--arm-wait", "20",
                     "--state-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert len(tries) == 3 and err.count("Asking again") == 2


@pytest.mark.parametrize("flag", ["--margin", "--contact-size"])
def test_negative_sizes_are_refused(tmp_path, capsys, flag):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    assert main(["fly", str(path), "--connect", "tcp:127.0.0.1:1", flag, "-1"]) == 1
    assert f"{flag} must not be negative" in capsys.readouterr().err


def test_a_scenario_slower_than_the_vehicle_flies_is_refused_before_anything_is_sent(tmp_path, capsys):
    # the simulated airframe flies 12-32 m/s airspeed (AIRSPEED_MIN / AIRSPEED_MAX)
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    path.write_text(path.read_text().replace("v_min = 12.0", "v_min = 5.0\nv_max = 10.0"))
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path)])
        held = s.mission()
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "plans 5 to 10 m/s, but the vehicle flies 12 to 32 m/s" in err and "Nothing was uploaded" in err
    assert len(held) == 1  # home only


def test_the_planner_takes_the_vehicles_minimum_airspeed_and_says_so(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\ngoal = [0.0, 300.0]")
    path.write_text(path.read_text().replace("v_min = 12.0", "v_min = 5.0"))
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path),
                     "--out", str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "flies no slower than 12 m/s (its minimum airspeed); the planner's v_min 5 is raised to it" in err
    plan = json.loads((tmp_path / "p.json").read_text())
    speeds = [math.hypot(p["vx"], p["vy"]) for p in plan["uavs"][0]["samples"]]
    launch = plan["launch"][0]["steps"]
    assert min(speeds[launch:-1]) >= 12.0 - 1e-3  # airborne, never slower than the vehicle flies
