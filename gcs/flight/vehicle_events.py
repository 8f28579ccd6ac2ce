"""What a vehicle's messages say, as small typed events: the one place a live flight's pymavlink
messages are taken apart (units, scaling, mode names), so `LiveFlight` decides on values.

Radar messages stay whole (`ContactMessage`): decoding them needs the flight's own pose and frame
(gcs.contacts), which only the flight has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil

NO_ORIGIN_E7 = 100_000  # degE7: within 0.01 deg of 0, 0 a position is "no origin yet" (ArduPlane)
NO_HEADING_CDEG = 65535  # GLOBAL_POSITION_INT.hdg when the vehicle does not know it


@dataclass(frozen=True)
class PositionFix:
    lat: float  # degrees
    lon: float
    vn: float  # m/s over the ground
    ve: float
    relative_alt_m: float  # above home
    vehicle_time_s: float  # the vehicle's clock (time_boot_ms)
    heading_deg: float | None = None  # degrees true, where the nose points (None: not known)


@dataclass(frozen=True)
class MissionCurrent:
    seq: int
    mission_state: int  # MAVLink MISSION_STATE (0: not reported)


@dataclass(frozen=True)
class ItemReached:
    seq: int


@dataclass(frozen=True)
class StatusText:
    text: str
    severity: int


@dataclass(frozen=True)
class WindEstimate:
    speed: float  # m/s
    from_deg: float  # the direction it blows from, degrees true (ArduPilot's WIND.direction)


@dataclass(frozen=True)
class Heading:
    """Where the nose points, degrees true: ATTITUDE's yaw, or VFR_HUD's heading (`from_hud`)."""

    degrees: float
    from_hud: bool = False


@dataclass(frozen=True)
class Heartbeat:
    mode: str  # pymavlink's name for it (AUTO, MISSION, GUIDED, ...)
    armed: bool


@dataclass(frozen=True)
class ContactMessage:
    """OBSTACLE_DISTANCE_3D or ADSB_VEHICLE, for gcs.contacts to decode."""

    kind: str
    msg: Any


VehicleEvent = (PositionFix | MissionCurrent | ItemReached | StatusText | WindEstimate | Heading
                | Heartbeat | ContactMessage)


def event_of(msg: Any) -> VehicleEvent | None:
    """The event a message from the vehicle carries; None for what a flight does not follow (and
    for a ground station's heartbeat, or a fix from before the vehicle's EKF had an origin)."""
    kind = msg.get_type()
    if kind == "GLOBAL_POSITION_INT":
        if abs(msg.lat) < NO_ORIGIN_E7 and abs(msg.lon) < NO_ORIGIN_E7:
            # Until its EKF has an origin ArduPlane streams GLOBAL_POSITION_INT within metres of
            # 0, 0 (its dead-reckoned offset, seen on 4.7 SITL): no fix, and taken as one it would
            # put the vehicle thousands of km away.
            return None
        heading = None if msg.hdg == NO_HEADING_CDEG else msg.hdg / 100.0 % 360.0
        return PositionFix(lat=msg.lat / 1e7, lon=msg.lon / 1e7, vn=msg.vx / 100.0, ve=msg.vy / 100.0,
                           relative_alt_m=msg.relative_alt / 1000.0, vehicle_time_s=msg.time_boot_ms / 1000.0,
                           heading_deg=heading)
    if kind == "MISSION_CURRENT":
        return MissionCurrent(seq=int(msg.seq), mission_state=int(getattr(msg, "mission_state", 0)))
    if kind == "MISSION_ITEM_REACHED":
        return ItemReached(seq=int(msg.seq))
    if kind == "STATUSTEXT":
        return StatusText(text=str(msg.text).strip("\x00 "), severity=int(msg.severity))
    if kind == "WIND":
        return WindEstimate(speed=float(msg.speed), from_deg=float(msg.direction) % 360.0)
    if kind == "ATTITUDE":
        return Heading(degrees=math.degrees(msg.yaw) % 360.0)
    if kind == "VFR_HUD":
        return Heading(degrees=float(msg.heading) % 360.0, from_hud=True)
    if kind == "HEARTBEAT" and msg.autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
        return Heartbeat(mode=mavutil.mode_string_v10(msg),
                         armed=bool(msg.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
    if kind in ("OBSTACLE_DISTANCE_3D", "ADSB_VEHICLE"):
        return ContactMessage(kind=kind, msg=msg)
    return None
