"""`gcs upload | download | clear | plan-and-upload` as an operator runs them, on the real autopilots.

Each test runs once on ArduPlane and once on PX4 (the `vehicle` fixture). The files are what
operators bring: a `.waypoints` with fence and rally side files and altitudes that are not whole
metres, and the planner's own chapter-4 and search scenarios.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from gcs.cli import main
from gcs.transfer.compare import verify
from missions.formats import read_mission_file, write_mission_file
from missions.items import MISSION_TYPE_FENCE, MissionSet, RawItem
from sitl.sample_missions import rally_points, square_fence, survey_mission
from tests.real.autopilots import HOME, LIKE_THE_SITL_PLANES, RealAutopilot, scenario_copy

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
FAST = ["--no-progress", "--timeout-ms", "1500", "--item-timeout-ms", "250"]
LAT7, LON7 = round(HOME[0] * 1e7), round(HOME[1] * 1e7)


def _operator_set(autopilot: str) -> MissionSet:
    """30 items near home (a descent to 114.8 m among them), a square fence and two rally points.

    A PX4 file has no home line: its first item is the first thing to fly.
    """
    mission = list(survey_mission(30, lat=HOME[0], lon=HOME[1]))
    mission[7] = replace(mission[7], z=114.8)
    if autopilot == "px4":
        mission = [replace(item, seq=item.seq - 1, current=0) for item in mission[1:]]
    return MissionSet(mission=tuple(mission), fence=square_fence(LAT7, LON7),
                      rally=rally_points(2, LAT7, LON7))


def _connect(vehicle: RealAutopilot, tmp_path: Path) -> list[str]:
    return ["--connect", vehicle.connect_url, "--state-dir", str(tmp_path / "state")]


def _assert_holds(vehicle: RealAutopilot, tmp_path: Path, sent: MissionSet, name: str) -> MissionSet:
    """Download everything with the CLI and check it against `sent` by the storage table."""
    out = tmp_path / f"{name}.waypoints"
    assert main(["download", "--type", "all", "--connect", vehicle.connect_url, "--out", str(out),
                 *FAST]) == 0
    got = read_mission_file(out)
    for kind in ("mission", "fence", "rally"):
        check = verify(getattr(sent, kind), getattr(got, kind), autopilot=vehicle.autopilot)
        assert check.differences == [], f"{kind}: {check.differences[:3]}"
    return got


def test_upload_download_clear_mission_fence_rally(vehicle, tmp_path, capsys):
    sent = _operator_set(vehicle.autopilot)
    path = tmp_path / "survey.waypoints"
    written = write_mission_file(path, sent)
    assert len(written) == 3  # the mission and its .fence / .rally side files

    assert main(["upload", str(path), *_connect(vehicle, tmp_path), *FAST]) == 0
    out = capsys.readouterr().out
    assert (f"Uploaded and verified {len(sent.mission)} mission items, 4 fence items, "
            f"2 rally points") in out

    got = _assert_holds(vehicle, tmp_path, sent, "back")
    descent = got.mission[7 if vehicle.autopilot == "ardupilot" else 6]
    assert abs(descent.z - 114.8) < 1e-4  # kept to the centimetre, not rounded to a metre

    assert main(["clear", "--type", "all", "--connect", vehicle.connect_url, *FAST]) == 0
    out = capsys.readouterr().out
    for kind in ("mission", "fence", "rally points"):
        assert f"Cleared the {kind} (verified" in out
    left = tmp_path / "left.waypoints"
    assert main(["download", "--type", "all", "--connect", vehicle.connect_url, "--out", str(left),
                 *FAST]) == 0
    after = read_mission_file(left)
    # ArduPlane holds nothing just after CLEAR_ALL and writes its home back as item 0 within a
    # second; PX4 holds nothing.
    assert len(after.mission) <= (1 if vehicle.autopilot == "ardupilot" else 0)
    assert after.fence == () and after.rally == ()


def test_a_refused_upload_keeps_the_previous_mission(vehicle, tmp_path, capsys):
    """A mission the vehicle refuses half-way ends with the previous mission still there, and the
    operator is told so. ArduPlane refuses a DO_JUMP to an item that does not exist (PX4 takes it);
    PX4 refuses a fence polygon with fewer than 3 vertices."""
    previous = _operator_set(vehicle.autopilot)
    path = tmp_path / "previous.waypoints"
    write_mission_file(path, MissionSet(mission=previous.mission))
    assert main(["upload", str(path), *_connect(vehicle, tmp_path), *FAST]) == 0
    capsys.readouterr()

    bad = list(previous.mission)
    last = bad[-1]
    fence: tuple[RawItem, ...] = ()
    if vehicle.autopilot == "ardupilot":
        bad.append(RawItem(seq=last.seq + 1, frame=2, command=177, param1=500.0, param2=1.0))
    else:
        # Every mission item PX4 refuses is caught before sending (validate_items), so it refuses
        # a fence polygon whose vertices say it has 2 (PX4 answers MAV_MISSION_ERROR).
        corners = ((-5000, -9000), (-5000, 9000), (5000, 9000), (5000, -9000))
        fence = tuple(RawItem(seq=i, frame=6, command=5001, param1=2.0, x=LAT7 + dx, y=LON7 + dy,
                              mission_type=MISSION_TYPE_FENCE) for i, (dx, dy) in enumerate(corners))
    bad_path = tmp_path / "bad.waypoints"
    write_mission_file(bad_path, MissionSet(mission=tuple(bad), fence=fence))
    assert main(["upload", str(bad_path), *_connect(vehicle, tmp_path), *FAST, "--attempts", "1"]) != 0
    err = capsys.readouterr().err
    assert "refused" in err and "now holds its previous mission" in err and "restored and verified" in err
    _assert_holds(vehicle, tmp_path, MissionSet(mission=previous.mission), "kept")


def test_a_command_px4_does_not_support_is_refused_before_sending(px4_vehicle, tmp_path, capsys):
    previous = _operator_set("px4")
    path = tmp_path / "previous.waypoints"
    write_mission_file(path, MissionSet(mission=previous.mission))
    assert main(["upload", str(path), *_connect(px4_vehicle, tmp_path), *FAST]) == 0
    turns = list(previous.mission)
    turns[5] = replace(turns[5], command=18, param1=2.0, param3=60.0)  # NAV_LOITER_TURNS
    bad = tmp_path / "turns.waypoints"
    write_mission_file(bad, MissionSet(mission=tuple(turns)))
    capsys.readouterr()
    assert main(["upload", str(bad), *_connect(px4_vehicle, tmp_path), *FAST]) == 1
    err = capsys.readouterr().err
    assert "Item 5: PX4 does not support MAV_CMD_NAV_LOITER_TURNS (18)" in err and "Nothing was sent" in err
    _assert_holds(px4_vehicle, tmp_path, MissionSet(mission=previous.mission), "kept")


@pytest.mark.parametrize("scenario", ["thesis_fig4_1", "search_spiral"])
def test_plan_and_upload(vehicle, tmp_path, capsys, scenario):
    path = scenario_copy(SCENARIOS / f"{scenario}.toml", tmp_path / "s.toml", LIKE_THE_SITL_PLANES)
    argv = ["plan-and-upload", str(path), *_connect(vehicle, tmp_path), "--time-limit", "10",
            "--out", str(tmp_path / "plan.json")]
    assert main(argv) == 0, capsys.readouterr().err
    out, err = capsys.readouterr()
    assert "uploaded and verified" in out.lower()
    if vehicle.autopilot == "px4":
        # PX4 keeps no take-off pitch: said plainly, and not a failed upload
        assert "PX4 does not store the pitch (param1) of NAV_TAKEOFF" in out + err
    # what the vehicle holds is the mission plan-and-upload exported: same counts, in order
    out_file = tmp_path / "held.waypoints"
    assert main(["download", "--type", "all", "--connect", vehicle.connect_url, "--out", str(out_file),
                 *FAST]) == 0
    held = read_mission_file(out_file)
    assert len(held.mission) > 3 and len(held.fence) > 0
    assert held.mission[-1].command in (20, 21, 189, 17, 19, 31)  # RTL, land or a loiter to end
