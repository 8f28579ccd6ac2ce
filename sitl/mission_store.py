"""What an autopilot keeps of an uploaded mission item, and what it gives back on download.

ArduPilot does not store MISSION_ITEM_INT verbatim: AP_Mission packs each command into 15 bytes
(`mavlink_int_to_mission_cmd` / `mission_cmd_to_mavlink_int` in libraries/AP_Mission/AP_Mission.cpp),
so params are truncated to the integer types they are kept in, params a command does not use are
dropped, the altitude is kept in whole centimetres and the frame collapses to GLOBAL /
GLOBAL_RELATIVE_ALT / GLOBAL_TERRAIN_ALT (the non-INT variants). Fence and rally items have their
own stores (AC_PolyFence_loader, AP_Rally). A ground station verifying an upload must accept exactly
these changes, so the simulator reproduces them rather than echoing items back.

PX4 parses each item into a mission_item_s and formats it back on download, so `Px4Store` keeps
what that struct has a field for and refuses the commands and frames PX4 has no case for.
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mav

from missions.commands import GLOBAL_FRAMES
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, RawItem

ACCEPTED = mav.MAV_MISSION_ACCEPTED
ERROR = mav.MAV_MISSION_ERROR
UNSUPPORTED_FRAME = mav.MAV_MISSION_UNSUPPORTED_FRAME
UNSUPPORTED = mav.MAV_MISSION_UNSUPPORTED
INVALID_PARAM1 = mav.MAV_MISSION_INVALID_PARAM1
INVALID_PARAM5_X = mav.MAV_MISSION_INVALID_PARAM5_X
INVALID_PARAM6_Y = mav.MAV_MISSION_INVALID_PARAM6_Y
INVALID_PARAM7 = mav.MAV_MISSION_INVALID_PARAM7

FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TURNS = 18
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_CONTINUE_AND_CHANGE_ALT = 30
CMD_NAV_LOITER_TO_ALT = 31
CMD_NAV_SPLINE_WAYPOINT = 82
CMD_CONDITION_DELAY = 112
CMD_CONDITION_DISTANCE = 114
CMD_DO_SET_MODE = 176
CMD_DO_JUMP = 177
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_SET_RELAY = 181
CMD_DO_SET_SERVO = 183
CMD_DO_LAND_START = 189
CMD_DO_SET_ROI = 201
CMD_DO_SET_CAM_TRIGG_DIST = 206
CMD_DO_FENCE_ENABLE = 207
CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_POLYGON_VERTEX_INCLUSION = 5001
CMD_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_NAV_RALLY_POINT = 5100

# Commands whose x/y/z are a location (AP_Mission::stored_in_location).
_LOCATION_COMMANDS = frozenset(
    {
        CMD_NAV_WAYPOINT,
        CMD_NAV_LOITER_UNLIM,
        CMD_NAV_LOITER_TURNS,
        CMD_NAV_LOITER_TIME,
        CMD_NAV_LAND,
        CMD_NAV_TAKEOFF,
        CMD_NAV_CONTINUE_AND_CHANGE_ALT,
        CMD_NAV_LOITER_TO_ALT,
        CMD_NAV_SPLINE_WAYPOINT,
        CMD_DO_SET_HOME,
        CMD_DO_LAND_START,
        CMD_DO_SET_ROI,
    }
)
_NAN_PARAM4_OK = frozenset({CMD_NAV_WAYPOINT, CMD_NAV_LAND, CMD_NAV_TAKEOFF})
LOCATION_ALT_MAX_M = 83000


def f32(value: float) -> float:
    """The value as it survives a float32 field."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _c_uint(value: float, bits: int) -> int:
    """C's float -> uint8/uint16 as the x86-64 SITL build does it: truncate to int32, keep the low bits.

    So -5.5 reads back 251 in a uint8 and 65531 in a uint16 (seen on ArduPlane 4.7 SITL).
    """
    if math.isnan(value) or not -2**31 <= value < 2**31:
        return 0
    return int(value) & ((1 << bits) - 1)


def _c_int(value: float, bits: int) -> int:
    """C's float -> int8/int16 on x86-64: the low bits of the int32, signed (40000 -> -25536)."""
    raw = _c_uint(value, bits)
    return raw - (1 << bits) if raw >= 1 << (bits - 1) else raw


def _ccw_sign(value: float) -> int:
    return -1 if value < 0 else 1


