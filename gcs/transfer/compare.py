"""Is what we read back what we uploaded? Item by item, allowing what the autopilot does and no more.

ArduPilot changes a mission as it stores it (gcs/transfer/ardupilot_storage.py predicts exactly how):
seq 0 of the mission is home and is replaced by the vehicle's home; the *_INT frames come back as
their float twins (6 -> 3); NAV_WAYPOINT acceptance/pass radii are whole metres; altitudes whole
centimetres; params a command does not use come back as 0; autocontinue reads back as 1; an empty
mission still holds home. PX4 keeps items as sent. After that prediction every field must match
exactly, floats after rounding to float32 (the wire type). `current` is vehicle state, not mission
content, and is not compared.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from gcs.transfer.ardupilot_storage import f32, readback
from missions.items import MISSION_TYPE_MISSION, RawItem

FIELDS = ("seq", "command", "mission_type", "frame", "autocontinue", "x", "y",
          "param1", "param2", "param3", "param4", "z")


@dataclass(frozen=True)
class Difference:
    seq: int
    field: str
    sent: object
    read: object

    def __str__(self) -> str:
        where = "the item count" if self.field == "count" else f"item {self.seq} {self.field}"
        return f"{where}: sent {self.sent!r}, read back {self.read!r}"


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)  # type: ignore[arg-type]
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return f32(a) == f32(b)
    return a == b


def compare(sent: Sequence[RawItem], read: Sequence[RawItem], *, autopilot: str) -> list[Difference]:
    """Every difference that the autopilot's storage rules do not explain (empty = verified)."""
    ardupilot = autopilot == "ardupilot"
    if ardupilot and not sent and len(read) == 1 and read[0].mission_type == MISSION_TYPE_MISSION:
        return []  # an empty mission on ArduPilot still holds home
    if len(sent) != len(read):
        return [Difference(-1, "count", len(sent), len(read))]
    out: list[Difference] = []
    for a, b in zip(sent, read, strict=True):
        if ardupilot and a.mission_type == MISSION_TYPE_MISSION and a.seq == 0:
            continue  # home: replaced by the vehicle
        expected = readback(a) if ardupilot else a
        for field in FIELDS:
            if not _same(getattr(expected, field), getattr(b, field)):
                out.append(Difference(a.seq, field, getattr(a, field), getattr(b, field)))
    return out


def describe(differences: Sequence[Difference], limit: int = 3) -> str:
    """A short sentence fragment listing the first few differences."""
    shown = "; ".join(str(d) for d in differences[:limit])
    more = f" (and {len(differences) - limit} more)" if len(differences) > limit else ""
    return shown + more
