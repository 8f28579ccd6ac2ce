import pytest

from gcs.transfer.base import POSSIBLY_STALE, TransferConfig
from gcs.transfer.download import Download, Step
from gcs.transfer.results import MISSION_OPERATION_CANCELLED, RESULT_NAME
from tests.gcs.fakes import Harness, ack, count, item_msg, items, run_out, types

MISSION = items(5)


def test_lossless_sequential_download():
    h = Harness(Download)
    assert types(h.take()) == ["MISSION_REQUEST_LIST"]
    sent = h.feed(count(5))
    assert types(sent) == ["MISSION_REQUEST_INT"] and sent[0].seq == 0
    for i in range(5):
        sent = h.feed(item_msg(MISSION[i]))
        expect = ["MISSION_REQUEST_INT"] if i < 4 else ["MISSION_ACK"]
        assert types(sent) == expect
    assert h.op.ok and h.op.items == MISSION
    assert h.progress[0] == (0, 5) and h.progress[-1] == (5, 5)


def test_pipelined_window_and_fast_re_request_of_a_lost_item():
    h = Harness(Download, config=TransferConfig(window=3))
    h.take()
    assert [m.seq for m in h.feed(count(5))] == [0, 1, 2]
    # item 0 was lost; item 1 arriving shows it: 0 is requested again, and 3 fills the window
    assert [m.seq for m in h.feed(item_msg(MISSION[1]))] == [0, 3]
    assert [m.seq for m in h.feed(item_msg(MISSION[1]))] == []  # duplicate ignored
    assert [m.seq for m in h.feed(item_msg(MISSION[2]))] == [4]
    h.feed(item_msg(MISSION[3]))
    h.feed(item_msg(MISSION[4]))
    assert not h.op.finished
    assert types(h.feed(item_msg(MISSION[0]))) == ["MISSION_ACK"]
    assert h.op.ok and h.op.items == MISSION


def test_legacy_mission_item_is_converted_to_integer_degrees():
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    h = Harness(Download)
    h.feed(count(1))
    legacy = mavlink.MAVLink_mission_item_message(
        255, 190, 0, 3, 16, 0, 1, 0, 0, 0, 0, 47.397742, 8.545594, 50, 0
    )
    h.feed(legacy)
    assert h.op.ok and h.op.items[0].x == 473977420 and h.op.items[0].y == 85455940


def test_empty_mission_acks_at_once():
    h = Harness(Download)
    h.take()
    assert types(h.feed(count(0))) == ["MISSION_ACK"]
    assert h.op.ok and h.op.items == []


def test_timeouts_re_request_then_give_up_after_5_retries():
    h = Harness(Download)
    h.take()
    for _ in range(5):
        assert types(h.advance(1.5)) == ["MISSION_REQUEST_LIST"]
    h.advance(1.5)
    assert h.op.error.kind == "timeout"
    h2 = Harness(Download)
    h2.feed(count(2))
    h2.feed(item_msg(MISSION[0]))
    for _ in range(5):
        assert [m.seq for m in h2.advance(0.25)] == [1]
    h2.advance(0.25)
    assert h2.op.error.kind == "timeout" and "Got 1 of 2 items" in str(h2.op.error)


def test_unrequested_and_out_of_range_items_are_ignored():
    h = Harness(Download)
    h.feed(count(2))
    assert h.feed(item_msg(MISSION[1])) == []  # not requested yet (window 1)
    assert h.feed(item_msg(MISSION[4])) == []
    assert h.op.step == Step.REQUEST_ITEMS and not h.op.items


@pytest.mark.parametrize("result", [r for r in RESULT_NAME if r != 0])
def test_vehicle_error_ack_ends_download(result):
    h = Harness(Download)
    h.feed(count(3))
    h.feed(ack(result))
    if result in POSSIBLY_STALE:
        assert not h.op.finished
        run_out(h)
        assert h.op.error.kind == "timeout"
    else:
        assert h.op.error.result == result
    assert RESULT_NAME[result] in str(h.op.error)


def test_cancel_sends_cancelled_ack():
    h = Harness(Download)
    h.feed(count(3))
    h.op.cancel()
    sent = h.take()
    assert types(sent) == ["MISSION_ACK"] and sent[0].type == 15 and h.op.error.kind == "cancelled"


def test_fence_download_ignores_mission_traffic():
    h = Harness(Download, mission_type=1)
    h.take()
    assert h.feed(count(3, mission_type=0)) == []
    assert [m.mission_type for m in h.feed(count(1, mission_type=1))] == [1]


@pytest.mark.parametrize("z", [float("nan"), float("inf")])
def test_an_item_with_no_altitude_stops_the_download_as_it_arrives(z):
    from dataclasses import replace

    h = Harness(Download)
    h.feed(count(5))
    h.feed(item_msg(MISSION[0]))
    sent = h.feed(item_msg(replace(MISSION[1], z=z)))
    assert types(sent) == ["MISSION_ACK"] and sent[0].type == MISSION_OPERATION_CANCELLED
    assert h.op.finished and h.op.error.kind == "invalid"
    assert "mission item 1 with altitude (z)" in str(h.op.error) and "not a number" in str(h.op.error)


def test_a_count_of_65535_items_is_refused_as_it_arrives():
    h = Harness(Download)
    h.take()
    sent = h.feed(count(65535))
    assert types(sent) == ["MISSION_ACK"] and sent[0].type == MISSION_OPERATION_CANCELLED
    assert h.op.finished and h.op.error.kind == "invalid"
    assert "reported 65535 mission items" in str(h.op.error) and "stopped" in str(h.op.error)
    h = Harness(Download)
    h.take()
    assert types(h.feed(count(65534))) == ["MISSION_REQUEST_INT"]  # large, but a count
