"""What every mission operation shares: timeouts, retries, progress, cancel and a finish that fires once.

An operation is sans-IO: the caller feeds it `on_message(msg, now)` and `on_tick(now)` and it hands
the messages it wants sent to a `send` callback. Time only comes in through `now`, so tests drive it
with a fake clock and nothing sleeps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gcs.transfer.results import (
    MISSION_ERROR,
    MISSION_INVALID_SEQUENCE,
    MISSION_OPERATION_CANCELLED,
    MISSION_TYPE_NAME,
    RESULT_NAME,
    TransferError,
    TransferErrorKind,
)
from gcs.transfer.wire import Target

# ACK results that are as likely a late answer to an earlier exchange (an item re-sent after the
# vehicle finished, a previous attempt's last words) as an answer to this one: noted, not fatal;
# if the vehicle then goes quiet the timeout error names them.
POSSIBLY_STALE = frozenset({MISSION_ERROR, MISSION_INVALID_SEQUENCE, MISSION_OPERATION_CANCELLED})

# Each item's share of an operation's overall deadline, in round trips (the measured one, or the
# item timeout while none is measured): an item lost both ways at 30 % loss, twice, still fits.
ITEM_ROUND_TRIPS = 4.0
# Mission-protocol answers that prove the vehicle is taking part; MISSION_CURRENT and
# MISSION_ITEM_REACHED are streamed whether or not anyone is transferring.
ANSWERS = frozenset({"MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_COUNT",
                     "MISSION_ITEM", "MISSION_ITEM_INT"})

Send = Callable[[Any], None]
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class TransferConfig:
    """Defaults from the MAVLink mission protocol guide and QGC's PlanManager."""

    timeout_s: float = 1.5  # waiting for an answer to COUNT, REQUEST_LIST or CLEAR_ALL
    item_timeout_s: float = 0.25  # waiting for the next item step before re-sending it
    # re-sends of one step before giving up; progress resets the count. Upload items: at most one
    # retry per vehicle_resend_s, however often we re-send.
    retries: int = 5
    no_space_grace_s: float = 5.0  # NO_SPACE this soon after start means "still booting": retry
    window: int = 1  # download requests in flight (pipelining; only ArduPilot answers out of order)
    # Upload: items sent beyond the requested one when the vehicle goes quiet (0: only the requested
    # one). ArduPilot takes any item whose seq it expects next and answers INVALID_SEQUENCE to the
    # rest; other autopilots are not known to tolerate unrequested items.
    push_ahead: int = 0
    # Upload: items kept in flight ahead of the vehicle's requests (1: answer requests only, as the
    # protocol describes). Same tolerance needed as for push_ahead.
    upload_window: int = 1
    # Upload: how long the vehicle waits before asking again for an item it did not get (ArduPilot
    # 1 s, PX4 0.25 s; None: 1 s, the slowest known). Our quicker re-sends only repair a lost item;
    # when the vehicle's request was lost only the vehicle can repeat it, so a retry is spent once
    # per such interval, never faster.
    vehicle_resend_s: float | None = None
    # Overall deadline of one operation, from its start (None: derived from the item count, the
    # measured round trip and the retries; see budget_s). When it passes the operation stops.
    deadline_s: float | None = None

    def __post_init__(self) -> None:
        if self.timeout_s <= 0 or self.item_timeout_s <= 0:
            raise ValueError("transfer timeouts must be positive")
        if self.retries < 0:
            raise ValueError("retries must be zero or more")
        if self.upload_window < 1:
            raise ValueError("the upload window must be at least one item")
        if self.push_ahead < 0:
            raise ValueError("push_ahead must be zero or more")
        if self.window < 1:
            raise ValueError("the download window must be at least one request")
        if self.vehicle_resend_s is not None and self.vehicle_resend_s <= 0:
            raise ValueError("vehicle_resend_s must be positive")
        if self.deadline_s is not None and not self.deadline_s > 0:
            raise ValueError("the transfer deadline must be positive")

    def budget_s(self, n_items: int, rtt_s: float | None = None) -> float:
        """The longest an operation on n items may take: every retry of the opening exchange and of
        the vehicle's own re-request interval, then ITEM_ROUND_TRIPS round trips per item."""
        if self.deadline_s is not None:
            return self.deadline_s
        resend = self.vehicle_resend_s or 1.0
        per_item = ITEM_ROUND_TRIPS * max(self.item_timeout_s, rtt_s or 0.0)
        return (self.retries + 1) * (self.timeout_s + resend) + n_items * per_item


