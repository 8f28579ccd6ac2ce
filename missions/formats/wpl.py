"""QGC WPL 110 `.waypoints` files, as Mission Planner and MAVProxy read and write them.

One item per line, 12 tab-separated columns; for ArduPilot line 0 is home. Coordinates are written
as the exact decimal of the MISSION_ITEM_INT integer (7 decimals for lat/lon), never `%f`, so a
file round-trips to the same integers. Params are written as `%.6f` when that is exact and as the
shortest exact repr otherwise.

NaN: MAVLink gives a NaN param the meaning "unset / keep current" (e.g. NAV_WAYPOINT yaw), so a
param column may hold `nan`; LAT, LON and ALT may not (a position that is not a number is a
broken file, not an unset value).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

from missions.commands import (
    FENCE_COMMANDS,
    GLOBAL_FRAMES,
    KNOWN_COMMANDS,
    KNOWN_FRAMES,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_INT,
    RALLY_COMMANDS,
    command_name,
    xy_scale,
)
from missions.formats.errors import MissionFileError
from missions.items import FLOAT32_MAX, MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, RawItem

HEADER = "QGC WPL 110"
COLUMNS = ("INDEX", "CURRENT_WP", "COORD_FRAME", "COMMAND", "PARAM1", "PARAM2", "PARAM3", "PARAM4",
           "LAT", "LON", "ALT", "AUTOCONTINUE")
_INT32 = 2**31


def parse(text: str, *, mission_type: int | None = None) -> list[RawItem]:
    """Read a QGC WPL 110 file; every item or a MissionFileError, never part of the file.

    mission_type None infers it from the commands: all fence commands -> FENCE, all rally points
    -> RALLY, otherwise MISSION (MAVProxy's `fence save` / `rally save` write this same format).
    """
    lines = text.splitlines()
    first = lines[0].lstrip("\ufeff").strip() if lines else ""
    if first != HEADER:
        raise MissionFileError(f"expected the header {HEADER!r}, found {first[:40]!r}", line=1,
                               field="header")
    rows: list[tuple[int, dict[str, str]]] = []
    for number, line in enumerate(lines[1:], start=2):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        values = stripped.split()
        if len(values) != len(COLUMNS):
            raise MissionFileError(
                f"expected {len(COLUMNS)} tab-separated columns, found {len(values)}", line=number,
                field=COLUMNS[len(values)] if len(values) < len(COLUMNS) else "columns")
        rows.append((number, dict(zip(COLUMNS, values, strict=True))))

    items = [_item(number, row, seq) for seq, (number, row) in enumerate(rows)]
    inferred = _infer_mission_type(items, [n for n, _ in rows])
    kind = inferred if mission_type is None else mission_type
    if kind != MISSION_TYPE_MISSION:
        items = [RawItem(**{**vars(i), "mission_type": kind}) for i in items]
    return items


def dump(items: Sequence[RawItem]) -> str:
    """Write items as QGC WPL 110 text, seq taken from position (the file has no other)."""
    out = [HEADER]
    for seq, item in enumerate(items):
        if item.seq != seq:
            raise ValueError(f"item at position {seq} has seq {item.seq}; seq must be 0, 1, 2, ...")
        scale = xy_scale(item.frame)
        digits = round(math.log10(scale))
        fields = [
            str(seq), str(item.current), str(item.frame), str(item.command),
            *(_number(p, seq, f"param{k}") for k, p in enumerate(
                (item.param1, item.param2, item.param3, item.param4), start=1)),
            _fixed(item.x, digits), _fixed(item.y, digits), _number(item.z, seq, "z", nan_ok=False),
            str(item.autocontinue),
        ]
        out.append("\t".join(fields))
    return "\n".join(out) + "\n"


def not_a_home_line(items: Sequence[RawItem]) -> str | None:
    """Why line 0 cannot be ArduPilot's home (which replaces mission item 0), or None if it can be.

    Mission Planner and MAVProxy write home there as NAV_WAYPOINT in an absolute frame; a file laid
    out for PX4 starts with its first real item instead, which ArduPilot would drop unnoticed.
    """
    if not items:
        return None
    first = items[0]
    if first.command == MAV_CMD_NAV_WAYPOINT and first.frame in (MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT):
        return None
    return (f"line 2 holds {command_name(first.command)} in frame {first.frame}, not a home position, and "
            "ArduPilot replaces mission item 0 with its home, so it would be lost; put the home position "
            "first, as Mission Planner writes it")


def _item(number: int, row: dict[str, str], seq: int) -> RawItem:
    index = _int(number, row, "INDEX")
    if index != seq:
        raise MissionFileError(f"index {index} out of sequence, expected {seq}", line=number,
                               field="INDEX")
    current = _flag(number, row, "CURRENT_WP")
    autocontinue = _flag(number, row, "AUTOCONTINUE")
    frame = _int(number, row, "COORD_FRAME")
    if frame not in KNOWN_FRAMES:
        raise MissionFileError(f"unknown MAV_FRAME {frame}", line=number, field="COORD_FRAME")
    command = _int(number, row, "COMMAND")
    if command == 0 and seq == 0:
        command = MAV_CMD_NAV_WAYPOINT  # Mission Planner's old home line; pymavlink does the same
    if command not in KNOWN_COMMANDS:
        raise MissionFileError(f"unknown MAV_CMD {command}", line=number, field="COMMAND")
    params = [_float(number, row, f"PARAM{k}", nan_ok=True) for k in range(1, 5)]
    lat = _float(number, row, "LAT", nan_ok=False)
    lon = _float(number, row, "LON", nan_ok=False)
    alt = _float(number, row, "ALT", nan_ok=False)
    if frame in GLOBAL_FRAMES:
        if not -90.0 <= lat <= 90.0:
            raise MissionFileError(f"latitude {lat} outside -90..90", line=number, field="LAT")
        if not -180.0 <= lon <= 180.0:
            raise MissionFileError(f"longitude {lon} outside -180..180", line=number, field="LON")
    scale = xy_scale(frame)
    xy = []
    for name, v in (("LAT", lat), ("LON", lon)):
        scaled = v * scale  # 1e308 in a LOCAL frame overflows to inf here
        if not (math.isfinite(scaled) and -_INT32 <= round(scaled) < _INT32):
            raise MissionFileError(f"{row[name][:30]} does not fit MISSION_ITEM_INT's int32 x/y in frame "
                                   f"{frame}", line=number, field=name)
        xy.append(round(scaled))
    x, y = xy
    return RawItem(seq=seq, frame=frame, command=command, current=current, autocontinue=autocontinue,
                   param1=params[0], param2=params[1], param3=params[2], param4=params[3],
                   x=x, y=y, z=alt)


# Numbers as C's strtod/atoi (Mission Planner, MAVProxy, QGC) read them: Python's int() and float()
# also take "1_000" and non-ASCII digits, which no other tool would read the same way.
_INTEGER = re.compile(r"[+-]?[0-9]+")
_DECIMAL = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(nan|inf|infinity)",
                      re.IGNORECASE)


def _int(number: int, row: dict[str, str], name: str) -> int:
    if not _INTEGER.fullmatch(row[name]):
        raise MissionFileError(f"{row[name][:30]!r} is not an integer", line=number, field=name)
    return int(row[name])


def _flag(number: int, row: dict[str, str], name: str) -> int:
    value = _int(number, row, name)
    if value not in (0, 1):
        raise MissionFileError(f"{value} is not 0 or 1", line=number, field=name)
    return value


def _float(number: int, row: dict[str, str], name: str, *, nan_ok: bool) -> float:
    if not _DECIMAL.fullmatch(row[name]):
        raise MissionFileError(f"{row[name][:30]!r} is not a number", line=number, field=name)
    value = float(row[name])
    if math.isinf(value) or (math.isnan(value) and not nan_ok):
        raise MissionFileError(f"{row[name]!r} is not a finite number", line=number, field=name)
    if name not in ("LAT", "LON") and abs(value) > FLOAT32_MAX:  # params and ALT go out as float32
        raise MissionFileError(f"{row[name]!r} is too large for the float32 MAVLink sends it as",
                               line=number, field=name)
    return value


def _infer_mission_type(items: list[RawItem], numbers: list[int]) -> int:
    fence = [c.command in FENCE_COMMANDS for c in items]
    rally = [c.command in RALLY_COMMANDS for c in items]
    if items and all(fence):
        return MISSION_TYPE_FENCE
    if items and all(rally):
        return MISSION_TYPE_RALLY
    for k in range(len(items)):
        if fence[k] or rally[k]:
            raise MissionFileError(
                "fence and rally commands belong in their own file, not among mission items",
                line=numbers[k], field="COMMAND")
    return MISSION_TYPE_MISSION


def _fixed(value: int, digits: int) -> str:
    """The exact decimal of value / 10**digits."""
    if digits == 0:
        return str(value)
    sign = "-" if value < 0 else ""
    whole, frac = divmod(abs(value), 10**digits)
    return f"{sign}{whole}.{frac:0{digits}d}"


def _number(value: float, seq: int, name: str, *, nan_ok: bool = True) -> str:
    value = float(value)
    if math.isnan(value):
        if not nan_ok:
            raise ValueError(f"item {seq}: {name} is NaN")
        return "nan"
    if math.isinf(value):
        raise ValueError(f"item {seq}: {name} is infinite")
    short = f"{value:.6f}"
    return short if float(short) == value else repr(value)
