"""Set current item: COMMAND_LONG DO_SET_MISSION_CURRENT, finished by its COMMAND_ACK.

PX4 (main, 2026) answers that command UNSUPPORTED but takes the older MISSION_SET_CURRENT message,
which has no ACK: there the operation switches to the message and is finished by a MISSION_CURRENT
naming the item (seen on PX4 SITL; ArduPlane takes the command).
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.transfer import wire
from gcs.transfer.base import Operation
from gcs.transfer.results import TransferError, TransferErrorKind

MAV_RESULT_NAME = {
    0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
    5: "IN_PROGRESS", 6: "CANCELLED",
}


class SetCurrent(Operation):
    name = "set current item"

    def __init__(self, seq: int, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        if seq < 0:
            raise ValueError(f"the current item must be 0 or more, not {seq}")
        self.seq = seq
        self._confirmation = 0
        self._by_message = False  # the command was UNSUPPORTED: MISSION_SET_CURRENT instead

    def _start(self, now: float) -> None:
        if self._by_message:
            self._emit(wire.mission_set_current(self.target, self.seq))
        else:
            self._emit(wire.set_current_command(self.target, self.seq, self._confirmation))
        self._wait(now, self.config.timeout_s)

    def _handle(self, msg: Any, now: float) -> None:
        if self._by_message:
            if msg.get_type() == "MISSION_CURRENT" and msg.seq == self.seq:
                self._finish()
            return
        if msg.get_type() != "COMMAND_ACK" or msg.command != mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            return
        if msg.result == mavlink.MAV_RESULT_UNSUPPORTED:
            self._by_message = True
            self._start(now)
        elif msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
            self._wait(now, self.config.timeout_s)
        elif msg.result == mavlink.MAV_RESULT_ACCEPTED:
            self._finish()
        else:
            name = MAV_RESULT_NAME.get(msg.result, str(msg.result))
            self._finish(TransferError(
                f"The vehicle refused to make item {self.seq} current [MAV_RESULT_{name}].",
                kind=TransferErrorKind.REJECTED, result=msg.result,
            ))

    def _on_timeout(self, now: float) -> None:
        self._confirmation = min(self._confirmation + 1, 255)
        self._start(now)
