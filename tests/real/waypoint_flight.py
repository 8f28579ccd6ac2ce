"""A take-off and a list of waypoints flown with pymavlink alone, every position fix recorded, so
the tracking model (planning/tracking.py) is compared with the track the real autopilot flies."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from missions.commands import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from missions.items import MissionItem
from planning.geodesy import LocalFrame
from tests.real.raw import RawLink

ARDUPLANE_AUTO = 10


@dataclass(frozen=True)
class Flown:
    fixes: list[tuple[float, float, float, float, float]]  # (t, north, east, heading deg, ground speed)
    started: list[int]  # index into fixes where each mission item (by seq) became current

    def from_seq(self, seq: int) -> list[tuple[float, float, float, float, float]]:
        return self.fixes[self.started[seq]:] if seq < len(self.started) else []


def arm_and_auto(r: RawLink, end: float) -> None:
    """Arm (retrying while the pre-arm checks settle after boot) and switch ArduPlane to AUTO."""
    m = r.link
    while True:
        m.mav.command_long_send(r.sysid, r.compid, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
        if ack is not None and ack.command == 400 and ack.result == 0:
            break
        assert time.monotonic() < end, "the vehicle never armed"
        r.drain(1.0)
    m.mav.command_long_send(r.sysid, r.compid, 176, 0, 1, ARDUPLANE_AUTO, 0, 0, 0, 0, 0)


def fly_waypoints(url: str, home: tuple[float, float, float], heading_deg: float, altitude: float,
                  waypoints: list[tuple[float, float, float]], *, timeout_s: float = 240.0) -> Flown:
    """Take off along `heading_deg` to `altitude`, then fly (north, east, acceptance m) in turn.
    Mission seq: 0 home, 1 take-off, 2.. the waypoints. Ends once the last one is passed."""
    frame = LocalFrame(*home)
    items = [
        MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2],
                    hold_time_s=0.0, acceptance_radius_m=0.0, pass_radius_m=0.0, yaw_deg=0.0),
        MissionItem(command=MAV_CMD_NAV_TAKEOFF, frame=3, lat_deg=home[0], lon_deg=home[1], alt_m=altitude,
                    takeoff_flags=0, pitch_deg=15.0, yaw_deg=0.0),
    ]
    for n, e, accept in waypoints:
        lat, lon = frame.point_to_geodetic(n, e)
        items.append(MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=3, lat_deg=lat, lon_deg=lon,
                                 alt_m=altitude, hold_time_s=0.0, acceptance_radius_m=float(accept),
                                 pass_radius_m=0.0, yaw_deg=0.0))
    last = len(items) - 1
    with RawLink(url) as r:
        assert r.upload([it.to_raw(seq) for seq, it in enumerate(items)]) == 0
        m = r.link
        end = time.monotonic() + timeout_s
        arm_and_auto(r, end)
        fixes: list[tuple[float, float, float, float, float]] = []
        started: list[int] = [0, 0]
        current = None
        while time.monotonic() < end:
            msg = m.recv_match(type=["GLOBAL_POSITION_INT", "MISSION_CURRENT", "MISSION_ITEM_REACHED"],
                               blocking=True, timeout=1.0)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "MISSION_CURRENT" and msg.seq != current:
                current = msg.seq
                while len(started) <= current:
                    started.append(len(fixes))
            elif kind == "MISSION_ITEM_REACHED" and msg.seq == last:
                return Flown(fixes, started)
            elif kind == "GLOBAL_POSITION_INT" and abs(msg.lat) > 100_000:
                n, e = frame.point_to_local(msg.lat / 1e7, msg.lon / 1e7)
                fixes.append((msg.time_boot_ms / 1000.0, n, e, math.degrees(math.atan2(msg.vy, msg.vx)),
                              math.hypot(msg.vx, msg.vy) / 100.0))
    raise AssertionError(f"the waypoints were not all flown within {timeout_s} s")
