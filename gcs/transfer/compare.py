"""Is what we read back what we uploaded? Item by item, allowing what the autopilot does and no more.

Each field is judged by its rule in gcs/transfer/storage.py. A field passes when it reads back as
sent (floats after rounding to float32, the wire type; altitudes that the autopilot keeps in whole
centimetres within a centimetre) or exactly as the rule predicts. So a newer firmware that keeps
more than the table says still verifies, while a wrong position, command, frame, altitude, count,
order or stored parameter does not. A parameter the firmware does not store at all reads back as
the rule's fixed value: that is not a failed upload, but an `Ignored` the operator is told about.
Seq 0 of an ArduPilot mission is home and is replaced by the vehicle's own; an empty ArduPilot
mission still holds home. `current` is vehicle state, not mission content, and is not compared.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from gcs.transfer.storage import ARDUPILOT, AUTOPILOT_NAME, FIELDS, Kept, f32, rule
from missions.commands import command_name
from missions.items import MISSION_TYPE_MISSION, RawItem

CENTIMETRE = 0.01 + 1e-4  # one truncated centimetre, plus float32 rounding at a few km


@dataclass(frozen=True)
class Difference:
    seq: int
    field: str
    sent: object
    read: object

    def __str__(self) -> str:
        if self.seq < 0:
            where = "the item count" if self.field == "count" else f"the {self.field}"
        else:
            where = f"item {self.seq} {self.field}"
        return f"{where}: sent {self.sent!r}, read back {self.read!r}"


@dataclass(frozen=True)
class Ignored:
    """A field the firmware does not store: it read back as the rule's fixed value."""

    seq: int
    command: int
    field: str
    what: str
    sent: float
    read: float


@dataclass(frozen=True)
class Verification:
    differences: list[Difference] = field(default_factory=list)
    ignored: list[Ignored] = field(default_factory=list)

    @property
    def verified(self) -> bool:
        return not self.differences


def _equal(a: object, b: object) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)  # type: ignore[arg-type]
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return f32(a) == f32(b)
    return a == b


def same_direction(a: float, b: float, tolerance_deg: float = 1e-3) -> bool:
    """Two angles in degrees that point the same way (float32 radians round-trips blur the last bits)."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return _equal(a, b)
    return abs((a - b + 180.0) % 360.0 - 180.0) <= tolerance_deg


def _unset(value: float) -> bool:
    return math.isnan(value) or value == 0


def verify(sent: Sequence[RawItem], read: Sequence[RawItem], *, autopilot: str) -> Verification:
    """Judge a read-back against what was sent (`verified` = no difference the rules do not explain)."""
    ardupilot = autopilot == ARDUPILOT
    if ardupilot and not sent and len(read) == 1 and read[0].mission_type == MISSION_TYPE_MISSION:
        return Verification()  # an empty mission on ArduPilot still holds home
    if len(sent) != len(read):
        return Verification([Difference(-1, "count", len(sent), len(read))])
    out = Verification()
    for a, b in zip(sent, read, strict=True):
        if ardupilot and a.mission_type == MISSION_TYPE_MISSION and a.seq == 0:
            continue  # home: replaced by the vehicle
        for name in ("seq", "command", "mission_type"):
            if getattr(a, name) != getattr(b, name):
                out.differences.append(Difference(a.seq, name, getattr(a, name), getattr(b, name)))
        for name in FIELDS:
            _judge(a, b, name, autopilot, out)
    return out


def _judge(a: RawItem, b: RawItem, name: str, autopilot: str, out: Verification) -> None:
    sent, read = getattr(a, name), getattr(b, name)
    found = rule(autopilot, a, name)
    if _equal(sent, read) or found.kept is Kept.MEANINGLESS:
        return
    if found.kept is Kept.CENTIMETRES and abs(float(sent) - float(read)) <= CENTIMETRE:
        return
    if found.kept is Kept.DEGREES and same_direction(float(sent), float(read)):
        return
    predicted = found.predict(a, name)
    if isinstance(sent, int):  # x/y are int32 degE7: float32 would blur them by metres
        predicted = int(predicted)
    if _equal(predicted, read):
        if found.kept is Kept.NOT_STORED and not _unset(float(sent)):
            out.ignored.append(Ignored(a.seq, a.command, name, found.what, float(sent), float(read)))
        return
    out.differences.append(Difference(a.seq, name, sent, read))


def compare(sent: Sequence[RawItem], read: Sequence[RawItem], *, autopilot: str) -> list[Difference]:
    """Every difference that the autopilot's storage rules do not explain (empty = verified)."""
    return verify(sent, read, autopilot=autopilot).differences


def describe(differences: Sequence[Difference], limit: int = 3) -> str:
    """A short sentence fragment listing the first few differences."""
    shown = "; ".join(str(d) for d in differences[:limit])
    more = f" (and {len(differences) - limit} more)" if len(differences) > limit else ""
    return shown + more


def describe_ignored(ignored: Sequence[Ignored], autopilot: str) -> list[str]:
    """One sentence per (command, field) the firmware dropped, e.g. "PX4 ignores take-off pitch"."""
    groups: dict[tuple[int, str], list[Ignored]] = {}
    for entry in ignored:
        groups.setdefault((entry.command, entry.field), []).append(entry)
    who = AUTOPILOT_NAME.get(autopilot, autopilot)
    out = []
    for (command, name), entries in groups.items():
        first = entries[0]
        label = command_name(command).removeprefix("MAV_CMD_")
        items = f"item {first.seq}" if len(entries) == 1 else f"{len(entries)} items"
        out.append(f"{who} does not store the {first.what} ({name}) of {label}: {items} read back "
                   f"{first.read:g} where {first.sent:g} was sent; the rest of the item is verified.")
    return out
