"""`gcs upload | download | clear` end to end against the simulator over TCP."""

import socket

import pytest

from gcs.cli import main
from gcs.transfer.compare import compare
from missions.formats import read_mission_file, write_mission_file
from missions.items import MissionSet
from sitl import Sitl, SitlConfig
from sitl.sample_missions import survey_mission

FAST = ["--timeout-ms", "200", "--item-timeout-ms", "50", "--no-progress"]


@pytest.fixture
def sim():
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as s:
        yield s


@pytest.mark.parametrize("backend", ["native", "mavsdk"])
def test_upload_download_clear(sim, tmp_path, capsys, backend):
    mission = survey_mission(40)
    path = tmp_path / "survey.waypoints"
    write_mission_file(path, MissionSet(mission=mission))
    url = sim.connect_url
    state = tmp_path / "state"
    assert main(["upload", str(path), "--connect", url, "--backend", backend, "--state-dir", str(state)]) == 0
    out, err = capsys.readouterr()
    assert "Uploaded and verified 40 mission items" in out and str(state) in out
    assert "upload mission" in err  # the progress bar, on stderr
    assert len(sim.mission(0)) == 40

    got = tmp_path / "back.waypoints"
    assert main(["download", "--connect", url, "--backend", backend, "--out", str(got), *FAST]) == 0
    # exact, field for field (but `current`, which is the vehicle's position in the mission)
    assert compare(sim.mission(0), read_mission_file(got).mission, autopilot="px4") == []

    assert main(["clear", "--connect", url, "--backend", backend, *FAST]) == 0
    assert "Cleared the mission (verified: the vehicle reports" in capsys.readouterr().out
    assert len(sim.mission(0)) <= 1  # nothing but (perhaps) home is stored


def test_bad_file_names_the_line_and_sends_nothing(sim, tmp_path, capsys):
    path = tmp_path / "bad.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t67.28\t14.40\t0\t1\n"
                    "1\t0\t3\t16\tx\t0\t0\t0\t67.3\t14.4\t50\t1\n")
    before = sim.mission(0)
    assert main(["upload", str(path), "--connect", sim.connect_url, "--state-dir", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "line 3" in err and "bad.waypoints" in err
    assert sim.mission(0) == before


def test_nobody_there_fails_within_the_connect_timeout(tmp_path, capsys):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))  # a port that answers nothing
    try:
        url = f"udpout:127.0.0.1:{sock.getsockname()[1]}"
        assert main(["download", "--connect", url, "--out", str(tmp_path / "x.waypoints"),
                     "--connect-timeout", "0.5", "--no-progress"]) == 1
    finally:
        sock.close()
    assert "No vehicle heartbeat on udpout:127.0.0.1" in capsys.readouterr().err
    assert not (tmp_path / "x.waypoints").exists()


def test_strict_protocol_upload_is_verified_on_ardupilot(sim, tmp_path, capsys):
    path = tmp_path / "survey.waypoints"
    write_mission_file(path, MissionSet(mission=survey_mission(30)))
    assert main(["upload", str(path), "--connect", sim.connect_url, "--strict-protocol",
                 "--state-dir", str(tmp_path / "state"), "--no-progress"]) == 0
    assert "Uploaded and verified 30 mission items" in capsys.readouterr().out
    assert compare(survey_mission(30), sim.mission(0), autopilot="ardupilot") == []


def test_a_file_with_nothing_in_it_is_not_uploaded_unless_asked(sim, tmp_path, capsys):
    mission = survey_mission(12)
    path = tmp_path / "survey.waypoints"
    write_mission_file(path, MissionSet(mission=mission))
    url, state = sim.connect_url, ["--state-dir", str(tmp_path / "state"), *FAST]
    assert main(["upload", str(path), "--connect", url, *state]) == 0
    empty = tmp_path / "empty.waypoints"
    empty.write_text("QGC WPL 110\n")
    capsys.readouterr()
    assert main(["upload", str(empty), "--connect", url, *state]) != 0
    err = capsys.readouterr().err
    assert "holds no mission items" in err and "Nothing was sent" in err and "gcs clear" in err
    assert len(sim.mission(0)) == 12  # the vehicle's mission is untouched
    assert main(["upload", str(empty), "--connect", url, *state, "--allow-empty"]) == 0
    assert len(sim.mission(0)) <= 1  # wiped, as asked (ArduPilot keeps its home)


@pytest.mark.parametrize(("option", "value", "said"), [
    ("--attempts", "0", "0 attempts is too few; give at least 1"),
    ("--connect-timeout", "nan", "nan must be a finite number of seconds above 0"),
    ("--timeout-ms", "-1", "-1 must be a finite number of milliseconds above 0"),
    ("--window", "0", "0 requests in flight is too few; give at least 1"),
    ("--retries", "x", "'x' is not a whole number"),
])
def test_bad_numbers_are_refused_by_the_parser_with_a_sentence(tmp_path, capsys, option, value, said):
    path = tmp_path / "survey.waypoints"
    write_mission_file(path, MissionSet(mission=survey_mission(5)))
    with pytest.raises(SystemExit):
        main(["upload", str(path), "--connect", "tcp:127.0.0.1:9", option, value])
    assert f"argument {option}: {said}" in capsys.readouterr().err
