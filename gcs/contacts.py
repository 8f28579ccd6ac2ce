"""Radar contacts: decoding, tracking and the conflict test against the remaining path.

A contact is a point in the local frame (x north, y east of home, metres) with an id, like the
thesis's obstacles (ch. 3.9: "every obstacle is represented as a point with a safety margin to each
side"). It arrives as OBSTACLE_DISTANCE_3D (ardupilotmega; the vehicle's own radar), ADSB_VEHICLE
(traffic) or a JSON line from an external radar. Decoders take message objects and a frame
converter, never sockets, so every path here is testable without a link.

Tracking follows the two designs of thesis 4.2: REMEMBER keeps every contact for the rest of the
flight (stationary obstacles; a contact is news only when first seen or moved beyond a threshold),
FRESH forgets what it has not seen lately and treats every sighting as new (slowly moving obstacles).
Either way a sighting only leads to a re-plan if it conflicts with the path still to be flown.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import Enum

from shapely.geometry import LineString, Point, Polygon

from gcs.errors import GcsError

# (lat_deg, lon_deg) -> (x north, y east) in metres around home.
ToLocal = Callable[[float, float], tuple[float, float]]

MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_LOCAL_OFFSET_NED = 7
MAV_FRAME_BODY_FRD = 12


class ContactError(GcsError):
    """A contact message that cannot be understood (names the field)."""


@dataclass(frozen=True, kw_only=True)
class Contact:
    id: str  # source-qualified: "radar:3", "adsb:4840D6", "ext:r1"
    x: float
    y: float
    t: float  # receive time on the GCS clock, seconds
    source: str  # "radar" | "adsb" | "ext"
    half_size: float | None = None  # when the sensor reports a size; else the configured default
    vx: float = 0.0
    vy: float = 0.0

    @property
    def position(self) -> tuple[float, float]:
        return (self.x, self.y)


@dataclass(frozen=True, kw_only=True)
class VehiclePose:
    """Where the vehicle is, for sensors that report relative to it."""

    x: float
    y: float
    heading_rad: float  # from north, clockwise


def decode_obstacle_distance_3d(msg: object, t: float, pose: VehiclePose | None) -> Contact:
    """OBSTACLE_DISTANCE_3D -> Contact. LOCAL_NED is relative to home (our local origin),
    LOCAL_OFFSET_NED and BODY_FRD relative to the vehicle (BODY_FRD also rotated by its heading).

    The message has no size field; a radar that knows the obstacle's extent puts its half size in
    `min_distance` (our simulator does, see sitl/radar.py), and that becomes the contact's half_size.
    A sensor that reports its own minimum range there must send 0 instead, or it will be taken as
    the obstacle's size; with 0 the flight uses its configured contact size."""
    frame = int(msg.frame)
    x, y = float(msg.x), float(msg.y)
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ContactError("OBSTACLE_DISTANCE_3D has a non-finite x or y.")
    if frame == MAV_FRAME_LOCAL_NED:
        pass
    elif frame in (MAV_FRAME_LOCAL_OFFSET_NED, MAV_FRAME_BODY_FRD):
        if pose is None:
            raise ContactError(
                f"OBSTACLE_DISTANCE_3D in frame {frame} is relative to the vehicle, "
                "but no vehicle position is known yet."
            )
        if frame == MAV_FRAME_BODY_FRD:
            c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
            x, y = c * x - s * y, s * x + c * y
        x, y = pose.x + x, pose.y + y
    else:
        raise ContactError(f"OBSTACLE_DISTANCE_3D frame {frame} is not supported (use 1, 7 or 12).")
    size = float(msg.min_distance)
    half = size if math.isfinite(size) and size > 0 else None
    return Contact(id=f"radar:{int(msg.obstacle_id)}", x=x, y=y, t=t, source="radar", half_size=half)


def decode_adsb_vehicle(msg: object, t: float, to_local: ToLocal) -> Contact:
    """ADSB_VEHICLE (traffic) -> Contact, with velocity from heading and horizontal speed."""
    lat, lon = msg.lat / 1e7, msg.lon / 1e7
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ContactError(f"ADSB_VEHICLE lat/lon out of range: {lat}, {lon}.")
    x, y = to_local(lat, lon)
    heading = math.radians(msg.heading / 100.0)
    speed = msg.hor_velocity / 100.0
    return Contact(
        id=f"adsb:{int(msg.ICAO_address):06X}", x=x, y=y, t=t, source="adsb",
        vx=speed * math.cos(heading), vy=speed * math.sin(heading),
    )


