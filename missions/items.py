"""Mission items: the raw wire form shared by every transfer backend and file format.

`RawItem` mirrors MAVLink's MISSION_ITEM_INT field for field (lat/lon as degrees x 1e7), so that
what is compared after an upload is exactly what crossed the link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from missions.commands import FENCE_RALLY_POSITION, GLOBAL_FRAMES, NAV_TO_POSITION, command_name, xy_scale

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2
# Params and z travel as float32 in MISSION_ITEM_INT: a larger value cannot be packed at all.
FLOAT32_MAX = 3.4028234663852886e38


@dataclass(frozen=True, kw_only=True)
class RawItem:
    """One MISSION_ITEM_INT, independent of pymavlink."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude in degrees * 1e7 (or local x for LOCAL frames)
    y: int = 0  # longitude in degrees * 1e7
    z: float = 0.0  # altitude in metres, datum given by frame
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7


@dataclass(frozen=True, kw_only=True)
class MissionSet:
    """Everything one vehicle gets: mission, geofence and rally points, each as raw items."""

    mission: tuple[RawItem, ...] = ()
    fence: tuple[RawItem, ...] = ()
    rally: tuple[RawItem, ...] = ()


# --- The mission model: what an item means, in named units -------------------------------------

# Which named field each of param1..param4 holds, per command (None: reserved/empty slot).
_PARAM_LAYOUT: dict[int, tuple[str | None, str | None, str | None, str | None]] = {
    16: ("hold_time_s", "acceptance_radius_m", "pass_radius_m", "yaw_deg"),  # NAV_WAYPOINT
    17: (None, None, "loiter_radius_m", "yaw_deg"),  # NAV_LOITER_UNLIM
    18: ("turns", "heading_required", "loiter_radius_m", "xtrack_exit"),  # NAV_LOITER_TURNS
    19: ("hold_time_s", "heading_required", "loiter_radius_m", "xtrack_exit"),  # NAV_LOITER_TIME
    20: (None, None, None, None),  # NAV_RETURN_TO_LAUNCH
    21: ("abort_alt_m", "land_mode", None, "yaw_deg"),  # NAV_LAND
    22: ("pitch_deg", None, "takeoff_flags", "yaw_deg"),  # NAV_TAKEOFF
    31: ("heading_required", "loiter_radius_m", None, "xtrack_exit"),  # NAV_LOITER_TO_ALT
    178: ("speed_type", "speed_m_s", "throttle_pct", None),  # DO_CHANGE_SPEED
    5000: (None, None, None, None),  # NAV_FENCE_RETURN_POINT
    5001: ("vertex_count", "inclusion_group", None, None),  # FENCE_POLYGON_VERTEX_INCLUSION
    5002: ("vertex_count", None, None, None),  # FENCE_POLYGON_VERTEX_EXCLUSION
    5003: ("radius_m", "inclusion_group", None, None),  # FENCE_CIRCLE_INCLUSION
    5004: ("radius_m", None, None, None),  # FENCE_CIRCLE_EXCLUSION
    5100: (None, None, None, None),  # NAV_RALLY_POINT
}
# Commands whose x/y/z are a position (the rest leave them 0).
_LOCATED = NAV_TO_POSITION | FENCE_RALLY_POSITION
_INT_FIELDS = frozenset({"vertex_count", "inclusion_group", "speed_type", "land_mode",
                         "heading_required", "takeoff_flags"})