def _mission_params(item: RawItem) -> tuple[float, float, float, float] | None:
    """Params as AP_Mission gives them back for ArduPlane, or None for an unknown command."""
    p1, p2, p3, p4, c = item.param1, item.param2, item.param3, item.param4, item.command
    if c == CMD_NAV_WAYPOINT:  # plane: acceptance and pass radius packed into one byte each
        return 0.0, float(min(255, _c_uint(p2, 16))), float(min(255, _c_uint(p3, 16))), 0.0
    if c == CMD_NAV_LOITER_UNLIM:
        return 0.0, 0.0, float(_c_uint(abs(p3), 16) * _ccw_sign(p3)), 0.0
    if c == CMD_NAV_LOITER_TURNS:
        # one uint16: MIN(255, turns) in the low byte (a negative count wraps into the high byte
        # too), the radius in the high byte, in tens of metres above 255 m
        turns = _c_uint(min(255.0, p1), 16) if not math.isnan(p1) else 0
        radius = abs(p3) if not math.isnan(p3) else 0.0
        tens = radius > 255
        word = (turns | ((int(min(255.0, radius * 0.1)) if tens else int(radius)) << 8)) & 0xFFFF
        radius_back = (word >> 8) * (10 if tens else 1)
        return float(word & 0xFF), 0.0, float(radius_back * _ccw_sign(p3)), float(p4 > 0)
    if c == CMD_NAV_LOITER_TIME:
        return float(_c_uint(p1, 16)), 0.0, float(_ccw_sign(p3)), float(p4 > 0)
    if c == CMD_NAV_RETURN_TO_LAUNCH or c == CMD_DO_LAND_START:
        return 0.0, 0.0, 0.0, 0.0
    if c == CMD_NAV_LAND:
        return float(_c_uint(p1, 16)), 0.0, 0.0, -1.0 if (not math.isnan(p4) and p4 < 0) else 1.0
    if c in (
        CMD_NAV_TAKEOFF,
        CMD_NAV_CONTINUE_AND_CHANGE_ALT,
        CMD_DO_SET_HOME,
        CMD_DO_SET_ROI,
        CMD_DO_FENCE_ENABLE,
    ):
        return float(_c_uint(p1, 16)), 0.0, 0.0, 0.0
    if c == CMD_NAV_LOITER_TO_ALT:
        return 0.0, float(_c_uint(abs(p2), 16) * _ccw_sign(p2)), 0.0, float(p4 > 0)
    if c in (CMD_CONDITION_DELAY, CMD_CONDITION_DISTANCE):
        return f32(p1), 0.0, 0.0, 0.0
    if c == CMD_DO_SET_CAM_TRIGG_DIST:  # distance, then "trigger now" as a uint8
        return f32(p1), 0.0, float(_c_uint(p3, 8)), 0.0
    if c == CMD_DO_JUMP:
        return float(_c_uint(p1, 16)), float(_c_int(p2, 16)), 0.0, 0.0
    if c == CMD_DO_CHANGE_SPEED:
        return float(_c_uint(p1, 8)), f32(p2), f32(p3), 0.0
    if c == CMD_DO_SET_RELAY:
        return float(_c_uint(p1, 8)), float(_c_uint(p2, 8)), 0.0, 0.0
    if c == CMD_DO_SET_SERVO:
        return float(_c_uint(p1, 8)), float(_c_uint(p2, 16)), 0.0, 0.0
    return None


def _check_params(item: RawItem) -> int:
    for index, value in enumerate((item.param1, item.param2, item.param3, item.param4)):
        nan_ok = index == 3 and item.command in _NAN_PARAM4_OK
        if math.isinf(value) or (math.isnan(value) and not nan_ok):
            return INVALID_PARAM1 + index
    return ACCEPTED


def _check_lat_lon(item: RawItem) -> int:
    if abs(item.x) > 900_000_000:
        return INVALID_PARAM5_X
    if abs(item.y) > 1_800_000_000:
        return INVALID_PARAM6_Y
    return ACCEPTED


