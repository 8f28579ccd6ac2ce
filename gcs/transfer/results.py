"""MAV_MISSION_RESULT codes and the errors a transfer ends with, worded for the operator."""

from __future__ import annotations

from enum import StrEnum

from gcs.errors import GcsError

MISSION_ACCEPTED = 0
MISSION_ERROR = 1
MISSION_NO_SPACE = 4
MISSION_INVALID_SEQUENCE = 13
MISSION_DENIED = 14
MISSION_OPERATION_CANCELLED = 15

# Every MAV_MISSION_RESULT, as the reason the vehicle gave.
RESULT_TEXT: dict[int, str] = {
    0: "accepted the mission",
    1: "reported a generic error",
    2: "does not support the coordinate frame of an item",
    3: "does not support a command in the mission",
    4: "has no space left for that many items",
    5: "found a parameter of an item invalid",
    6: "found param1 of an item invalid",
    7: "found param2 of an item invalid",
    8: "found param3 of an item invalid",
    9: "found param4 of an item invalid",
    10: "found x (latitude) of an item invalid",
    11: "found y (longitude) of an item invalid",
    12: "found z (altitude) of an item invalid",
    13: "received an item out of sequence",
    14: "is not accepting missions right now (denied, perhaps another transfer is in progress)",
    15: "cancelled the transfer",
}

RESULT_NAME: dict[int, str] = {
    0: "ACCEPTED", 1: "ERROR", 2: "UNSUPPORTED_FRAME", 3: "UNSUPPORTED", 4: "NO_SPACE", 5: "INVALID",
    6: "INVALID_PARAM1", 7: "INVALID_PARAM2", 8: "INVALID_PARAM3", 9: "INVALID_PARAM4",
    10: "INVALID_PARAM5_X", 11: "INVALID_PARAM6_Y", 12: "INVALID_PARAM7", 13: "INVALID_SEQUENCE",
    14: "DENIED", 15: "OPERATION_CANCELLED",
}

MISSION_TYPE_NAME = {0: "mission", 1: "fence", 2: "rally points"}
_COUNTED = {"mission": "mission items", "fence": "fence items", "rally points": "rally points"}


def counted(counts: dict[str, int]) -> str:
    """'30 mission items, 4 fence items, 2 rally points' from counts keyed by MISSION_TYPE_NAME."""
    return ", ".join(f"{n} {_COUNTED.get(name, name + ' items')}" for name, n in counts.items())


class TransferErrorKind(StrEnum):
    """Why a transfer did not complete, in one word. A str: logs and messages keep the value."""

    REJECTED = "rejected"  # the vehicle answered with an error result
    TIMEOUT = "timeout"  # it stopped answering, retries spent
    DEADLINE = "deadline"  # the whole transfer ran past its deadline
    STALLED = "stalled"  # it kept asking for the same items without progress
    CANCELLED = "cancelled"
    INVALID = "invalid"  # what was sent or received is not a valid mission
    LINK = "link"  # the link itself failed
    PROTOCOL = "protocol"  # the vehicle broke the mission protocol (as MAVSDK reports it)
    UNCONFIRMED = "unconfirmed"  # every item went out but the final ACK did not come: a read-back decides


class TransferError(GcsError):
    """A mission transfer that did not complete; `kind` says why in one word."""

    def __init__(self, message: str, *, kind: TransferErrorKind | str, result: int | None = None,
                 silent: bool = False) -> None:
        super().__init__(message)
        self.kind = TransferErrorKind(kind)
        self.result = result
        # The vehicle answered nothing of the mission protocol at all: trying again at once is
        # unlikely to fare better.
        self.silent = silent


def rejected(operation: str, mission_type: int, result: int, seq: int | None = None) -> TransferError:
    """The error for a MISSION_ACK carrying `result` (anything but ACCEPTED)."""
    what = RESULT_TEXT.get(result, f"answered with unknown result code {result}")
    name = RESULT_NAME.get(result, str(result))
    where = f" (after item {seq})" if seq is not None else ""
    return TransferError(
        f"The vehicle {what} during {operation} of the {MISSION_TYPE_NAME.get(mission_type, 'mission')}"
        f"{where} [MAV_MISSION_{name}].",
        kind=TransferErrorKind.REJECTED,
        result=result,
    )
