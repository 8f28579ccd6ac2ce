"""RawItem <-> MAVLink mission messages (MAVLink 2, ardupilotmega dialect); pure data, no I/O."""

from __future__ import annotations

import struct
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from missions.commands import GLOBAL_FRAMES  # x/y in degrees (so does a legacy float MISSION_ITEM)
from missions.items import RawItem

Target = tuple[int, int]  # (system id, component id) of the vehicle


def item_message(item: RawItem, target: Target) -> mavlink.MAVLink_mission_item_int_message:
    return mavlink.MAVLink_mission_item_int_message(
        target[0], target[1], item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, item.mission_type,
    )


def item_from_message(msg: Any) -> RawItem:
    """A RawItem from MISSION_ITEM_INT, or from the legacy float MISSION_ITEM."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if msg.frame in GLOBAL_FRAMES:
            x, y = round(x * 1e7), round(y * 1e7)
        else:
            x, y = round(x), round(y)
    return RawItem(
        seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
        autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2, param3=msg.param3,
        param4=msg.param4, x=int(x), y=int(y), z=msg.z, mission_type=getattr(msg, "mission_type", 0),
    )


def count(target: Target, n: int, mission_type: int) -> mavlink.MAVLink_mission_count_message:
    return mavlink.MAVLink_mission_count_message(target[0], target[1], n, mission_type)


def request_list(target: Target, mission_type: int) -> mavlink.MAVLink_mission_request_list_message:
    return mavlink.MAVLink_mission_request_list_message(target[0], target[1], mission_type)


def request_int(target: Target, seq: int, mission_type: int) -> mavlink.MAVLink_mission_request_int_message:
    return mavlink.MAVLink_mission_request_int_message(target[0], target[1], seq, mission_type)


def ack(target: Target, result: int, mission_type: int) -> mavlink.MAVLink_mission_ack_message:
    return mavlink.MAVLink_mission_ack_message(target[0], target[1], result, mission_type)


def clear_all(target: Target, mission_type: int) -> mavlink.MAVLink_mission_clear_all_message:
    return mavlink.MAVLink_mission_clear_all_message(target[0], target[1], mission_type)


def set_current_command(target: Target, seq: int, confirmation: int) -> mavlink.MAVLink_command_long_message:
    return mavlink.MAVLink_command_long_message(
        target[0], target[1], mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, confirmation,
        float(seq), 0, 0, 0, 0, 0, 0,
    )


def mission_set_current(target: Target, seq: int) -> mavlink.MAVLink_mission_set_current_message:
    return mavlink.MAVLink_mission_set_current_message(target[0], target[1], seq)


# Byte offset of the uint32 `opaque_id` in each message's MAVLink 2 payload (after the base fields,
# ordered by size, and the extensions before it). pymavlink's bundled definitions predate the field,
# so it is read from the payload; a sender without it leaves it off (MAVLink 2 trims zero bytes).
MAVLINK2_MAGIC, MAVLINK2_HEADER = 0xFD, 10  # payload length at byte 1, payload from byte 10
_OPAQUE_ID_OFFSET = {"MISSION_ACK": 4, "MISSION_COUNT": 5, "MISSION_CURRENT": 6}


def opaque_id(msg: Any) -> int | None:
    """The vehicle's id of the mission it holds (PX4: a CRC32 of the items), or None (0 or absent).

    MISSION_CURRENT carries the mission's; ACK and COUNT that of the list they are about.
    """
    offset = _OPAQUE_ID_OFFSET.get(msg.get_type())
    buf = msg.get_msgbuf() if offset is not None else None
    if not buf or buf[0] != MAVLINK2_MAGIC:
        return None  # MAVLink 1 has no extension fields
    payload = bytes(buf[MAVLINK2_HEADER:MAVLINK2_HEADER + buf[1]])
    if len(payload) <= offset:
        return None
    return struct.unpack("<I", payload[offset:offset + 4].ljust(4, b"\0"))[0] or None
