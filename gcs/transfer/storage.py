"""What each autopilot keeps of every item field: the one table that read-back verification trusts.

Neither autopilot stores MISSION_ITEM_INT verbatim. ArduPlane (AP_Mission.cpp
`mavlink_int_to_mission_cmd` / `mission_cmd_to_mavlink_int`, AC_PolyFence_loader, AP_Rally) keeps
only the params a command uses, in the integer widths it stores them in, the altitude as whole
centimetres (read back as cm * 0.01f), and collapses the frame to GLOBAL / RELATIVE / TERRAIN. PX4
(mavlink_mission.cpp, `parse_mavlink_mission_item` / `format_mavlink_mission_item`) keeps a
`mission_item_s` per item, which has no slot for some params (take-off pitch on a fixed-wing).

Every entry below was seen on the real autopilot: `tests/real/test_storage_table.py` uploads one
item per entry with distinctive values to ArduPlane 4.7 and PX4 SITL and checks that each field
reads back as its rule predicts.

A rule says how a field comes back (`Kept`) and, for a value sent, what the vehicle gives back
(`stored`). Verification (gcs/transfer/compare.py) accepts a field that reads back as sent or as
the rule predicts. A field the firmware does not store is told to the operator, not failed.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import Enum

from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, RawItem

ARDUPILOT = "ardupilot"
PX4 = "px4"
AUTOPILOT_NAME = {ARDUPILOT: "ArduPlane", PX4: "PX4"}
ANY = -1  # a rule for every command of its mission type
FIELDS = ("frame", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z")


class Kept(Enum):
    AS_SENT = "stored as sent (float32 / int32, the wire types)"
    PACKED = "stored in a narrower integer; reads back predictably changed"
    CENTIMETRES = "stored as whole centimetres"
    NOT_STORED = "not stored: reads back a fixed value, which the operator is told of"
    DEGREES = "an angle, kept in other units: the same direction modulo 360 degrees"
    MEANINGLESS = "means nothing for this item type; whatever reads back is accepted"


def f32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _same(value: float) -> float:
    return value


def _uint(bits: int) -> Callable[[float], float]:
    """C float -> uint8/uint16 as the x86-64 build does it: truncate to int32, keep the low bits.

    So -5.5 reads back 251 from a uint8 (DO_SET_CAM_TRIGG_DIST param3 on ArduPlane 4.7).
    """
    def convert(value: float) -> float:
        if math.isnan(value) or not -2.0**31 <= value < 2.0**31:
            return 0.0
        return float(int(value) & ((1 << bits) - 1))
    return convert


def _int(bits: int) -> Callable[[float], float]:
    """C float -> int8/int16 on x86-64: truncate to int32, keep the low bits, signed (40000 -> -25536)."""
    def convert(value: float) -> float:
        raw = int(_uint(bits)(value))
        return float(raw - (1 << bits) if raw >= 1 << (bits - 1) else raw)
    return convert


def _signed_radius(bits: int) -> Callable[[float], float]:
    """Radius kept as a magnitude plus a counter-clockwise flag."""
    def convert(value: float) -> float:
        magnitude = _uint(16)(abs(value)) if not math.isnan(value) else 0.0
        if bits == 8:
            magnitude = float(int(magnitude) & 0xFF)
        return -magnitude if value < 0 else magnitude
    return convert


def _loiter_turns_word(item: RawItem) -> tuple[int, bool]:
    """NAV_LOITER_TURNS packs turns (low byte) and radius (high byte) into one uint16.

    The turns are MIN(255, param1) as a uint16, so a negative count wraps and fills the radius byte
    too; a radius above 255 m is kept in tens of metres (a flag says so). Seen on ArduPlane 4.7:
    radius 300 -> 300, 256 -> 250, 5000 -> 2550, and turns -2.5 with radius 260.9 -> 2550.
    """
    turns = int(_uint(16)(min(255.0, item.param1))) if not math.isnan(item.param1) else 0
    radius = abs(item.param3) if not math.isnan(item.param3) else 0.0
    tens = radius > 255
    byte = int(min(255.0, radius * 0.1)) if tens else int(radius)
    return (turns | (byte << 8)) & 0xFFFF, tens


def _loiter_turns_count(item: RawItem) -> float:
    return float(_loiter_turns_word(item)[0] & 0xFF)


def _loiter_turns_radius(item: RawItem) -> float:
    word, tens = _loiter_turns_word(item)
    radius = float((word >> 8) * (10 if tens else 1))
    return -radius if item.param3 < 0 else radius


def _zero(_value: float) -> float:
    return 0.0


def _one(_value: float) -> float:
    return 1.0


def _flag(value: float) -> float:
    return 1.0 if value > 0 else 0.0


def _sign(value: float) -> float:
    return -1.0 if value < 0 else 1.0


def _land_dir(value: float) -> float:
    return -1.0 if (not math.isnan(value) and value < 0) else 1.0


def _centimetres(value: float) -> float:
    """ArduPilot: int32 cm = (float)z * 100.0f, truncated; read back as cm * 0.01f in float32."""
    if math.isnan(value):
        return value
    return f32(f32(float(int(f32(f32(value) * 100.0)))) * f32(0.01))


def _whole(value: float) -> float:
    return float(int(value)) if math.isfinite(value) else value


_U8, _U16 = _uint(8), _uint(16)
_BYTE = lambda v: float(min(255, _U16(v)))  # noqa: E731 - one byte of a packed uint16


@dataclass(frozen=True)
class Rule:
    kept: Kept
    stored: Callable[[float], float] = _same
    what: str = ""  # the field's meaning, for the operator ("pitch")
    # Where the stored value depends on other fields of the item (packed words), from the item.
    of_item: Callable[[RawItem], float] | None = None

    def predict(self, item: RawItem, field: str) -> float:
        if self.of_item is not None:
            return self.of_item(item)
        return self.stored(float(getattr(item, field)))


_ITEM_RULES = {_loiter_turns_count, _loiter_turns_radius}


def _param_rule(convert: Callable, what: str) -> Rule:
    if convert is _zero or convert is _one:
        return Rule(Kept.NOT_STORED, convert, what)
    if convert is f32:
        return Rule(Kept.AS_SENT, f32, what)
    if convert in _ITEM_RULES:
        return Rule(Kept.PACKED, what=what, of_item=convert)
    return Rule(Kept.PACKED, convert, what)


# ArduPlane, mission items: command -> (converter, meaning) for param1..param4.
ARDUPLANE_PARAMS: dict[int, tuple[tuple[Callable, str], ...]] = {
    16: ((_zero, "hold time"), (_BYTE, "acceptance radius"), (_BYTE, "pass radius"), (_zero, "yaw")),
    17: ((_zero, "param1"), (_zero, "param2"), (_signed_radius(16), "loiter radius"), (_zero, "yaw")),
    18: ((_loiter_turns_count, "turns"), (_zero, "heading required"),
         (_loiter_turns_radius, "loiter radius"), (_flag, "exit crosstrack")),
    19: ((_U16, "time"), (_zero, "heading required"), (_sign, "loiter direction"),
         (_flag, "exit crosstrack")),
    20: ((_zero, "param1"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    21: ((_U16, "abort altitude"), (_zero, "land mode"), (_zero, "param3"), (_land_dir, "yaw")),
    22: ((_U16, "pitch"), (_zero, "param2"), (_zero, "param3"), (_zero, "yaw")),
    30: ((_U16, "climb or descend"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    31: ((_zero, "heading required"), (_signed_radius(16), "loiter radius"), (_zero, "param3"),
         (_flag, "exit crosstrack")),
    112: ((f32, "delay"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    114: ((f32, "distance"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    177: ((_U16, "jump target"), (_int(16), "repeat count"), (_zero, "param3"), (_zero, "param4")),
    178: ((_U8, "speed type"), (f32, "speed"), (f32, "throttle"), (_zero, "param4")),
    179: ((_U16, "use current"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    181: ((_U8, "relay"), (_U8, "setting"), (_zero, "param3"), (_zero, "param4")),
    183: ((_U8, "servo"), (_U16, "PWM"), (_zero, "param3"), (_zero, "param4")),
    189: ((_zero, "param1"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    201: ((_U16, "ROI mode"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
    206: ((f32, "distance"), (_zero, "shutter"), (_U8, "trigger now"), (_zero, "param4")),
    207: ((_U16, "enable"), (_zero, "param2"), (_zero, "param3"), (_zero, "param4")),
}
# Commands ArduPlane refuses with MAV_MISSION_UNSUPPORTED (seen on 4.7): not in the table.
ARDUPLANE_UNSUPPORTED = frozenset({82, 176})
# Commands whose x/y/z are a location (AP_Mission::stored_in_location).
LOCATION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 179, 189, 201})
# MAV_FRAME as ArduPilot reads it back: everything collapses to the non-INT variants.
FRAME_READBACK = {0: 0, 2: 0, 5: 0, 3: 3, 6: 3, 10: 10, 11: 10}
FENCE_PARAM1 = {5000: (_zero, "param1"), 5001: (_U8, "vertex count"), 5002: (_U8, "vertex count"),
                5003: (f32, "radius"), 5004: (f32, "radius")}

Key = tuple[str, int, int, str]  # (autopilot, mission_type, command or ANY, field)


def _arduplane_rules() -> dict[Key, Rule]:
    rules: dict[Key, Rule] = {}
    m, f, r = MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY
    for command, params in ARDUPLANE_PARAMS.items():
        for index, (convert, what) in enumerate(params, start=1):
            rules[ARDUPILOT, m, command, f"param{index}"] = _param_rule(convert, what)
        if command in LOCATION_COMMANDS:
            rules[ARDUPILOT, m, command, "frame"] = Rule(
                Kept.PACKED, lambda v: float(FRAME_READBACK.get(int(v), int(v))), "frame")
            rules[ARDUPILOT, m, command, "z"] = Rule(Kept.CENTIMETRES, _centimetres, "altitude")
        else:
            for field in ("frame", "x", "y", "z"):  # a DO_ or CONDITION_ command has no position
                rules[ARDUPILOT, m, command, field] = Rule(Kept.MEANINGLESS, _zero, field)
    rules[ARDUPILOT, m, ANY, "autocontinue"] = Rule(Kept.NOT_STORED, _one, "autocontinue")
    for command, (convert, what) in FENCE_PARAM1.items():
        rules[ARDUPILOT, f, command, "param1"] = _param_rule(convert, what)
    for field in ("param2", "param3", "param4"):
        rules[ARDUPILOT, f, ANY, field] = Rule(Kept.NOT_STORED, _zero, field)
        rules[ARDUPILOT, r, ANY, field] = Rule(Kept.NOT_STORED, _zero, field)
    rules[ARDUPILOT, r, ANY, "param1"] = Rule(Kept.NOT_STORED, _zero, "param1")
    rules[ARDUPILOT, f, ANY, "frame"] = Rule(Kept.MEANINGLESS, _zero, "frame")
    rules[ARDUPILOT, f, ANY, "z"] = Rule(Kept.MEANINGLESS, _zero, "altitude")
    rules[ARDUPILOT, f, ANY, "autocontinue"] = Rule(Kept.MEANINGLESS, _zero, "autocontinue")
    rules[ARDUPILOT, r, ANY, "frame"] = Rule(Kept.PACKED, lambda _v: 3.0, "frame")
    rules[ARDUPILOT, r, ANY, "z"] = Rule(Kept.PACKED, _whole, "altitude")
    rules[ARDUPILOT, r, ANY, "autocontinue"] = Rule(Kept.MEANINGLESS, _zero, "autocontinue")
    return rules


def _yaw_degrees(value: float) -> float:
    """PX4 keeps yaw in radians wrapped to [0, 2pi) and gives it back in degrees (-3.3 -> 356.7)."""
    return value % 360.0 if math.isfinite(value) else value


def _f32_int(value: float) -> float:
    return float(int(f32(value))) if math.isfinite(value) else value


# PX4, mission items: command -> param index -> (converter, meaning); params not listed are kept.
PX4_PARAMS: dict[int, dict[int, tuple[Callable, str]]] = {
    16: {3: (_zero, "pass radius"), 4: (_yaw_degrees, "yaw")},
    17: {1: (_zero, "param1"), 2: (_zero, "param2"), 4: (_yaw_degrees, "yaw")},
    19: {2: (_one, "heading required"), 4: (_flag, "exit crosstrack")},
    21: {1: (_zero, "abort altitude"), 2: (_U16, "land mode"), 3: (_zero, "param3"),
         4: (_yaw_degrees, "yaw")},
    # A fixed-wing's mission_item_s has no take-off pitch: FW_TKO_PITCH_MIN applies instead.
    22: {1: (_zero, "pitch"), 2: (_zero, "param2"), 3: (_zero, "param3"), 4: (_yaw_degrees, "yaw")},
    31: {1: (_flag, "heading required"), 3: (_zero, "param3"), 4: (_flag, "exit crosstrack")},
    177: {2: (_U16, "repeat count")},
}
# What PX4 (main, 2026; parse_mavlink_mission_item) takes, by frame class: a global frame
# (0, 3, 5, 6) or MAV_FRAME_MISSION (2). Anything else is MAV_MISSION_UNSUPPORTED, so DO_LAND_START
# and DO_SET_HOME go up in frame 2 (as QGroundControl sends them) and are refused with a position
# frame; terrain frames (10, 11) are UNSUPPORTED_FRAME. Fence vertices and circles (5001-5004) and
# rally points (5100) are refused in a mission, the fence return point (5000) is not (seen on SITL).
PX4_GLOBAL_COMMANDS = frozenset({16, 17, 19, 21, 22, 31, 80, 84, 85, 195, 201, 4501, 5000})
PX4_MISSION_FRAME_COMMANDS = frozenset({
    20, 80, 93, 112, 114, 177, 178, 179, 187, 189, 196, 197, 200, 201, 203, 204, 205, 206, 211,
    214, 260, 530, 532, 534, 1000, 1001, 2000, 2001, 2003, 2500, 2501, 3000, 42600})
PX4_GLOBAL_FRAMES = frozenset({0, 3, 5, 6})
FRAME_MISSION = 2
# DO_SET_ROI's param1 (MAV_ROI) PX4 takes: LOCATION or NONE with a position, else WPNEXT/WPINDEX too.
PX4_ROI_MODES = {True: frozenset({0, 3}), False: frozenset({0, 1, 2})}
PX4_POSITION_COMMANDS = frozenset({16, 17, 19, 21, 22, 31, 84, 85})
# MAV_FRAME to its *_INT twin: how PX4 answers a MISSION_REQUEST_INT for an item with a position
# (mission_item_s keeps only "relative altitude or not", the integer encoding is the reply's).
INT_TWIN = {0: 5, 3: 6, 10: 11, 5: 5, 6: 6, 11: 11}


def _int_twin(frame: float) -> float:
    return float(INT_TWIN.get(int(frame), int(frame)))


def _px4_rules() -> dict[Key, Rule]:
    m, f, r = MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY
    rules: dict[Key, Rule] = {}
    for command, params in PX4_PARAMS.items():
        for index, (convert, what) in params.items():
            angle = convert is _yaw_degrees
            rules[PX4, m, command, f"param{index}"] = (
                Rule(Kept.DEGREES, convert, what) if angle else _param_rule(convert, what))
    for command in PX4_POSITION_COMMANDS:
        rules[PX4, m, command, "frame"] = Rule(Kept.PACKED, _int_twin, "frame")
    for command in (112, 114, 177, 178, 206, 20):  # no position: PX4 keeps x/y as a float
        for field in ("x", "y"):
            rules[PX4, m, command, field] = Rule(Kept.MEANINGLESS, _f32_int, field)
    for field in ("param2", "param3", "param4"):
        rules[PX4, f, ANY, field] = Rule(Kept.NOT_STORED, _zero, field)
        rules[PX4, r, ANY, field] = Rule(Kept.NOT_STORED, _zero, field)
    rules[PX4, f, 5000, "param1"] = Rule(Kept.NOT_STORED, _zero, "param1")
    rules[PX4, r, ANY, "param1"] = Rule(Kept.NOT_STORED, _zero, "param1")
    rules[PX4, f, ANY, "frame"] = Rule(Kept.MEANINGLESS, lambda _v: 5.0, "frame")
    rules[PX4, r, ANY, "frame"] = Rule(Kept.PACKED, _int_twin, "frame")
    rules[PX4, f, ANY, "autocontinue"] = Rule(Kept.MEANINGLESS, _zero, "autocontinue")
    rules[PX4, r, ANY, "autocontinue"] = Rule(Kept.MEANINGLESS, _one, "autocontinue")
    return rules


TABLE: dict[Key, Rule] = {**_arduplane_rules(), **_px4_rules()}


def refusal(autopilot: str, item: RawItem) -> str | None:
    """Why `autopilot` would refuse this mission item on upload, as the end of "does not support
    COMMAND ...", or None if it takes it."""
    if autopilot == ARDUPILOT:
        return "in a mission" if item.command in ARDUPLANE_UNSUPPORTED else None
    if autopilot != PX4:
        return None
    positioned = item.frame in PX4_GLOBAL_FRAMES
    if not positioned and item.frame != FRAME_MISSION:
        return f"in frame {item.frame} (only 0, 2, 3, 5 and 6)"
    if item.command not in PX4_GLOBAL_COMMANDS | PX4_MISSION_FRAME_COMMANDS:
        return "in a mission"
    if positioned and item.command not in PX4_GLOBAL_COMMANDS:
        return f"in frame {item.frame}, only in MAV_FRAME_MISSION (2)"
    if not positioned and item.command not in PX4_MISSION_FRAME_COMMANDS:
        return "in MAV_FRAME_MISSION (2), only with a position (frame 0, 3, 5 or 6)"
    roi_mode = int(item.param1) if math.isfinite(item.param1) else -1
    if item.command in (80, 201) and roi_mode not in PX4_ROI_MODES[positioned]:
        return f"with ROI mode (param1) {item.param1:g} in frame {item.frame}"
    return None


_AS_SENT = Rule(Kept.AS_SENT)


def rule(autopilot: str, item: RawItem, field: str) -> Rule:
    """How `autopilot` keeps `field` of `item`; as sent where the table says nothing."""
    for command in (item.command, ANY):
        found = TABLE.get((autopilot, item.mission_type, command, field))
        if found is not None:
            return found
    return _AS_SENT


def readback(item: RawItem, autopilot: str = ARDUPILOT) -> RawItem:
    """The item as `autopilot` returns it on download, as far as the table predicts it."""
    changes = {field: rule(autopilot, item, field).predict(item, field) for field in FIELDS}
    for field in ("frame", "autocontinue", "x", "y"):
        changes[field] = int(changes[field])
    return replace(item, current=0, **changes)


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
