"""Upload: send MISSION_COUNT, answer each request with MISSION_ITEM_INT, finish on the vehicle's ACK.

The vehicle drives the transfer. We answer MISSION_REQUEST and MISSION_REQUEST_INT alike (ArduPilot
still sends the former), any seq in range and as often as asked, since a lost item shows up as a
repeated request. When the vehicle goes quiet we re-send what it last asked for (and, with
`push_ahead`, the items after it, in case it was the vehicle's request that got lost). With
`upload_window` > 1 each new request also sends the items after it up to the window, so a long
radio link carries items back to back instead of one per round trip; ArduPilot takes every item
whose seq it expects next, whether it has asked for it yet or not.

Without pushing ahead (PX4, or --strict-protocol) a re-send of ours can only repair a lost item: if
it was the vehicle's next request that got lost, only the vehicle's own timer (`vehicle_resend_s`)
can repeat it. Either way silence in the item phase costs a retry once per that interval and our
quicker re-sends are free, so "stopped answering" means `retries` of the vehicle's own intervals
without a word.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import Any

from gcs.transfer import wire
from gcs.transfer.base import POSSIBLY_STALE, Operation
from gcs.transfer.results import (
    MISSION_ACCEPTED,
    MISSION_ERROR,
    MISSION_INVALID_SEQUENCE,
    MISSION_NO_SPACE,
    MISSION_OPERATION_CANCELLED,
    RESULT_NAME,
    TransferError,
    TransferErrorKind,
    rejected,
)
from gcs.transfer.validate import validate_items
from missions.items import RawItem

DEFAULT_VEHICLE_RESEND_S = 1.0  # ArduPilot's re-request interval, the slowest known

# Requests for an item already sent, with no progress since, before the vehicle is taken to be stuck
# (asking for the same item every 0.2 s forever kept an upload going past 90 s). Each repeat means
# our item was lost; twenty in a row at 50 % loss happens once in a million items.
STALLED_REQUESTS = 20

# Answers, once the last item went out, that may mean "I am no longer receiving": the ACK was lost.
NOT_RECEIVING = (MISSION_ERROR, MISSION_OPERATION_CANCELLED)
# Ends where the vehicle may still be waiting for items: it is told the upload is off.
OUT_OF_TIME = (TransferErrorKind.TIMEOUT, TransferErrorKind.DEADLINE, TransferErrorKind.STALLED)


class Step(enum.Enum):
    SEND_COUNT = "send count"  # waiting for the first request
    SEND_ITEMS = "send items"  # answering requests until the ACK
    NO_SPACE_WAIT = "no space"  # vehicle still booting: COUNT again shortly
    DONE = "done"


class Upload(Operation):
    name = "upload"

    def __init__(self, items: Sequence[RawItem], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.items = tuple(items)
        self.step = Step.SEND_COUNT
        self._last_requested = -1
        self._highest = -1
        self._count_sent_at = 0.0
        self._count_resent = False
        self._resend_s = self.config.item_timeout_s
        self._silent_rounds = 0
        self._sent_last = False
        self._sent_at: dict[int, float] = {}
        self._pushed_to = -1  # highest seq sent ahead of its request (upload_window > 1)
        self._vehicle_resend_s = self.config.vehicle_resend_s or DEFAULT_VEHICLE_RESEND_S
        self._charged_at = 0.0  # last progress, or the last retry spent waiting for the vehicle
        self._stopped_at: float | None = None  # a "not receiving" answer with no progress since
        self._repeats = 0  # requests for items already sent, since the last progress

    def _start(self, now: float) -> None:
        try:
            validate_items(self.items, self.mission_type)
        except TransferError as exc:
            self._finish(exc)
            return
        self._send_count(now)

    def _send_count(self, now: float) -> None:
        self.step = Step.SEND_COUNT
        self._count_sent_at = now
        self._emit(wire.count(self.target, len(self.items), self.mission_type))
        self._report(0, len(self.items))
        self._wait(now, self.config.timeout_s)

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            self._on_request(msg.seq, now)
        elif kind == "MISSION_ACK":
            if msg.type == MISSION_ACCEPTED:
                self.opaque_id = wire.opaque_id(msg)
            self._on_ack(msg.type, now)

    def _on_request(self, seq: int, now: float) -> None:
        if not 0 <= seq < len(self.items):
            return  # nonsense or stale (e.g. from a longer earlier attempt); the vehicle re-requests
        if self.step in (Step.SEND_COUNT, Step.NO_SPACE_WAIT):
            if seq != 0:
                return  # left over from an earlier transfer: a new upload always starts at item 0
            if not self._count_resent:
                # Round trip of COUNT -> first request, measured only when COUNT went once (Karn).
                # Capped at the vehicle's own re-request interval: a first round trip slowed by a
                # queue on the radio (2.4 s measured) made our re-sends so rare that ArduPilot's 8 s
                # upload timeout ran out at 30 % loss; a duplicate costs only bandwidth.
                rtt = now - self._count_sent_at
                self._resend_s = max(self.config.item_timeout_s, min(2.0 * rtt, self._vehicle_resend_s))
                self._set_budget(len(self.items), rtt)
            self.step = Step.SEND_ITEMS
        self._last_requested = seq
        fresh = seq > self._highest
        if not fresh:
            self._repeats += 1
            if self._repeats >= STALLED_REQUESTS:
                self.step = Step.DONE
                self._finish(TransferError(
                    f"The vehicle asked for {self._type_name} item {seq} {self._repeats} times without "
                    f"taking it or asking for the next one (after {max(self._highest, 0)} of "
                    f"{len(self.items)} items); the upload was stopped.", kind=TransferErrorKind.STALLED))
                return
        if not (fresh and now - self._sent_at.get(seq, -1e18) < self._resend_s):
            self._send_item(seq, now)  # unless we pushed it moments ago and it is still on its way
        window_end = min(len(self.items), seq + self.config.upload_window)
        for ahead in range(max(self._pushed_to + 1, seq + 1), window_end):
            self._send_item(ahead, now)
            self._pushed_to = ahead
        self._stopped_at = None  # asking for anything means it is still receiving
        if fresh:
            self._highest = seq
            self._charged_at = now
            self._silent_rounds = 0
            self._repeats = 0
            self._made_progress()
            self._report(seq, len(self.items))
        self._wait(now, self._resend_s)

    def _send_item(self, seq: int, now: float) -> None:
        self._emit(wire.item_message(self.items[seq], self.target))
        self._sent_at[seq] = now
        # From now on the vehicle may hold everything, and a late answer to a stale request can
        # be "not receiving" (ERROR) although the ACCEPTED that ended the transfer got lost.
        self._sent_last |= seq == len(self.items) - 1

    def _on_ack(self, result: int, now: float) -> None:
        total = len(self.items)
        if result == MISSION_ACCEPTED:
            # Only once the last item went out (pushed items may complete the upload without the
            # vehicle's requests reaching us); before that it is a stale ACK of something else.
            if self._sent_last or (total == 0 and self.step == Step.SEND_COUNT):
                self.step = Step.DONE
                self._report(total, total)
                self._finish()
            return
        if self._sent_last and result in NOT_RECEIVING:
            self._finish(self._unconfirmed(f"it answered MAV_MISSION_{RESULT_NAME[result]}"))
            return
        if result == MISSION_INVALID_SEQUENCE and self._resend_on_invalid_sequence(now):
            return
        if result == MISSION_ERROR and self.step == Step.SEND_COUNT:
            # PX4 answers COUNT with ERROR while it still receives an earlier upload of ours whose
            # cancel got lost, and every COUNT keeps that one alive: cancel it again, so the next
            # COUNT starts afresh.
            self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))
        if result in POSSIBLY_STALE:
            self.odd_ack = result
            if result in NOT_RECEIVING and self.step == Step.SEND_ITEMS and self._stopped_at is None:
                self._stopped_at = now
            return
        if result == MISSION_NO_SPACE and self.step != Step.SEND_ITEMS and self._booting(now):
            self.step = Step.NO_SPACE_WAIT
            self._count_resent = True
            self._wait(now, max(self.config.item_timeout_s, 0.5))
            return
        self.step = Step.DONE
        at = self._highest if self._highest >= 0 else None
        self._finish(rejected("upload", self.mission_type, result, at))

    def _finish(self, error: TransferError | None = None) -> None:
        if error is not None and error.kind in OUT_OF_TIME and not self.finished:
            # Tell the vehicle to stop waiting for items: ArduPilot refuses downloads and clears
            # (DENIED) while it thinks an upload is still coming.
            self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))
        super()._finish(error)

    def _resend_on_invalid_sequence(self, now: float) -> bool:
        """Pipelining: items arriving past a lost one draw INVALID_SEQUENCE. The vehicle still
        wants the one it last asked for, and it threw away everything behind it, so send that
        one and the window after it again at once. One loss draws one such ACK per item behind
        it; within half the re-send interval (about a round trip) they are taken as the same."""
        seq = self._last_requested
        if self.config.upload_window <= 1 or self.step != Step.SEND_ITEMS or seq < 0:
            return False
        if now - self._sent_at.get(seq, -1e18) > self._resend_s / 2:
            for again in range(seq, min(len(self.items), seq + self.config.upload_window)):
                self._send_item(again, now)
                self._pushed_to = max(self._pushed_to, again)
        return True

    def _unconfirmed(self, why: str) -> TransferError:
        return TransferError(
            f"Every item went out but the vehicle's final ACK never arrived ({why} after the last "
            "item); only reading the mission back can tell whether it was stored.",
            kind=TransferErrorKind.UNCONFIRMED,
        )

    def _fail_timeout(self, now: float) -> None:
        if self._sent_last:
            self._finish(self._unconfirmed("it went quiet"))
        else:
            super()._fail_timeout(now)

    def _fail_deadline(self, now: float) -> None:
        if self._sent_last:
            self._finish(self._unconfirmed("the deadline passed"))
        else:
            super()._fail_deadline(now)

    def _items_expected(self) -> int:
        return len(self.items)

    def _where(self) -> str:
        return f" (after {max(self._highest, 0)} of {len(self.items)} items)"

    def _spend_retry(self, now: float) -> bool:
        # While items flow, the vehicle asks again on its own timer however many of our re-sends
        # were lost, so a retry is spent once per that interval: "stopped answering" then means
        # `retries` of the vehicle's intervals in silence, not `retries` of our quicker re-sends
        # (1000 items at 30 % loss used to give up on a one-second stall of a loaded machine).
        if self.step != Step.SEND_ITEMS:
            return True
        if self._last_requested == len(self.items) - 1:
            return True  # the last item draws an answer even from a vehicle that already finished
        if now < self._charged_at + self._vehicle_resend_s:
            return False  # the vehicle has not yet had its own chance to ask again
        self._charged_at += self._vehicle_resend_s
        return True

    def _booting(self, now: float) -> bool:
        return self.started_at is not None and now - self.started_at < self.config.no_space_grace_s

    def _gave_up_on_us(self, now: float) -> bool:
        """ERROR or OPERATION_CANCELLED mid-upload may be stale, but a vehicle still receiving asks
        again within its re-request interval: two of those without progress mean its upload ended
        (ArduPilot's own timeout), and waiting out every retry would only delay the next attempt."""
        return (self._stopped_at is not None and self.step == Step.SEND_ITEMS
                and now - self._stopped_at > 2 * self._vehicle_resend_s + self._resend_s)

    def _on_timeout(self, now: float) -> None:
        if self._gave_up_on_us(now):
            self.step = Step.DONE
            self._finish(TransferError(
                f"The vehicle stopped receiving the upload of the {self._type_name} after "
                f"{max(self._highest, 0)} of {len(self.items)} items (it answered "
                f"MAV_MISSION_{RESULT_NAME[self.odd_ack or MISSION_ERROR]} and asked for nothing since).",
                kind=TransferErrorKind.TIMEOUT))
            return
        if self.step == Step.NO_SPACE_WAIT:
            self._retries_left += 1  # waiting out the boot is not a lost message
            self._send_count(now)
        elif self.step == Step.SEND_COUNT:
            self._count_resent = True
            self._send_count(now)
        else:
            # Silence means our item or the vehicle's next request was lost. Sending the item it
            # asked for and (with push_ahead) the next ones covers both in one round trip: ArduPilot
            # takes items whose seq it expects, in order, and answers INVALID_SEQUENCE to the rest.
            # The run grows while the silence lasts, since every lost request otherwise costs the
            # vehicle's own (1 s on ArduPilot) re-request timer.
            self._silent_rounds += 1
            ahead = min(self._silent_rounds, self.config.push_ahead)
            last = min(len(self.items), self._last_requested + 1 + ahead)
            for seq in range(self._last_requested, last):
                self._send_item(seq, now)
            self._wait(now, self._resend_s)

    def _on_cancel(self) -> None:
        self.step = Step.DONE
        self._emit(wire.ack(self.target, MISSION_OPERATION_CANCELLED, self.mission_type))
