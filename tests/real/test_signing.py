"""MAVLink 2 signing on the real ArduPlane: `gcs signing setup`, signed transfers, and what an
unsigned client can no longer do.

ArduPlane keeps SERIAL0 (`connect_url`) as its secure channel, which takes unsigned input even with
a key, so the unsigned client is tried on SERIAL1 (`second_url`).

The vehicle here runs at wall-clock speed: ArduPlane sets its signing timestamp from GPS time, which
SITL's --speedup runs fast, and drops signed messages more than a minute behind it; a station's
clock would fall behind within seconds at speed-up 10.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from pymavlink import mavutil

from gcs.cli import main
from missions.formats import read_mission_file, write_mission_file
from missions.items import MissionSet
from sitl.sample_missions import survey_mission
from tests.real.autopilots import HOME, RealAutopilot, arduplane

KEY = "correct horse battery staple"
FAST = ["--no-progress"]


def _answers_unsigned(url: str) -> bool:
    """Whether the vehicle answers an unsigned MISSION_REQUEST_LIST on `url`."""
    link = mavutil.mavlink_connection(url, source_system=241, source_component=190)
    try:
        hb = link.wait_heartbeat(timeout=5)
        assert hb is not None
        link.mav.mission_request_list_send(link.target_system, link.target_component, 0)
        return link.recv_match(type="MISSION_COUNT", blocking=True, timeout=2) is not None
    finally:
        link.close()


def test_signing_setup_signed_transfer_and_remove_on_arduplane(ardu, tmp_path, capsys):
    assert _answers_unsigned(ardu.second_url)
    assert main(["signing", "setup", "--connect", ardu.second_url, "--signing-key", KEY]) == 0
    out = capsys.readouterr().out
    assert "holds the signing key and signs with it" in out and "SERIAL0" in out
    try:
        assert not _answers_unsigned(ardu.second_url)  # an unsigned client is ignored now

        path = tmp_path / "signed.waypoints"
        mission = survey_mission(20, lat=HOME[0], lon=HOME[1])
        write_mission_file(path, MissionSet(mission=mission))
        signed = ["--connect", ardu.second_url, "--signing-key", KEY]
        assert main(["upload", str(path), *signed, "--state-dir", str(tmp_path / "s"), *FAST]) == 0
        assert "Uploaded and verified 20 mission items" in capsys.readouterr().out
        back = tmp_path / "back.waypoints"
        assert main(["download", *signed, "--out", str(back), *FAST]) == 0
        assert len(read_mission_file(back).mission) == 20

        # without the key the vehicle is silent to us, and the command says why
        assert main(["download", "--connect", ardu.second_url, "--out", str(tmp_path / "x.waypoints"),
                     "--connect-timeout", "3", *FAST]) == 1
        assert not (tmp_path / "x.waypoints").exists()
        # a wrong key is no better
        assert main(["download", "--connect", ardu.second_url, "--signing-key", "wrong", "--out",
                     str(tmp_path / "y.waypoints"), "--connect-timeout", "3", *FAST]) == 1
        assert "is the signing key right?" in capsys.readouterr().err
    finally:
        assert main(["signing", "remove", "--connect", ardu.second_url, "--signing-key", KEY]) == 0
    assert "no longer signs" in capsys.readouterr().out
    assert _answers_unsigned(ardu.second_url)


def test_a_vehicle_that_ignores_the_key_is_reported(ardu, capsys):
    """A SETUP_SIGNING that does not take (here: sent unsigned to a vehicle that already holds
    another key, which ArduPlane ignores on SERIAL1) is an error, not a success."""
    assert main(["signing", "setup", "--connect", ardu.second_url, "--signing-key", "first"]) == 0
    try:
        capsys.readouterr()
        assert main(["signing", "setup", "--connect", ardu.second_url, "--signing-key", "second",
                     "--connect-timeout", "3"]) == 1
        err = capsys.readouterr().err
        assert "No vehicle heartbeat" in err or "does not sign with it" in err
    finally:
        assert main(["signing", "remove", "--connect", ardu.second_url, "--signing-key", "first"]) == 0


@pytest.fixture(scope="module")
def ardu(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RealAutopilot]:
    with arduplane(3, tmp_path_factory.mktemp("ardu_signing"), speedup=1) as vehicle:
        yield vehicle


@pytest.fixture(autouse=True)
def _no_key_left(ardu):
    yield
    assert _answers_unsigned(ardu.second_url), "a test left a signing key on the vehicle"