class Operation:
    """Base of upload, download, clear and set-current; subclasses define start/handle/timeout."""

    name = "operation"

    def __init__(
        self,
        *,
        target: Target,
        mission_type: int = 0,
        send: Send,
        config: TransferConfig | None = None,
        progress: Progress | None = None,
    ) -> None:
        if mission_type not in MISSION_TYPE_NAME:
            raise ValueError(f"mission_type must be 0 (mission), 1 (fence) or 2 (rally), not {mission_type}")
        self.target = target
        self.mission_type = mission_type
        self.config = config or TransferConfig()
        self._send = send
        self._progress = progress
        self.error: TransferError | None = None
        self.finished = False
        self.deadline = math.inf  # the next re-send or retry
        self.give_up_at = math.inf  # the whole operation's deadline (set at start)
        self.cutoff = math.inf  # a caller's deadline (a transaction's), if earlier
        self.rtt_s: float | None = None  # the opening exchange's round trip, where measured
        self.heard = False  # whether the vehicle answered anything of the mission protocol
        self.started_at: float | None = None
        self._retries_left = self.config.retries
        self._last_reported: tuple[int, int] | None = None
        self.odd_ack: int | None = None  # the last POSSIBLY_STALE result seen
        # The vehicle's id of the list it holds (MAVLink 2 opaque_id: PX4's CRC32 of the items; 0,
        # so None, where a firmware has none): from the ACK of an upload, the COUNT of a download.
        self.opaque_id: int | None = None

    # -- driven by the caller ------------------------------------------------------------------
    def start(self, now: float) -> None:
        self.started_at = now
        self._start(now)
        if not self.finished:
            self._set_budget(self._items_expected())

    @property
    def wake_at(self) -> float:
        """When on_tick next has something to do: a re-send, a retry or the overall deadline."""
        return min(self.deadline, self.give_up_at, self.cutoff)

    def on_message(self, msg: Any, now: float) -> None:
        if self.finished:
            return
        if getattr(msg, "mission_type", self.mission_type) != self.mission_type:
            return  # another mission type's traffic (e.g. a fence transfer by someone else)
        self.heard |= msg.get_type() in ANSWERS
        self._handle(msg, now)

    def on_tick(self, now: float) -> None:
        if self.finished:
            return
        if now >= min(self.give_up_at, self.cutoff):
            self._fail_deadline(now)
            return
        if now < self.deadline:
            return
        if self._spend_retry(now):
            if self._retries_left <= 0:
                self._fail_timeout(now)
                return
            self._retries_left -= 1
        self._on_timeout(now)

    def cancel(self) -> None:
        """Stop now; the vehicle is told so it does not wait for us."""
        if not self.finished:
            self._on_cancel()
            self._finish(TransferError(f"The {self.name} was cancelled.", kind=TransferErrorKind.CANCELLED))

    @property
    def ok(self) -> bool:
        return self.finished and self.error is None

    # -- for subclasses ------------------------------------------------------------------------
    def _start(self, now: float) -> None:
        raise NotImplementedError

    def _handle(self, msg: Any, now: float) -> None:
        raise NotImplementedError

    def _on_timeout(self, now: float) -> None:
        raise NotImplementedError

    def _on_cancel(self) -> None:
        pass

    def _spend_retry(self, now: float) -> bool:
        """Whether this timeout counts against the retries (a subclass may re-send for free)."""
        return True

    def _items_expected(self) -> int:
        """Items this operation moves, as far as known (a download learns its count later)."""
        return 0

    def _set_budget(self, n_items: int, rtt_s: float | None = None) -> None:
        self.rtt_s = rtt_s if rtt_s is not None else self.rtt_s
        if self.started_at is not None:
            self.give_up_at = self.started_at + self.config.budget_s(n_items, self.rtt_s)

    def _fail_deadline(self, now: float) -> None:
        waited = now - (self.started_at if self.started_at is not None else now)
        whose = "the transaction's" if self.cutoff <= self.give_up_at else "its"
        self._finish(TransferError(
            f"The {self.name} of the {self._type_name} was stopped at {whose} deadline, "
            f"{waited:.1f} s in{self._where()}.", kind=TransferErrorKind.DEADLINE, silent=not self.heard))

    def _where(self) -> str:
        """Where the operation stood, for its error message (a subclass says more)."""
        return ""

    def _fail_timeout(self, now: float) -> None:
        waited = now - (self.started_at if self.started_at is not None else now)
        last = ""
        if self.odd_ack is not None:
            last = f"; its last answer was MAV_MISSION_{RESULT_NAME[self.odd_ack]}"
        self._finish(TransferError(
            f"The vehicle stopped answering during {self.name} of the {self._type_name} "
            f"({self.config.retries} retries without an answer, {waited:.1f} s in{last}).",
            kind=TransferErrorKind.TIMEOUT, silent=not self.heard,
        ))

    @property
    def _type_name(self) -> str:
        return MISSION_TYPE_NAME[self.mission_type]

    def _emit(self, msg: Any) -> None:
        self._send(msg)

    def _wait(self, now: float, seconds: float) -> None:
        self.deadline = now + seconds

    def _made_progress(self) -> None:
        self._retries_left = self.config.retries

    def _report(self, done: int, total: int) -> None:
        if self._progress and (done, total) != self._last_reported:
            self._last_reported = (done, total)
            self._progress(done, total)

    def _finish(self, error: TransferError | None = None) -> None:
        if self.finished:
            return
        self.finished = True
        self.error = error
        self.deadline = math.inf
