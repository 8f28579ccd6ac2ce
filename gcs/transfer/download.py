"""Download: REQUEST_LIST, then MISSION_REQUEST_INT for every item, then our ACK.

We drive this one, so it can be pipelined: up to `config.window` requests are in flight. When an
item arrives, every request sent before the one it answers and still unanswered is taken as lost
and sent again at once (like TCP's fast retransmit); a quiet link re-sends all that is outstanding.
Only ArduPilot answers requests out of order, so the window is 1 unless the caller knows better.
"""

from __future__ import annotations

import enum
import itertools
import math
from typing import Any

from gcs.transfer import wire
from gcs.transfer.base import POSSIBLY_STALE, Operation
from gcs.transfer.results import (
    MISSION_ACCEPTED,
    MISSION_OPERATION_CANCELLED,
    MISSION_TYPE_NAME,
    TransferError,
    TransferErrorKind,
    rejected,
)
from missions.items import RawItem

UINT16_MAX = 65535  # MISSION_COUNT.count is a uint16


class Step(enum.Enum):
    REQUEST_LIST = "request list"
    REQUEST_ITEMS = "request items"
    DONE = "done"


class Download(Operation):
    name = "download"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.step = Step.REQUEST_LIST
        self.count = 0
        self._received: dict[int, RawItem] = {}
        self._outstanding: dict[int, int] = {}  # seq -> order in which its latest request went out
        self._next_seq = 0
        self._order = itertools.count()
        self._list_sent_at = 0.0
        self._list_resent = False
        self._resend_s = self.config.item_timeout_s

    @property
    def items(self) -> list[RawItem]:
        """The downloaded items in seq order (complete only once finished without error)."""
        return [self._received[seq] for seq in sorted(self._received)]

    def _start(self, now: float) -> None:
        self._send_list(now)

    def _send_list(self, now: float) -> None:
        self._list_sent_at = now
        self._emit(wire.request_list(self.target, self.mission_type))
        self._wait(now, self.config.timeout_s)

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "MISSION_COUNT" and self.step == Step.REQUEST_LIST:
            self.opaque_id = wire.opaque_id(msg)
            self._on_count(msg.count, now)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.step == Step.REQUEST_ITEMS:
            self._on_item(msg, now)
        elif kind == "MISSION_ACK" and msg.type in POSSIBLY_STALE:
            self.odd_ack = msg.type
        elif kind == "MISSION_ACK" and msg.type != MISSION_ACCEPTED:
            self.step = Step.DONE
            self._finish(rejected("download", self.mission_type, msg.type))

    def _on_count(self, count: int, now: float) -> None:
        if count >= UINT16_MAX:
            # The largest count MAVLink carries, and no autopilot's store (ArduPilot's and PX4's
            # hold a few thousand items at most): a corrupt count, which would take hours to read.
            self.step = Step.DONE
            self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))
            self._finish(TransferError(
                f"The vehicle reported {count} {MISSION_TYPE_NAME.get(self.mission_type, 'list')} items, "
                "the largest count MAVLink can carry and more than any autopilot stores; taken as a "
                "corrupt count, the download was stopped.", kind=TransferErrorKind.INVALID))
            return
        rtt = None
        if not self._list_resent:
            rtt = now - self._list_sent_at
            self._resend_s = max(self.config.item_timeout_s, 2.0 * rtt)
        self.count = count
        self._set_budget(count, rtt)
        self._made_progress()
        self._report(0, count)
        if count == 0:
            self._complete()
            return
        self.step = Step.REQUEST_ITEMS
        self._fill_window()
        self._wait(now, self._resend_s)

    def _on_item(self, msg: Any, now: float) -> None:
        seq = msg.seq
        if seq >= self.count or seq in self._received:
            return  # duplicate or stray
        if seq not in self._outstanding:
            return  # an answer to nobody's request
        item = wire.item_from_message(msg)
        if not math.isfinite(item.z):
            # NaN is "unset" for a param, never for an altitude: a list holding one cannot be
            # flown, backed up or restored, so it is refused here rather than when written out.
            self.step = Step.DONE
            self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))
            self._finish(TransferError(
                f"The vehicle sent {MISSION_TYPE_NAME.get(self.mission_type, 'list')} item {seq} with "
                f"altitude (z) {item.z}, which is not a number; the download was stopped.",
                kind=TransferErrorKind.INVALID))
            return
        self._received[seq] = item
        answered = self._outstanding.pop(seq)
        for lost in [s for s, order in self._outstanding.items() if order < answered]:
            self._request(lost)
        self._made_progress()
        self._report(len(self._received), self.count)
        if len(self._received) == self.count:
            self._complete()
            return
        self._fill_window()
        self._wait(now, self._resend_s)

    def _fill_window(self) -> None:
        while len(self._outstanding) < self.config.window and self._next_seq < self.count:
            self._request(self._next_seq)
            self._next_seq += 1

    def _request(self, seq: int) -> None:
        self._outstanding[seq] = next(self._order)
        self._emit(wire.request_int(self.target, seq, self.mission_type))

    def _complete(self) -> None:
        self.step = Step.DONE
        self._emit(wire.ack(self.target, MISSION_ACCEPTED, self.mission_type))
        self._report(self.count, self.count)
        self._finish()

    def _on_timeout(self, now: float) -> None:
        if self.step == Step.REQUEST_LIST:
            self._list_resent = True
            self._send_list(now)
            return
        for seq in sorted(self._outstanding, key=self._outstanding.__getitem__):
            self._request(seq)
        self._wait(now, self._resend_s)

    def _on_cancel(self) -> None:
        self.step = Step.DONE
        self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))

    def _fail_timeout(self, now: float) -> None:
        super()._fail_timeout(now)
        if self.error and self.count:
            self.error = TransferError(
                f"{self.error} Got {len(self._received)} of {self.count} items.",
                kind=TransferErrorKind.TIMEOUT)

    def _where(self) -> str:
        return f" (got {len(self._received)} of {self.count} items)" if self.count else ""
