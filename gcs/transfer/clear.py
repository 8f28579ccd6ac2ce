"""Clear: MISSION_CLEAR_ALL, finished by the vehicle's MISSION_ACK."""

from __future__ import annotations

from typing import Any

from gcs.transfer import wire
from gcs.transfer.base import POSSIBLY_STALE, Operation
from gcs.transfer.results import MISSION_ACCEPTED, rejected


class Clear(Operation):
    name = "clear"

    def _start(self, now: float) -> None:
        self._emit(wire.clear_all(self.target, self.mission_type))
        self._wait(now, self.config.timeout_s)

    def _handle(self, msg: Any, now: float) -> None:
        if msg.get_type() != "MISSION_ACK":
            return
        if msg.type == MISSION_ACCEPTED:
            self._finish()
        elif msg.type in POSSIBLY_STALE:
            self.odd_ack = msg.type
        else:
            self._finish(rejected("clearing", self.mission_type, msg.type))

    def _on_timeout(self, now: float) -> None:
        self._start(now)
