"""`gcs fly` on real PX4 (SIH fixed-wing): what it does today, and that it says so at once.

PX4's mission feasibility check refuses a fixed-wing mission without a landing: it uploads and
verifies, PX4 ACCEPTs the switch to MISSION and stays in LOITER. gcs fly must notice within
seconds, disarm the vehicle it armed, and say why, instead of waiting for the flight's timeout.
"""

from __future__ import annotations

import json
from pathlib import Path

from pymavlink import mavutil

from gcs.cli import main
from tests.real.autopilots import LIKE_THE_SITL_PLANES, px4, scenario_copy

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
PX4_HOME = {"lat = 67.28": "lat = 47.397742", "lon = 14.40": "lon = 8.545594", "alt = 0.0": "alt = 488.0"}


def _at_px4_home(source: Path, out: Path) -> Path:
    assert all(a in source.read_text() for a in PX4_HOME)
    return scenario_copy(source, out, {**PX4_HOME, **LIKE_THE_SITL_PLANES})


def test_fly_of_a_mission_px4_refuses_stops_at_once_and_disarms(tmp_path, capsys):
    scenario = _at_px4_home(SCENARIOS / "thesis_fig4_1.toml", tmp_path / "tour.toml")  # ends in RTL
    log = tmp_path / "flight.jsonl"
    with px4(9, tmp_path) as vehicle:
        code = main(["fly", str(scenario), "--connect", vehicle.connect_url, "--arm", "--timeout", "120",
                     "--time-limit", "10", "--log", str(log), "--state-dir", str(tmp_path / "s")])
        watch = mavutil.mavlink_connection(vehicle.connect_url, source_system=244)
        try:
            beats = [watch.recv_match(type="HEARTBEAT", blocking=True, timeout=3) for _ in range(3)]
        finally:
            watch.close()
    err = capsys.readouterr().err
    assert code != 0
    assert "accepted the switch to AUTO but stayed in LOITER" in err and "as no mission" in err, err
    assert "disarmed again" in err
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert any(e["type"] == "mode_refused" for e in events)
    assert not any(e["type"] == "end" for e in events)  # never followed: no wait for the timeout
    last = [b for b in beats if b is not None and b.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4][-1]
    assert not last.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
