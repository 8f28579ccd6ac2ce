"""What `gcs plan-and-upload` puts on the vehicle is what `gcs export` writes for the same scenario:
mission, geofence (inclusion and exclusions) and rally points; several UAVs for one vehicle need
--uav. The simulated autopilot over real loopback TCP."""

from __future__ import annotations

from gcs.cli import main
from gcs.transfer.compare import compare
from missions.formats import read_mission_file
from sitl import Sitl
from tests.system.test_flight_upload import scenario, sim

# The flight tests' vehicle and home, inside bounds and beside one obstacle.
AREA = """
[bounds]
corners = [-300.0, -200.0, 300.0, 500.0]
[[obstacle]]
at = [0.0, 150.0]
half_size = 30.0
"""


def held(s: Sitl):
    return s.mission(0), s.mission(1), s.mission(2)


def same(exported, on_vehicle) -> None:
    for part, stored in zip(("mission", "fence", "rally"), on_vehicle, strict=True):
        assert compare(getattr(exported, part), stored, autopilot="ardupilot") == [], part


def test_the_vehicle_holds_what_gcs_export_writes(tmp_path, capsys):
    path = scenario(tmp_path, "[[uav]]\nstart = [0.0, 0.0, 0.0, 0.0]\nbase = [0.0, 300.0]\n", AREA)
    assert main(["export", str(path), "--out", str(tmp_path / "m.plan")]) == 0
    exported = read_mission_file(tmp_path / "m.plan")
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path)])
        assert code == 0
        on_vehicle = held(s)
    same(exported, on_vehicle)
    fence = [i.command for i in on_vehicle[1]]
    assert fence.count(5001) == 4 and fence.count(5002) == 4 and fence[-1] == 5000  # bounds, obstacle
    assert len(on_vehicle[2]) == 1  # the base
    assert "9 fence and 1 rally items" in capsys.readouterr().out


TWO = """
[[uav]]
name = "north"
start = [100.0, 0.0, 0.0, 0.0]
base = [100.0, 250.0]
[[uav]]
name = "south"
start = [-100.0, 0.0, 0.0, 0.0]
base = [-100.0, 250.0]
"""


def test_two_uavs_for_one_vehicle_are_refused_naming_them_and_nothing_is_sent(tmp_path, capsys):
    path = scenario(tmp_path, TWO, AREA)
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--state-dir", str(tmp_path)])
        on_vehicle = held(s)
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "UAVs (north, south)" in err and "--uav NAME" in err and "Nothing was uploaded" in err
    assert len(on_vehicle[0]) == 1 and on_vehicle[1] == [] and on_vehicle[2] == []  # home only


def test_uav_picks_the_mission_for_this_vehicle_as_export_uav_writes_it(tmp_path, capsys):
    path = scenario(tmp_path, TWO, AREA)
    with sim() as s:
        code = main(["plan-and-upload", str(path), "--connect", s.connect_url, "--uav", "south",
                     "--state-dir", str(tmp_path), "--out", str(tmp_path / "uploaded.json")])
        on_vehicle = held(s)
    out = capsys.readouterr().out
    # The plan it uploaded, exported: two UAVs solved under a time limit may end on a different
    # plan each time, so the export is of this plan, not of a second solve.
    assert main(["export", str(tmp_path / "uploaded.json"), "--out", str(tmp_path / "south.plan"),
                 "--uav", "south"]) == 0
    exported = read_mission_file(tmp_path / "south.plan")
    assert code == 0 and f"south ({s.connect_url}): uploaded and verified" in out and "north" not in out
    same(exported, on_vehicle)
    assert len(on_vehicle[2]) == 2  # both bases, south's first (its breach return point)
    assert on_vehicle[2][0].x == on_vehicle[1][-1].x and on_vehicle[2][0].y == on_vehicle[1][-1].y


def test_an_unknown_uav_is_refused_naming_the_scenarios_uavs(tmp_path, capsys):
    path = scenario(tmp_path, TWO, AREA)
    assert main(["plan-and-upload", str(path), "--connect", "tcp:127.0.0.1:1", "--uav", "east"]) == 1
    assert "no UAV 'east'; its UAVs are north, south" in capsys.readouterr().err


def test_fly_with_two_uavs_needs_uav_before_anything_is_sent(tmp_path, capsys):
    own = 'base = [100.0, 250.0]\nconnect = "tcp:127.0.0.1:1"'  # north has its own vehicle
    path = scenario(tmp_path, TWO.replace("base = [100.0, 250.0]", own), AREA)
    assert main(["fly", str(path), "--connect", "tcp:127.0.0.1:2", "--state-dir", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "follows one UAV at a time" in err and "(north, south)" in err and "--uav NAME" in err