def decode_json_line(line: bytes | str, t: float, to_local: ToLocal) -> Contact:
    """One external-radar JSON line -> Contact.

    Form: {"id": "r1", "x": north_m, "y": east_m} or {"id": "r1", "lat": deg, "lon": deg};
    optional "half_size" (m), "vx", "vy" (m/s).
    """
    try:
        d = json.loads(line)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ContactError(f"radar line is not JSON: {exc}.") from None
    if not isinstance(d, dict):
        raise ContactError("radar line must be a JSON object.")
    if "id" not in d:
        raise ContactError("radar line lacks the field 'id'.")

    def num(key: str) -> float:
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ContactError(f"radar line field '{key}' must be a finite number, got {v!r}.")
        return float(v)

    if "x" in d and "y" in d:
        x, y = num("x"), num("y")
    elif "lat" in d and "lon" in d:
        lat, lon = num("lat"), num("lon")
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise ContactError(f"radar line field 'lat'/'lon' out of range: {lat}, {lon}.")
        x, y = to_local(lat, lon)
    else:
        raise ContactError("radar line needs 'x' and 'y' or 'lat' and 'lon'.")
    half = num("half_size") if "half_size" in d else None
    if half is not None and half <= 0:
        raise ContactError(f"radar line field 'half_size' must be positive, got {half}.")
    return Contact(
        id=f"ext:{d['id']}", x=x, y=y, t=t, source="ext", half_size=half,
        vx=num("vx") if "vx" in d else 0.0, vy=num("vy") if "vy" in d else 0.0,
    )


class Policy(Enum):
    REMEMBER = "remember"  # thesis 4.2 design 1: stationary obstacles, kept for the whole flight
    FRESH = "fresh"  # thesis 4.2 design 2: every sighting is new, unseen contacts are forgotten


class ContactTracker:
    """Which contacts are news, and which the planner must avoid now.

    Times are whatever clock the caller passes as `at` and `now` -- the flight passes the vehicle's
    (time_boot_ms), so FRESH forgets after `forget_after_s` seconds of flight, not of wall time, and
    a simulator's speed-up changes nothing. Without `at` the contact's receive time `t` is used."""

    def __init__(self, *, policy: Policy, move_threshold_m: float = 20.0, forget_after_s: float = 3.0):
        self.policy = policy
        self.move_threshold_m = move_threshold_m
        self.forget_after_s = forget_after_s
        self._known: dict[str, Contact] = {}
        self._seen: dict[str, float] = {}

    def observe(self, c: Contact, at: float | None = None) -> str | None:
        """Record a sighting at time `at`; return "new", "moved" or None when it tells nothing new."""
        old = self._known.get(c.id)
        self._seen[c.id] = c.t if at is None else at
        if self.policy is Policy.FRESH or old is None:
            self._known[c.id] = c
            return "new"
        if math.dist(old.position, c.position) > self.move_threshold_m:
            self._known[c.id] = c
            return "moved"
        # Keep the first position (radar noise should not drift a stationary obstacle) but note
        # the sighting time.
        self._known[c.id] = replace(old, t=c.t)
        return None

    def active(self, now: float) -> list[Contact]:
        """The contacts the planner must avoid at time `now` (same clock as `at`)."""
        if self.policy is Policy.FRESH:
            gone = [k for k, seen in self._seen.items() if now - seen > self.forget_after_s]
            for k in gone:
                self._known.pop(k, None)
                self._seen.pop(k, None)
        return list(self._known.values())


def square(center: tuple[float, float], half_size: float) -> tuple[tuple[float, float], ...]:
    """Counter-clockwise square around a point, as the thesis models each obstacle."""
    x, y = center
    h = half_size
    return ((x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h))


def conflicts(region: Sequence[tuple[float, float]], path: Sequence[tuple[float, float]]) -> bool:
    """True when the polyline `path` (vehicle position first) touches the polygon `region`."""
    poly = Polygon(region)
    if len(path) == 0:
        return False
    if len(path) == 1:
        return poly.intersects(Point(path[0]))
    return poly.intersects(LineString(path))