class ArduPilotStore:
    """Converts items to what ArduPlane stores, returning (result, item as it will be read back)."""

    def convert(self, item: RawItem) -> tuple[int, RawItem | None]:
        if item.mission_type == MISSION_TYPE_FENCE:
            return self._fence(item)
        if item.mission_type == MISSION_TYPE_RALLY:
            return self._rally(item)
        return self._mission(item)

    def _mission(self, item: RawItem) -> tuple[int, RawItem | None]:
        result = _check_params(item)
        if result != ACCEPTED:
            return result, None
        params = _mission_params(item)
        if params is None:
            return UNSUPPORTED, None
        stored = RawItem(
            seq=item.seq,
            frame=FRAME_GLOBAL,
            command=item.command,
            current=0,
            autocontinue=1,
            param1=params[0],
            param2=params[1],
            param3=params[2],
            param4=params[3],
            mission_type=MISSION_TYPE_MISSION,
        )
        if item.command not in _LOCATION_COMMANDS:
            return ACCEPTED, stored
        result = _check_lat_lon(item)
        if result != ACCEPTED:
            return result, None
        if math.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
            return INVALID_PARAM7, None
        if item.frame in (FRAME_MISSION, FRAME_GLOBAL, FRAME_GLOBAL_INT):
            frame = FRAME_GLOBAL
        elif item.frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
            frame = FRAME_GLOBAL_RELATIVE_ALT
        elif item.frame in (FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT):
            frame = FRAME_GLOBAL_TERRAIN_ALT
        else:
            return UNSUPPORTED_FRAME, None
        # float32 z * 100.0f truncated to int32 cm; read back as cm * 0.01f (114.8 -> 114.79999542)
        alt_cm = int(f32(f32(item.z) * 100.0))
        return ACCEPTED, replace(stored, frame=frame, x=item.x, y=item.y, z=f32(f32(alt_cm) * f32(0.01)))

    def _fence(self, item: RawItem) -> tuple[int, RawItem | None]:
        if item.frame not in GLOBAL_FRAMES:
            return UNSUPPORTED_FRAME, None
        if item.command in (CMD_FENCE_POLYGON_VERTEX_INCLUSION, CMD_FENCE_POLYGON_VERTEX_EXCLUSION):
            p1 = float(_c_uint(item.param1, 8))  # vertex_count is a uint8
        elif item.command in (CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION):
            p1 = f32(item.param1)
        elif item.command == CMD_FENCE_RETURN_POINT:
            p1 = 0.0
        else:
            return UNSUPPORTED, None
        return ACCEPTED, RawItem(
            seq=item.seq,
            frame=FRAME_GLOBAL,
            command=item.command,
            param1=p1,
            x=item.x,
            y=item.y,
            z=0.0,
            autocontinue=0,  # fence and rally items read back with autocontinue 0 (ArduPlane 4.7)
            mission_type=MISSION_TYPE_FENCE,
        )

    def _rally(self, item: RawItem) -> tuple[int, RawItem | None]:
        if item.command != CMD_NAV_RALLY_POINT:
            return UNSUPPORTED, None
        if item.frame not in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT):
            return UNSUPPORTED_FRAME, None
        result = _check_lat_lon(item)
        if result != ACCEPTED:
            return result, None
        if not -32768 <= item.z <= 32767:
            return INVALID_PARAM7, None
        return ACCEPTED, RawItem(
            seq=item.seq,
            frame=FRAME_GLOBAL_RELATIVE_ALT,
            command=CMD_NAV_RALLY_POINT,
            x=item.x,
            y=item.y,
            z=float(int(item.z)),
            autocontinue=0,
            mission_type=MISSION_TYPE_RALLY,
        )


# What PX4's parse_mavlink_mission_item (src/modules/mavlink/mavlink_mission.cpp) takes, by frame
# class; anything else is MAV_MISSION_UNSUPPORTED. Terrain frames are UNSUPPORTED_FRAME.
PX4_GLOBAL_COMMANDS = frozenset({16, 17, 19, 21, 22, 31, 80, 84, 85, 195, 201, 4501,
                                 5000, 5001, 5002, 5003, 5004, 5100})
PX4_MISSION_FRAME_COMMANDS = frozenset({
    20, 80, 93, 112, 114, 177, 178, 179, 187, 189, 196, 197, 200, 201, 203, 204, 205, 206, 211,
    214, 260, 530, 532, 534, 1000, 1001, 2000, 2001, 2003, 2500, 2501, 3000, 42600})
PX4_FRAMES = (FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT)
_INT_TWIN = {FRAME_GLOBAL: FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT}
_FENCE_OR_RALLY = frozenset({5001, 5002, 5003, 5004, 5100})
_ROI = (80, 201)
_ROI_LOCATION, _ROI_NONE = 3, 0