@dataclass(frozen=True, kw_only=True)
class MissionItem:
    """One mission, fence or rally item in named units; None means unset (NaN on the wire).

    Parameters a command gives a meaning get a named field (which fields belong to which command
    is MAVLink's MAV_CMD table, see _PARAM_LAYOUT). Commands without a layout here, or raw items
    that put values into slots their command leaves empty, keep them in `params` instead, so every
    RawItem converts to a MissionItem and back unchanged. lat_deg/lon_deg become the 1e-7 degree
    integers of MISSION_ITEM_INT (for the rarely used LOCAL frames they carry x/y in metres).
    """

    command: int
    frame: int = 6  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_m: float | None = None
    hold_time_s: float | None = None
    acceptance_radius_m: float | None = None
    pass_radius_m: float | None = None
    yaw_deg: float | None = None
    loiter_radius_m: float | None = None  # positive clockwise, negative counter-clockwise
    turns: float | None = None
    heading_required: int | None = None
    xtrack_exit: float | None = None
    abort_alt_m: float | None = None
    land_mode: int | None = None
    pitch_deg: float | None = None
    takeoff_flags: int | None = None
    speed_type: int | None = None  # 0 airspeed, 1 ground speed
    speed_m_s: float | None = None
    throttle_pct: float | None = None
    vertex_count: int | None = None
    inclusion_group: int | None = None
    radius_m: float | None = None
    params: tuple[float | None, float | None, float | None, float | None] | None = None
    autocontinue: bool = True
    current: bool = False

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"MissionItem.{name} is {value}; use None for unset")
        if (self.lat_deg is None) != (self.lon_deg is None):
            raise ValueError("MissionItem needs both lat_deg and lon_deg or neither")
        if self.frame in GLOBAL_FRAMES and self.lat_deg is not None:
            if not -90.0 <= self.lat_deg <= 90.0:
                raise ValueError(f"MissionItem.lat_deg {self.lat_deg} outside -90..90")
            if not -180.0 <= self.lon_deg <= 180.0:  # type: ignore[operator]
                raise ValueError(f"MissionItem.lon_deg {self.lon_deg} outside -180..180")
        layout = _PARAM_LAYOUT.get(self.command)
        named = {n for n in (layout or ()) if n}
        for name in _NAMED_PARAMS - named:
            if getattr(self, name) is not None:
                raise ValueError(f"MissionItem.{name} means nothing to {command_name(self.command)}")
        if layout is None and self.params is None:
            object.__setattr__(self, "params", (None, None, None, None))

    def to_raw(self, seq: int, mission_type: int = MISSION_TYPE_MISSION) -> RawItem:
        if self.params is not None:
            values = [math.nan if p is None else float(p) for p in self.params]
        else:
            layout = _PARAM_LAYOUT[self.command]
            values = [_wire(getattr(self, n)) if n else 0.0 for n in layout]
        scale = xy_scale(self.frame)
        return RawItem(
            seq=seq, frame=self.frame, command=self.command, current=int(self.current),
            autocontinue=int(self.autocontinue), param1=values[0], param2=values[1],
            param3=values[2], param4=values[3],
            x=0 if self.lat_deg is None else round(self.lat_deg * scale),
            y=0 if self.lon_deg is None else round(self.lon_deg * scale),
            z=0.0 if self.alt_m is None else float(self.alt_m), mission_type=mission_type,
        )

    @classmethod
    def from_raw(cls, raw: RawItem) -> MissionItem:
        values = (raw.param1, raw.param2, raw.param3, raw.param4)
        layout = _PARAM_LAYOUT.get(raw.command)
        fields: dict[str, object] = {}
        located = raw.command in _LOCATED or layout is None or raw.x or raw.y
        if located:
            scale = xy_scale(raw.frame)
            fields.update(lat_deg=raw.x / scale, lon_deg=raw.y / scale, alt_m=float(raw.z))
        elif raw.z != 0.0:
            fields["alt_m"] = float(raw.z)
        exact = layout is not None and all(
            name is not None or value == 0.0 for name, value in zip(layout, values, strict=True))
        exact = exact and all(_fits(name, v) for name, v in zip(layout or (), values, strict=False) if name)
        if exact:
            for name, value in zip(layout, values, strict=True):  # type: ignore[arg-type]
                if name:
                    fields[name] = _named(name, value)
        else:
            fields["params"] = tuple(None if math.isnan(v) else float(v) for v in values)
        return cls(command=raw.command, frame=raw.frame, autocontinue=bool(raw.autocontinue),
                   current=bool(raw.current), **fields)  # type: ignore[arg-type]


_NAMED_PARAMS = frozenset(n for layout in _PARAM_LAYOUT.values() for n in layout if n)


def _wire(value: float | int | None) -> float:
    return math.nan if value is None else float(value)


def _fits(name: str, value: float) -> bool:
    """A named field can hold the wire value exactly (integers stay integers, no infinities)."""
    if math.isnan(value):
        return True
    if not math.isfinite(value):
        return False
    return name not in _INT_FIELDS or float(value).is_integer()


def _named(name: str, value: float) -> float | int | None:
    if math.isnan(value):
        return None
    return int(value) if name in _INT_FIELDS else float(value)


def raw_items_equal(a: Sequence[RawItem], b: Sequence[RawItem]) -> bool:
    """Item lists equal field by field, a NaN param equal to a NaN param (both mean unset)."""
    if len(a) != len(b):
        return False
    for p, q in zip(a, b, strict=True):
        for name in RawItem.__dataclass_fields__:
            u, v = getattr(p, name), getattr(q, name)
            if u != v and not (isinstance(u, float) and isinstance(v, float)
                               and math.isnan(u) and math.isnan(v)):
                return False
    return True
