"""MAVLink command and frame numbers used by missions, and which ones exist at all.

The numbers are MAVLink's (common + ardupilotmega dialect); the known sets come from pymavlink's
generated dialect so a file naming a command no autopilot knows is rejected when read, not when
the vehicle answers UNSUPPORTED mid-upload.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as _dialect

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LOITER_TO_ALT = 31
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_NAV_FENCE_RETURN_POINT = 5000
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
MAV_CMD_NAV_RALLY_POINT = 5100

MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11

# Frames whose x/y are latitude/longitude (MISSION_ITEM_INT: degrees * 1e7).
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
# Frames whose x/y are metres (MISSION_ITEM_INT: metres * 1e4).
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 20, 21})

# The NAV commands a vehicle flies to, in order, whose x/y/z (param5..7) are a position: waypoint,
# the loiters, land, take-off and loiter-to-alt. (What each autopilot's own storage keeps as a
# location differs, and is gcs/transfer/storage.py's.)
NAV_TO_POSITION = frozenset({16, 17, 18, 19, 21, 22, 31})
# Fence vertices and circles, and rally points: positions too, not flown to.
FENCE_RALLY_POSITION = frozenset({5000, 5001, 5002, 5003, 5004, 5100})

FENCE_COMMANDS = frozenset(range(5000, 5005))
RALLY_COMMANDS = frozenset({MAV_CMD_NAV_RALLY_POINT})

KNOWN_COMMANDS = frozenset(
    k for k, v in _dialect.enums["MAV_CMD"].items() if not v.name.endswith("_ENUM_END")
)
KNOWN_FRAMES = frozenset(
    k for k, v in _dialect.enums["MAV_FRAME"].items()
    if not v.name.endswith("_ENUM_END") and "RESERVED" not in v.name
)


def command_name(command: int) -> str:
    entry = _dialect.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"command {command}"


def xy_scale(frame: int) -> float:
    """Factor between a MISSION_ITEM_INT x/y integer and the float MISSION_ITEM carries."""
    if frame in GLOBAL_FRAMES:
        return 1e7
    if frame in LOCAL_FRAMES:
        return 1e4
    return 1.0  # MAV_FRAME_MISSION: param5/param6 are plain integers