def px4_reply_frame(frame: int, int_reply: bool) -> int:
    """PX4 keeps only "relative altitude or not" (mission_item_s); the reply's encoding picks the
    INT or float twin of the frame."""
    if frame == FRAME_MISSION:
        return frame
    relative = frame in (FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT)
    if int_reply:
        return FRAME_GLOBAL_RELATIVE_ALT_INT if relative else FRAME_GLOBAL_INT
    return FRAME_GLOBAL_RELATIVE_ALT if relative else FRAME_GLOBAL


def _yaw(param4: float) -> float:
    """PX4 keeps yaw in radians wrapped to [0, 2pi) and answers in degrees."""
    return f32(math.degrees(math.radians(param4) % (2 * math.pi))) if math.isfinite(param4) else param4


def _flag(value: float) -> float:
    return 1.0 if value > 0 else 0.0


class Px4Store:
    """PX4 parses an item into its mission_item_s and formats it back on download: a position
    item keeps only the params its command has a field for (the rest read back 0), yaw comes back
    wrapped to 0..360, and commands or frames it has no case for are refused."""

    def convert(self, item: RawItem) -> tuple[int, RawItem | None]:
        if item.frame == FRAME_MISSION:
            return self._mission_frame(item)
        if item.frame not in PX4_FRAMES:
            return UNSUPPORTED_FRAME, None
        if item.command not in PX4_GLOBAL_COMMANDS:
            return UNSUPPORTED, None
        if item.mission_type == MISSION_TYPE_MISSION and item.command in _FENCE_OR_RALLY:
            return UNSUPPORTED, None  # the fence return point (5000) alone is taken in a mission
        if item.command in _ROI and int(item.param1) not in (_ROI_LOCATION, _ROI_NONE):
            return INVALID_PARAM1, None
        result = _check_lat_lon(item)
        if result != ACCEPTED:
            return result, None
        p1, p2, p3, p4 = (f32(v) for v in (item.param1, item.param2, item.param3, item.param4))
        kept = {
            CMD_NAV_WAYPOINT: (p1, p2, 0.0, _yaw(p4)),
            CMD_NAV_LOITER_UNLIM: (0.0, 0.0, p3, _yaw(p4)),
            CMD_NAV_LOITER_TIME: (p1, _flag(p2), p3, _flag(p4)),
            CMD_NAV_LAND: (0.0, float(int(p2) & 0xFF), 0.0, _yaw(p4)),
            # A fixed-wing's mission_item_s has no take-off pitch: param1 reads back 0.
            CMD_NAV_TAKEOFF: (0.0, 0.0, 0.0, _yaw(p4)),
            CMD_NAV_LOITER_TO_ALT: (_flag(p1), p2, 0.0, _flag(p4)),
            84: (0.0, 0.0, 0.0, _yaw(p4)),
            85: (0.0, 0.0, 0.0, _yaw(p4)),
            CMD_FENCE_POLYGON_VERTEX_INCLUSION: (float(int(p1 + 0.5) & 0xFFFF), 0.0, 0.0, 0.0),
            CMD_FENCE_POLYGON_VERTEX_EXCLUSION: (float(int(p1 + 0.5) & 0xFFFF), 0.0, 0.0, 0.0),
            CMD_FENCE_CIRCLE_INCLUSION: (p1, 0.0, 0.0, 0.0),
            CMD_FENCE_CIRCLE_EXCLUSION: (p1, 0.0, 0.0, 0.0),
        }.get(item.command, (0.0, 0.0, 0.0, 0.0))
        return ACCEPTED, replace(item, current=0, frame=_INT_TWIN.get(item.frame, item.frame),
                                 param1=kept[0], param2=kept[1], param3=kept[2], param4=kept[3],
                                 z=f32(item.z))

    @staticmethod
    def _mission_frame(item: RawItem) -> tuple[int, RawItem | None]:
        if item.command not in PX4_MISSION_FRAME_COMMANDS:
            return UNSUPPORTED, None
        if item.command in _ROI and int(item.param1) not in (0, 1, 2):  # NONE, WPNEXT, WPINDEX
            return INVALID_PARAM1, None
        p1, p2 = f32(item.param1), f32(item.param2)
        if item.command == CMD_DO_JUMP:
            p2 = float(int(p2) & 0xFFFF)  # do_jump_repeat_count is a uint16
        return ACCEPTED, replace(item, current=0, param1=p1, param2=p2, param3=f32(item.param3),
                                 param4=f32(item.param4), z=f32(item.z))
