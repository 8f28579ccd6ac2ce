"""Vehicles that never end a transfer on their own, over real loopback TCP: one that asks for item 0
forever, one that stops answering the mission protocol once an upload starts. `gcs upload` ends
each with a sentence saying what the vehicle holds, not after minutes."""

from __future__ import annotations

import threading
import time

import pytest
from pymavlink import mavutil

from gcs.cli import main
from missions.formats import write_mission_file
from missions.items import MissionSet
from sitl.sample_missions import survey_mission

PX4 = mavutil.mavlink.MAV_AUTOPILOT_PX4


class HostileVehicle:
    """A PX4-like vehicle with an empty mission: it lists it honestly (COUNT 0), and then answers
    an upload's COUNT either by asking for item 0 every 0.2 s ("loop") or with nothing ("freeze")."""

    def __init__(self, behaviour: str) -> None:
        self.behaviour = behaviour
        self.link = mavutil.mavlink_connection("tcpin:127.0.0.1:0", source_system=1, source_component=1)
        self.url = f"tcp:127.0.0.1:{self.link.listen.getsockname()[1]}"
        self.requests = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def __enter__(self) -> HostileVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.link.close()

    def _serve(self) -> None:
        m = self.link.mav
        next_beat, looping, frozen = 0.0, None, False
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_beat:
                try:
                    m.heartbeat_send(mavutil.mavlink.MAV_TYPE_FIXED_WING, PX4, 0, 0, 3)
                except OSError:
                    pass  # nobody connected yet
                next_beat = now + 0.5
            if looping is not None and now >= looping:
                m.mission_request_int_send(255, 190, 0, 0)
                self.requests += 1
                looping = now + 0.2
            msg = self.link.recv_match(blocking=True, timeout=0.05)
            if msg is None or frozen:
                continue
            kind = msg.get_type()
            if kind == "MISSION_REQUEST_LIST":
                m.mission_count_send(255, 190, 0, msg.mission_type)
            elif kind == "MISSION_COUNT" and msg.count == 0:
                looping = None
                m.mission_ack_send(255, 190, 0, msg.mission_type)
            elif kind == "MISSION_COUNT":
                if self.behaviour == "freeze":
                    frozen = True
                else:
                    looping = now
            elif kind == "MISSION_ACK" and msg.type == mavutil.mavlink.MAV_MISSION_OPERATION_CANCELLED:
                looping = None


@pytest.fixture
def mission(tmp_path):
    path = tmp_path / "m.plan"
    write_mission_file(path, MissionSet(mission=survey_mission(25)))
    return path


def test_a_vehicle_asking_for_item_0_forever_is_stopped_and_its_mission_restored(tmp_path, mission, capsys):
    with HostileVehicle("loop") as vehicle:
        started = time.monotonic()
        code = main(["upload", str(mission), "--connect", vehicle.url, "--attempts", "1",
                     "--state-dir", str(tmp_path / "s"), "--no-progress"])
        took = time.monotonic() - started
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "asked for mission item 0 20 times" in err
    assert "previous mission (0 items, restored and verified)" in err
    assert vehicle.requests < 30 and took < 20.0  # was 67-90 s and more, never ending on its own


def test_a_vehicle_that_freezes_mid_transaction_is_given_up_once(tmp_path, mission, capsys):
    with HostileVehicle("freeze") as vehicle:
        code = main(["upload", str(mission), "--connect", vehicle.url, "--attempts", "2",
                     "--timeout-ms", "300", "--retries", "2", "--state-dir", str(tmp_path / "s"),
                     "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    # one upload attempt, not two, then the restore's three attempts, all unanswered
    assert err.count("Upload attempt") == 1 and err.count("Restore attempt") == 3, err
    assert "No more upload attempts of the mission: the vehicle answered nothing at all" in err
    assert "UNKNOWN mission" in err
