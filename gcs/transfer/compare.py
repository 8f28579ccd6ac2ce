"""Is what we read back what we uploaded? Item by item, allowing what real ArduPilot does and no more.

ArduPilot (observed on ArduPlane SITL, and in its AP_Mission storage format):
- seq 0 of the mission is home; whatever was uploaded there is replaced by the vehicle's home;
- the *_INT frames come back as their float twins (GLOBAL_RELATIVE_ALT_INT 6 -> GLOBAL_RELATIVE_ALT 3,
  GLOBAL_INT 5 -> GLOBAL 0, GLOBAL_TERRAIN_ALT_INT 11 -> GLOBAL_TERRAIN_ALT 10);
- NAV_WAYPOINT param2 (acceptance radius) and param3 (pass radius) are stored as whole metres;
- autocontinue is not stored and reads back as 1;
- an empty mission still reads back as one item, home.
Everything else must match exactly, floats after rounding to float32 (the wire type). `current`
is vehicle state, not mission content, and is not compared.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from missions.items import MISSION_TYPE_MISSION, RawItem

MAV_CMD_NAV_WAYPOINT = 16
# MISSION (2) -> GLOBAL (0): AP_Mission keeps no frame for commands without a position.
ARDUPILOT_FRAME_READBACK = {2: 0, 5: 0, 6: 3, 11: 10}
MAV_CMD_NAV_LAND = 21


@dataclass(frozen=True)
class Difference:
    seq: int
    field: str
    sent: object
    read: object

    def __str__(self) -> str:
        where = "the item count" if self.field == "count" else f"item {self.seq} {self.field}"
        return f"{where}: sent {self.sent!r}, read back {self.read!r}"


def f32(value: float) -> float:
    return struct.unpack("<f", struct.pack("<f", value))[0]


def _same_float(sent: float, read: float) -> bool:
    if math.isnan(sent) or math.isnan(read):
        return math.isnan(sent) and math.isnan(read)
    return f32(sent) == f32(read)


def compare(sent: Sequence[RawItem], read: Sequence[RawItem], *, autopilot: str) -> list[Difference]:
    """Every difference that the autopilot's known storage rules do not explain (empty = verified)."""
    ardupilot = autopilot == "ardupilot"
    if ardupilot and not sent and len(read) == 1 and read[0].mission_type == MISSION_TYPE_MISSION:
        return []  # an empty mission on ArduPilot still holds home
    if len(sent) != len(read):
        return [Difference(-1, "count", len(sent), len(read))]
    out: list[Difference] = []
    for a, b in zip(sent, read, strict=True):
        if ardupilot and a.mission_type == MISSION_TYPE_MISSION and a.seq == 0:
            continue  # home: replaced by the vehicle
        out += _item_differences(a, b, ardupilot)
    return out


def _item_differences(a: RawItem, b: RawItem, ardupilot: bool) -> list[Difference]:
    out = []
    for field in ("seq", "command", "mission_type", "x", "y"):
        if getattr(a, field) != getattr(b, field):
            out.append(Difference(a.seq, field, getattr(a, field), getattr(b, field)))
    if a.frame != b.frame and not (ardupilot and ARDUPILOT_FRAME_READBACK.get(a.frame) == b.frame):
        out.append(Difference(a.seq, "frame", a.frame, b.frame))
    if a.autocontinue != b.autocontinue and not (ardupilot and b.autocontinue == 1):
        out.append(Difference(a.seq, "autocontinue", a.autocontinue, b.autocontinue))
    for field in ("param1", "param2", "param3", "param4", "z"):
        sent, got = getattr(a, field), getattr(b, field)
        if _same_float(sent, got):
            continue
        whole_metres = ardupilot and a.command == MAV_CMD_NAV_WAYPOINT and field in ("param2", "param3")
        if whole_metres and not math.isnan(sent) and got == round(got) and abs(got - sent) < 1.0:
            continue
        # NAV_LAND param4 is kept only as a direction flag (loiter_ccw) and read back as -1 or 1.
        if ardupilot and a.command == MAV_CMD_NAV_LAND and field == "param4" and not math.isnan(sent) \
                and got == (-1.0 if sent < 0 else 1.0):
            continue
        out.append(Difference(a.seq, field, sent, got))
    return out


def describe(differences: Sequence[Difference], limit: int = 3) -> str:
    """A short sentence fragment listing the first few differences."""
    shown = "; ".join(str(d) for d in differences[:limit])
    more = f" (and {len(differences) - limit} more)" if len(differences) > limit else ""
    return shown + more
