"""Every transfer has an end: an overall deadline derived from the item count, the measured round
trip and the retries (or given), a vehicle stuck asking for one item, and a caller's cutoff."""

from __future__ import annotations

import pytest

from gcs.transfer.base import TransferConfig
from gcs.transfer.download import Download
from gcs.transfer.upload import STALLED_REQUESTS, Upload
from missions.items import RawItem
from tests.gcs.fakes import Harness, ack, count, item_msg, items, request, types

CANCELLED = 15


def _acks(h: Harness) -> list[int]:
    return [m.type for m in h.history if m.get_type() == "MISSION_ACK"]


def _slow_vehicle(h: Harness, n: int, gap_s: float) -> float:
    """A vehicle that asks for each next item only `gap_s` after the last: progress, but slow.
    Returns the seconds until the operation finished (or the vehicle ran out of items)."""
    start = h.now
    for seq in range(n):
        h.feed(request(seq))
        if h.op.finished:
            break
        steps = int(gap_s / 0.25)
        for _ in range(steps):
            h.advance(0.25)
            if h.op.finished:
                return h.now - start
    return h.now - start


def test_the_derived_budget_grows_with_the_items_and_the_round_trip():
    config = TransferConfig()
    assert config.budget_s(100) > config.budget_s(10) > config.budget_s(0) > 0
    assert config.budget_s(10, rtt_s=2.0) > config.budget_s(10, rtt_s=0.01)
    assert TransferConfig(deadline_s=7.0).budget_s(1000) == 7.0
    with pytest.raises(ValueError):
        TransferConfig(deadline_s=0.0)


def test_a_slow_but_moving_upload_stops_at_its_derived_deadline_and_cancels():
    n = 25
    h = Harness(Upload, items=items(n), config=TransferConfig(vehicle_resend_s=1.0))
    h.take()
    took = _slow_vehicle(h, n, gap_s=3.0)  # 75 s at this pace; each request resets the retries
    assert h.op.finished and h.op.error is not None and h.op.error.kind == "deadline"
    budget = TransferConfig(vehicle_resend_s=1.0).budget_s(n, rtt_s=0.0)
    assert abs(took - budget) <= 0.5, (took, budget)
    assert "stopped at its deadline" in str(h.op.error) and "of 25 items" in str(h.op.error)
    assert not h.op.error.silent  # the vehicle did answer
    assert _acks(h) == [CANCELLED]  # so it stops waiting for items


def test_a_given_deadline_cuts_the_upload_sooner():
    h = Harness(Upload, items=items(25), config=TransferConfig(deadline_s=10.0))
    took = _slow_vehicle(h, 25, gap_s=3.0)
    assert h.op.error.kind == "deadline" and abs(took - 10.0) <= 0.25
    assert _acks(h) == [CANCELLED]


def test_a_callers_cutoff_before_the_budget_is_named_as_the_transactions():
    h = Harness(Upload, items=items(25))
    h.op.cutoff = h.now + 5.0
    assert h.op.wake_at <= h.now + 5.0
    took = _slow_vehicle(h, 25, gap_s=3.0)
    assert h.op.error.kind == "deadline" and abs(took - 5.0) <= 0.25
    assert "the transaction's deadline" in str(h.op.error)


def test_a_vehicle_asking_for_item_0_forever_is_stopped_after_a_bounded_number_of_requests():
    h = Harness(Upload, items=items(25))
    h.take()
    start = h.now
    for _ in range(STALLED_REQUESTS + 5):
        h.feed(request(0))
        if h.op.finished:
            break
        h.advance(0.2)
    assert h.op.finished and h.op.error.kind == "stalled"
    assert h.now - start < STALLED_REQUESTS * 0.2 + 0.01
    assert "asked for mission item 0 20 times" in str(h.op.error)
    assert _acks(h) == [CANCELLED]


def test_repeats_interleaved_with_progress_are_not_a_stall():
    # Every item lost twice (each re-requested twice) still completes: progress resets the count.
    n = 30
    h = Harness(Upload, items=items(n))
    for seq in range(n):
        for _ in range(3):
            h.feed(request(seq))
        h.advance(0.1)
    assert not h.op.finished
    h.feed(ack(0))
    assert h.op.ok


def test_a_silent_vehicle_gives_a_timeout_marked_silent():
    h = Harness(Upload, items=items(3))
    for _ in range(200):
        if h.op.finished:
            break
        h.advance(0.25)
    assert h.op.error.kind == "timeout" and h.op.error.silent


def test_a_download_learns_its_budget_from_the_count():
    h = Harness(Download, config=TransferConfig(window=1))
    before = h.op.give_up_at
    h.advance(0.05)
    h.feed(count(200))
    assert h.op.give_up_at > before  # 200 items take longer than an empty list
    assert h.op.rtt_s == pytest.approx(0.05)
    one = RawItem(seq=0, frame=3, command=16, x=1, y=2, z=3.0)
    assert types(h.feed(item_msg(one))) == ["MISSION_REQUEST_INT"]
    assert h.op.heard and not h.op.finished
