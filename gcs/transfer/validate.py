"""Checks on a mission before any of it is sent, so a bad item never half-replaces a good mission."""

from __future__ import annotations

from collections.abc import Sequence

from gcs.transfer.results import TransferError, TransferErrorKind
from gcs.transfer.storage import AUTOPILOT_NAME, refusal
from missions.commands import GLOBAL_FRAMES, command_name
from missions.items import FLOAT32_MAX, MISSION_TYPE_MISSION, RawItem

MAX_ITEMS = 65535  # MISSION_COUNT.count is uint16
NAV_COMMAND_LIMIT = 100  # MAV_CMD_NAV_* are below 100; only they carry a position in x/y


def validate_items(items: Sequence[RawItem], mission_type: int, autopilot: str | None = None) -> None:
    """Raise TransferError(kind=TransferErrorKind.INVALID) naming the first offending item and field.

    With `autopilot`, also the commands that firmware refuses (gcs/transfer/storage.py), so the
    operator hears which item before anything is sent instead of a refusal half-way.
    """
    if len(items) > MAX_ITEMS:
        raise _invalid(f"{len(items)} items is more than MAVLink can transfer ({MAX_ITEMS}).")
    for index, item in enumerate(items):
        where = f"Item {index}"
        if item.seq != index:
            raise _invalid(f"{where} has seq {item.seq}; items must be numbered 0, 1, 2, ... without gaps.")
        if item.mission_type != mission_type:
            raise _invalid(
                f"{where} has mission_type {item.mission_type} but is being sent as "
                f"mission_type {mission_type}."
            )
        for field, value, low, high in (
            ("frame", item.frame, 0, 255), ("command", item.command, 0, 65535),
            ("current", item.current, 0, 1), ("autocontinue", item.autocontinue, 0, 1),
            ("x", item.x, -(2**31), 2**31 - 1), ("y", item.y, -(2**31), 2**31 - 1),
        ):
            if not low <= value <= high:
                raise _invalid(f"{where}: {field} = {value} is outside {low}..{high}.")
        if item.frame in GLOBAL_FRAMES and item.command < NAV_COMMAND_LIMIT:
            if not -90e7 <= item.x <= 90e7:
                raise _invalid(f"{where}: x (latitude) {item.x / 1e7:.7f} deg is outside -90..90.")
            if not -180e7 <= item.y <= 180e7:
                raise _invalid(f"{where}: y (longitude) {item.y / 1e7:.7f} deg is outside -180..180.")
        if item.z != item.z:  # NaN is a legal "unset" for params, never for an altitude
            raise _invalid(f"{where}: z is NaN.")
        for field in ("param1", "param2", "param3", "param4", "z"):
            value = getattr(item, field)
            if value == value and not abs(value) <= FLOAT32_MAX:  # NaN passes, inf and 1e39 do not
                raise _invalid(f"{where}: {field} = {value:g} does not fit the float32 MAVLink sends "
                               f"(at most {FLOAT32_MAX:.4g} in size).")
        why = refusal(autopilot, item) if autopilot and mission_type == MISSION_TYPE_MISSION else None
        if why is not None:
            raise _invalid(
                f"{where}: {AUTOPILOT_NAME[autopilot]} does not support {command_name(item.command)} "
                f"({item.command}) {why} and would refuse the upload.")


def _invalid(message: str) -> TransferError:
    return TransferError(message + " Nothing was sent.", kind=TransferErrorKind.INVALID)
