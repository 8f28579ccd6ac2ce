"""What ArduPlane gives back for an item it stored: the one place that knows AP_Mission's packing.

ArduPilot does not keep MISSION_ITEM_INT verbatim (AP_Mission.cpp `mavlink_int_to_mission_cmd` /
`mission_cmd_to_mavlink_int`; AC_PolyFence_loader; AP_Rally): each command keeps only the params it
uses, in the integer widths it stores them in (C float -> unsigned truncation, saturating), the
altitude in whole centimetres, and the frame collapses to GLOBAL / GLOBAL_RELATIVE_ALT /
GLOBAL_TERRAIN_ALT. Verification predicts the read-back with these rules and then demands equality,
so it accepts exactly what the autopilot changes and nothing else.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import replace

from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, RawItem

# MAV_FRAME as ArduPilot reads it back: everything collapses to the non-INT variants.
FRAME_READBACK = {0: 0, 2: 0, 5: 0, 3: 3, 6: 3, 10: 10, 11: 10}
# Commands whose x/y/z are a location (AP_Mission::stored_in_location).
LOCATION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 179, 189, 201})


def f32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _uint(bits: int) -> Callable[[float], float]:
    def convert(value: float) -> float:
        if math.isnan(value) or value <= 0:
            return 0.0
        return float(min(int(value), (1 << bits) - 1))
    return convert


def _int(bits: int) -> Callable[[float], float]:
    def convert(value: float) -> float:
        if math.isnan(value):
            return 0.0
        limit = 1 << (bits - 1)
        return float(max(-limit, min(int(value), limit - 1)))
    return convert


def _signed_radius(bits: int) -> Callable[[float], float]:
    """Radius kept as a magnitude plus a counter-clockwise flag."""
    def convert(value: float) -> float:
        magnitude = _uint(16)(abs(value)) if not math.isnan(value) else 0.0
        if bits == 8:
            magnitude = float(int(magnitude) & 0xFF)
        return -magnitude if value < 0 else magnitude
    return convert


def _zero(_value: float) -> float:
    return 0.0


def _flag(value: float) -> float:
    return 1.0 if value > 0 else 0.0


def _sign(value: float) -> float:
    return -1.0 if value < 0 else 1.0


def _land_dir(value: float) -> float:
    return -1.0 if (not math.isnan(value) and value < 0) else 1.0


_U8, _U16 = _uint(8), _uint(16)
_BYTE = lambda v: float(min(255, _U16(v)))  # noqa: E731 - one byte of a packed uint16

# command -> converters for param1..param4 (ArduPlane)
PARAMS: dict[int, tuple[Callable[[float], float], ...]] = {
    16: (_zero, _BYTE, _BYTE, _zero),  # NAV_WAYPOINT: acceptance and pass radius, whole metres
    17: (_zero, _zero, _signed_radius(16), _zero),  # NAV_LOITER_UNLIM
    18: (lambda v: float(int(_U16(v)) & 0xFF), _zero, _signed_radius(8), _flag),  # NAV_LOITER_TURNS
    19: (_U16, _zero, _sign, _flag),  # NAV_LOITER_TIME
    20: (_zero,) * 4,  # NAV_RETURN_TO_LAUNCH
    21: (_U16, _zero, _zero, _land_dir),  # NAV_LAND
    22: (_U16, _zero, _zero, _zero),  # NAV_TAKEOFF
    30: (_U16, _zero, _zero, _zero),  # NAV_CONTINUE_AND_CHANGE_ALT
    31: (_zero, _signed_radius(16), _zero, _flag),  # NAV_LOITER_TO_ALT
    82: (_U16, _zero, _zero, _zero),  # NAV_SPLINE_WAYPOINT
    112: (f32, _zero, _zero, _zero),  # CONDITION_DELAY
    114: (f32, _zero, _zero, _zero),  # CONDITION_DISTANCE
    176: (_U16, _zero, _zero, _zero),  # DO_SET_MODE
    177: (_U16, _int(16), _zero, _zero),  # DO_JUMP
    178: (_U8, f32, f32, _zero),  # DO_CHANGE_SPEED
    179: (_U16, _zero, _zero, _zero),  # DO_SET_HOME
    181: (_U8, _int(8), _zero, _zero),  # DO_SET_RELAY
    183: (_U8, _U16, _zero, _zero),  # DO_SET_SERVO
    189: (_zero,) * 4,  # DO_LAND_START
    201: (_U16, _zero, _zero, _zero),  # DO_SET_ROI
    206: (f32, _zero, _zero, _zero),  # DO_SET_CAM_TRIGG_DIST
    207: (_U16, _zero, _zero, _zero),  # DO_FENCE_ENABLE
}
FENCE_PARAM1 = {5000: _zero, 5001: _U8, 5002: _U8, 5003: f32, 5004: f32}


def readback(item: RawItem) -> RawItem:
    """The item as ArduPlane returns it on download (unknown commands: unchanged, it rejects them)."""
    if item.mission_type == MISSION_TYPE_FENCE:
        if item.command not in FENCE_PARAM1:
            return item
        param1 = FENCE_PARAM1[item.command](item.param1)
        return replace(item, frame=0, current=0, autocontinue=1, param1=param1, param2=0.0, param3=0.0,
                       param4=0.0, z=0.0)
    if item.mission_type == MISSION_TYPE_RALLY:
        return replace(item, frame=3, current=0, autocontinue=1, param1=0.0, param2=0.0, param3=0.0,
                       param4=0.0, z=float(int(item.z)) if not math.isnan(item.z) else item.z)
    converters = PARAMS.get(item.command)
    if converters is None:
        return item
    p1, p2, p3, p4 = (convert(value) for convert, value in
                      zip(converters, (item.param1, item.param2, item.param3, item.param4), strict=True))
    stored = replace(item, current=0, autocontinue=1, param1=p1, param2=p2, param3=p3, param4=p4)
    if item.command not in LOCATION_COMMANDS:
        return replace(stored, frame=0, x=0, y=0, z=0.0)
    z = f32(int(f32(item.z) * 100.0) / 100.0) if not math.isnan(item.z) else item.z
    return replace(stored, frame=FRAME_READBACK.get(item.frame, item.frame), z=z)


def for_restore(item: RawItem) -> RawItem:
    """An item that ArduPlane stores exactly as `item` reads (for putting a backup back).

    ArduPlane truncates altitude * 100 (in float32) to whole centimetres, so its own read-back of
    80.67 m (float32 80.669998...) would be stored as 80.66 m when sent again; half a centimetre
    away from zero lands the truncation on the intended centimetre.
    """
    if item.mission_type != 0 or item.command not in LOCATION_COMMANDS or math.isnan(item.z):
        return item
    centimetres = round(item.z * 100.0)
    nudge = 0.5 if centimetres >= 0 else -0.5
    return replace(item, z=(centimetres + nudge) / 100.0)
