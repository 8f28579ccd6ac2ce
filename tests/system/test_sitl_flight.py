"""The simulated vehicle flies a small mission to completion at a speed-up, over real sockets."""

from __future__ import annotations

import json
import math

from pymavlink import mavutil

from missions.items import RawItem
from sitl import Sitl, SitlConfig
from tests.sitl.client import LAT, LON, command, connect, upload

M = mavutil.mavlink
HOME = (LAT / 1e7, LON / 1e7, 20.0)


def item(seq: int, north: float, east: float, alt: float, command: int = 16) -> RawItem:
    lat = HOME[0] + north / 111_320.0
    lon = HOME[1] + east / (111_320.0 * math.cos(math.radians(HOME[0])))
    return RawItem(seq=seq, frame=6, command=command, x=round(lat * 1e7), y=round(lon * 1e7), z=alt)


def test_small_mission_flown_to_completion_with_telemetry_and_log(tmp_path):
    log = tmp_path / "sitl.jsonl"
    items = [
        item(0, 0, 0, 0),
        item(1, 0, 0, 40, command=22),
        item(2, 300, 0, 60),
        item(3, 300, 300, 60),
        item(4, 0, 300, 40),
        item(5, 0, 0, 0, command=21),
    ]
    cfg = SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0, home=HOME, speedup=40.0, log=str(log))
    with Sitl(cfg) as sim:
        conn = connect(sim.connect_url)
        assert upload(conn, items) == M.MAV_MISSION_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
        auto = conn.mode_mapping()["AUTO"]
        assert command(conn, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, auto).result == 0
        reached = []
        while len(reached) < 5:
            msg = conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=10)
            assert msg is not None, f"stalled after reaching {reached}; state {sim.state()}"
            reached.append(msg.seq)
        assert reached == [1, 2, 3, 4, 5]
        assert sim.wait_event("mission_complete", timeout=5) is not None
        current = conn.recv_match(type="MISSION_CURRENT", blocking=True, timeout=5)
        assert current.total == 5 and current.mission_state == M.MISSION_STATE_COMPLETE
        final = sim.state()
        assert final["armed"] is False and final["on_ground"] is True
        assert math.hypot(final["x"], final["y"]) < 150
    records = [json.loads(line) for line in log.read_text().splitlines()]
    states = [r for r in records if r["type"] == "state"]
    events = [r["event"] for r in records if r["type"] == "event"]
    assert {"mission_stored", "arm", "mode", "takeoff", "item_reached", "landed"} <= set(events)
    gaps = [b["t"] - a["t"] for a, b in zip(states, states[1:], strict=False)]
    assert states and max(gaps) <= 1.0 + 1e-6  # >= 1 Hz of simulated time
    assert max(s["alt"] for s in states) > HOME[2] + 50
    assert all({"t", "lat", "lon", "alt", "mode", "armed"} <= set(s) for s in states)


WORLD = """
[home]
lat = 67.28
lon = 14.40
alt = 20.0

[[uav]]
start = [0.0, 0.0, 0.0, 20.0]
goal = [0.0, 300.0]

[[obstacle]]
at = [0.0, 200.0]
half_size = 25.0
known = false

[[obstacle]]
at = [150.0, 150.0]
half_size = 25.0

[radar]
range = 130.0
rate_hz = 1.0
"""


def test_world_radar_reports_contacts_and_the_log_shows_a_flight_through_an_obstacle(tmp_path):
    path = tmp_path / "world.toml"
    path.write_text(WORLD)
    items = [item(0, 0, 0, 0), item(1, 0, 400, 30)]  # straight east, through obstacle 0
    cfg = SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0, speedup=40.0, world=str(path))
    with Sitl(cfg) as sim:
        conn = connect(sim.connect_url)
        home = conn.recv_match(type="HOME_POSITION", blocking=True, timeout=3)
        assert home.altitude == 20000  # home comes from the world file
        assert upload(conn, items) == M.MAV_MISSION_ACCEPTED
        command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        command(conn, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 10)
        contact = conn.recv_match(type="OBSTACLE_DISTANCE_3D", blocking=True, timeout=10)
        assert (
            contact is not None and contact.obstacle_id in (0, 1) and contact.frame == M.MAV_FRAME_LOCAL_NED
        )
        ids = {contact.obstacle_id}
        while len(ids) < 2:
            msg = conn.recv_match(type="OBSTACLE_DISTANCE_3D", blocking=True, timeout=10)
            assert msg is not None
            ids.add(msg.obstacle_id)
        entered = sim.wait_event("inside_obstacle", timeout=10)
        assert entered is not None and entered["obstacle_id"] == 0
        first = sim.events("contact")[0]
        assert math.hypot(first["vehicle_x"] - 0.0, first["vehicle_y"] - 175.0) >= 130 - 25  # seen from range
