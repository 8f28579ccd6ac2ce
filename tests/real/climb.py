"""A take-off flown with pymavlink alone: how far along and off its launch heading a plane goes
while climbing, so the launch model (planning/launch.py) is checked against the real autopilot
and the simulator against both."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from missions.commands import MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from missions.items import MissionItem
from planning.geodesy import LocalFrame
from tests.real.raw import RawLink
from tests.real.waypoint_flight import arm_and_auto

AHEAD_M = 1500.0  # the waypoint after the take-off, straight ahead: nothing to turn for
REACHED_M = 0.5


@dataclass(frozen=True)
class Climb:
    heights: list[tuple[float, float, float]]  # (along, across, relative altitude) per fix
    done_along: float  # along the heading where the take-off item ended

    def along_at(self, altitude: float) -> float:
        """Ground track along the heading when the climb first reached `altitude` (within the
        0.5 m an autopilot calls reached: a climb that levels off exactly on it may report
        59.999 m for a while)."""
        return next(a for a, _, h in self.heights if h >= altitude - REACHED_M)

    def max_across(self) -> float:
        return max(abs(c) for a, c, _ in self.heights if a <= self.done_along)


def fly_take_off(url: str, home: tuple[float, float, float], heading_deg: float, altitude: float,
                 *, timeout_s: float = 90.0) -> Climb:
    frame = LocalFrame(*home)
    h = math.radians(heading_deg)
    ahead = frame.point_to_geodetic(AHEAD_M * math.cos(h), AHEAD_M * math.sin(h))
    items = [
        MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=0, lat_deg=home[0], lon_deg=home[1], alt_m=home[2],
                    hold_time_s=0.0, acceptance_radius_m=0.0, pass_radius_m=0.0, yaw_deg=0.0),
        MissionItem(command=MAV_CMD_NAV_TAKEOFF, frame=3, lat_deg=home[0], lon_deg=home[1], alt_m=altitude,
                    takeoff_flags=0, pitch_deg=15.0, yaw_deg=0.0),
        MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=3, lat_deg=ahead[0], lon_deg=ahead[1], alt_m=altitude,
                    hold_time_s=0.0, acceptance_radius_m=0.0, pass_radius_m=0.0, yaw_deg=0.0),
    ]
    with RawLink(url) as r:
        assert r.upload([it.to_raw(seq) for seq, it in enumerate(items)]) == 0
        m = r.link
        end = time.monotonic() + timeout_s
        arm_and_auto(r, end)
        heights: list[tuple[float, float, float]] = []
        done: float | None = None
        current = None
        while time.monotonic() < end:
            msg = m.recv_match(type=["GLOBAL_POSITION_INT", "MISSION_CURRENT"], blocking=True, timeout=1.0)
            if msg is None:
                continue
            if msg.get_type() == "MISSION_CURRENT":
                if msg.seq != current and msg.seq == 2 and heights:
                    done = heights[-1][0]
                current = msg.seq
            elif abs(msg.lat) > 100_000:
                n, e = frame.point_to_local(msg.lat / 1e7, msg.lon / 1e7)
                heights.append((n * math.cos(h) + e * math.sin(h), -n * math.sin(h) + e * math.cos(h),
                                msg.relative_alt / 1000.0))
                if done is not None and heights[-1][0] > done + 100.0:
                    return Climb(heights, done)
    raise AssertionError(f"the take-off to {altitude} m did not end within {timeout_s} s")
