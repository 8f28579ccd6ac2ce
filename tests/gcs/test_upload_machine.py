import pytest

from gcs.transfer.base import POSSIBLY_STALE, TransferConfig
from gcs.transfer.results import RESULT_NAME
from gcs.transfer.upload import Step, Upload
from missions.items import RawItem
from tests.gcs.fakes import Harness, ack, items, request, run_out, types


def test_lossless_upload_answers_legacy_and_int_requests_with_item_int():
    h = Harness(Upload, items=items(3))
    first = h.take()
    assert types(first) == ["MISSION_COUNT"] and first[0].count == 3
    for seq, legacy in ((0, True), (1, False), (2, True)):
        sent = h.feed(request(seq, legacy=legacy))
        assert types(sent) == ["MISSION_ITEM_INT"] and sent[0].seq == seq
        assert sent[0].x == 473977420 + seq
    assert not h.op.finished
    h.feed(ack(0))
    assert h.op.ok and h.op.step == Step.DONE
    assert h.progress == [(0, 3), (1, 3), (2, 3), (3, 3)]


def test_duplicate_and_out_of_order_requests_are_answered():
    h = Harness(Upload, items=items(3))
    h.take()
    assert [m.seq for m in h.feed(request(0))] == [0]
    assert [m.seq for m in h.feed(request(0))] == [0]  # our item was lost: vehicle asks again
    assert [m.seq for m in h.feed(request(2))] == [2]
    assert [m.seq for m in h.feed(request(1))] == [1]
    assert h.feed(request(7)) == []  # beyond the mission: ignored, not a crash
    h.feed(ack(0))
    assert h.op.ok


def test_stale_accept_before_all_items_does_not_finish():
    h = Harness(Upload, items=items(2))
    h.take()
    h.feed(ack(0))  # e.g. a late ACK of an earlier clear
    assert not h.op.finished
    h.feed(request(0))
    h.feed(ack(0))
    assert not h.op.finished
    h.feed(request(1))
    h.feed(ack(0))
    assert h.op.ok


def test_invalid_sequence_ack_mid_transfer_is_not_fatal():
    h = Harness(Upload, items=items(2))
    h.feed(request(0))
    h.feed(ack(13))
    assert not h.op.finished
    h.feed(request(1))
    h.feed(ack(0))
    assert h.op.ok


@pytest.mark.parametrize("result", [r for r in RESULT_NAME if r != 0])
def test_every_mission_result_ends_in_a_named_error(result):
    h = Harness(Upload, items=items(3), config=TransferConfig(no_space_grace_s=0.0))
    h.feed(request(0))
    h.feed(ack(result))
    if result in POSSIBLY_STALE:
        # could be a late answer to an earlier exchange: noted, and named if the vehicle goes quiet
        assert not h.op.finished
        run_out(h)
        assert h.op.error.kind == "timeout"
    else:
        assert h.op.finished and h.op.error.result == result
        assert str(h.op.error).startswith("The vehicle ")
    assert f"MAV_MISSION_{RESULT_NAME[result]}" in str(h.op.error)


def test_stale_error_then_progress_completes():
    h = Harness(Upload, items=items(2))
    h.feed(ack(1))  # a previous attempt's last words
    h.feed(request(0))
    h.feed(request(1))
    h.feed(ack(0))
    assert h.op.ok


def test_no_space_while_booting_is_retried_then_succeeds():
    h = Harness(Upload, items=items(1), config=TransferConfig(no_space_grace_s=3.0))
    h.take()
    for _ in range(4):  # 2 s of NO_SPACE answers, more than `retries` would allow if counted
        assert h.feed(ack(4)) == []
        assert h.op.step == Step.NO_SPACE_WAIT
        assert types(h.advance(0.5)) == ["MISSION_COUNT"]
    h.feed(request(0))
    h.feed(ack(0))
    assert h.op.ok


def test_no_space_after_grace_is_reported():
    h = Harness(Upload, items=items(1), config=TransferConfig(no_space_grace_s=1.0))
    h.advance(1.2)
    h.feed(ack(4))
    assert h.op.error is not None and h.op.error.result == 4


def test_silent_vehicle_gets_count_resent_then_gives_up_after_5_retries():
    h = Harness(Upload, items=items(2))
    h.take()
    resent = []
    for _ in range(5):
        assert h.advance(1.49) == []
        resent += h.advance(0.01)
    assert types(resent) == ["MISSION_COUNT"] * 5
    assert not h.op.finished
    gave_up = h.advance(1.5)
    assert h.op.finished and h.op.error.kind == "timeout"
    assert types(gave_up) == ["MISSION_ACK"] and gave_up[0].type == 15  # the vehicle is told
    assert "stopped answering" in str(h.op.error)
    assert h.now - 100.0 == pytest.approx(9.0)


PUSH = TransferConfig(push_ahead=8)


def test_item_phase_pushes_a_growing_run_of_items_and_progress_resets_retries():
    h = Harness(Upload, items=items(12), config=PUSH)
    h.take()
    h.feed(request(0))
    runs = [[m.seq for m in h.advance(0.25)] for _ in range(5)]
    # the asked-for item and the next ones, in case it was the vehicle's request that got lost
    assert runs == [[0, 1], [0, 1, 2], [0, 1, 2, 3], [0, 1, 2, 3, 4], [0, 1, 2, 3, 4, 5]]
    h.feed(request(10))  # progress: a fresh set of retries and a short run again
    progress_at = h.now
    assert [m.seq for m in h.take()] == []
    runs = []
    while not h.op.finished:
        runs.append([m.seq for m in h.advance(0.25)])
    assert all(run == [10, 11] for run in runs[:-1])  # nothing beyond the last item
    # A retry is spent once per the vehicle's own 1 s re-request interval, not per 0.25 s re-send:
    # the 5 retries last 6 s of silence.
    assert h.now - progress_at == pytest.approx(6.0)
    # the last item went out, so the vehicle may hold it all: not a plain timeout
    assert h.op.error is not None and h.op.error.kind == "unconfirmed"


def test_without_push_ahead_only_the_requested_item_is_re_sent():
    h = Harness(Upload, items=items(12))
    for seq in range(4):
        h.feed(request(seq))
    assert [[m.seq for m in h.advance(0.25)] for _ in range(3)] == [[3], [3], [3]]


PX4 = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=10, vehicle_resend_s=0.25)


def test_lost_requests_wait_for_the_vehicles_own_re_request_timer():
    """PX4 re-requests every 250 ms. Our 50 ms re-sends of the item it already holds cannot replace
    its lost request for the next one, so they must not use up the retries: with the request for
    item 4 lost twice, 10 retries of 50 ms gave up 0.55 s in, before PX4's third request came."""
    h = Harness(Upload, items=items(8), config=PX4)
    for seq in range(4):
        h.feed(request(seq, legacy=False))
    resent = [m.seq for _ in range(13) for m in h.advance(0.05)]  # 0.65 s: two re-requests lost
    assert set(resent) == {3} and not h.op.finished
    assert [m.seq for m in h.feed(request(4, legacy=False))] == [4]  # the third one arrives
    for seq in range(5, 8):
        h.feed(request(seq, legacy=False))
    h.feed(ack(0))
    assert h.op.ok


def test_a_vehicle_silent_for_its_own_re_request_intervals_is_given_up():
    h = Harness(Upload, items=items(8), config=PX4)
    h.feed(request(0, legacy=False))
    run_out(h, step=0.05, limit=200)
    assert h.op.error is not None and h.op.error.kind == "timeout"
    assert 2.7 <= h.now - 100.0 <= 2.85  # (retries + 1) x 250 ms, not x 50 ms


def test_a_request_left_over_from_an_earlier_upload_does_not_start_this_one():
    h = Harness(Upload, items=items(8), config=PX4)
    h.take()
    assert h.feed(request(5, legacy=False)) == []  # the vehicle's last words to a failed attempt
    assert h.op.step == Step.SEND_COUNT
    assert [m.seq for m in h.feed(request(0, legacy=False))] == [0]
    assert h.progress[-1] == (0, 8)  # progress starts from 0, not from 5


def test_error_to_count_cancels_the_vehicles_earlier_upload_before_counting_again():
    """PX4 refuses COUNT with ERROR while still receiving an upload of ours whose cancel was lost."""
    h = Harness(Upload, items=items(3), config=PX4)
    h.take()
    sent = h.feed(ack(1))
    assert types(sent) == ["MISSION_ACK"] and sent[0].type == 15 and not h.op.finished
    assert types(h.advance(0.2)) == ["MISSION_COUNT"]
    for seq in range(3):
        h.feed(request(seq, legacy=False))
    h.feed(ack(0))
    assert h.op.ok


def test_push_ahead_is_capped():
    h = Harness(Upload, items=items(30), config=PUSH)
    h.feed(request(0))
    for _ in range(5):
        h.advance(0.25)
    h.feed(request(1))
    h.feed(request(1))
    runs = [len(h.advance(0.25)) for _ in range(5)]
    assert max(runs) <= 9


def test_lost_final_ack_then_error_is_unconfirmed_not_failed():
    h = Harness(Upload, items=items(2))
    h.feed(request(0))
    h.feed(request(1))
    assert [m.seq for m in h.advance(0.25)] == [1]  # the final ACK did not come: re-send the last item
    h.feed(ack(1))  # "not receiving": it already completed
    assert h.op.error.kind == "unconfirmed" and "reading the mission back" in str(h.op.error)


def test_lost_final_ack_then_silence_is_unconfirmed():
    h = Harness(Upload, items=items(2))
    h.feed(request(0))
    h.feed(request(1))
    for _ in range(6):
        h.advance(0.25)
    assert h.op.error.kind == "unconfirmed"


def test_error_after_pushing_the_last_item_unrequested_is_unconfirmed():
    h = Harness(Upload, items=items(3), config=PUSH)
    h.feed(request(0))
    h.advance(0.25)  # pushes 0, 1
    h.advance(0.25)  # pushes 0, 1, 2: the vehicle may now complete without asking for 2
    h.feed(ack(1))
    assert h.op.error.kind == "unconfirmed"


def test_error_after_the_last_item_went_out_is_unconfirmed():
    h = Harness(Upload, items=items(2))
    h.feed(request(0))
    h.feed(request(1))
    h.feed(request(0))  # a stale re-request, answered after the vehicle completed
    h.feed(ack(1))  # ... so its ERROR may just mean "not receiving"
    assert h.op.error.kind == "unconfirmed"


def test_error_before_the_last_item_went_out_is_a_rejection():
    h = Harness(Upload, items=items(3))
    h.feed(request(0))
    h.feed(request(1))
    h.feed(ack(5))
    assert h.op.error.kind == "rejected" and "(after item 1)" in str(h.op.error)


def test_resend_interval_grows_with_measured_round_trip():
    h = Harness(Upload, items=items(2))
    h.advance(0.4)  # COUNT -> first request took 0.4 s on a slow radio
    h.feed(request(0))
    assert h.advance(0.5) == []  # 2 x RTT = 0.8 s before re-sending
    assert [m.seq for m in h.advance(0.31)] == [0]


def test_cancel_tells_vehicle_and_finishes_once():
    h = Harness(Upload, items=items(3))
    h.feed(request(0))
    h.op.cancel()
    sent = h.take()
    assert types(sent) == ["MISSION_ACK"] and sent[0].type == 15
    assert h.op.error.kind == "cancelled"
    h.op.cancel()
    h.feed(request(1))
    assert h.take() == [] and h.op.error.kind == "cancelled"


def test_other_mission_type_is_ignored():
    h = Harness(Upload, items=items(1, mission_type=1), mission_type=1)
    h.take()
    assert h.feed(request(0, mission_type=0)) == []
    assert [m.mission_type for m in h.feed(request(0, mission_type=1))] == [1]


@pytest.mark.parametrize(
    "bad, field",
    [
        ([RawItem(seq=0, frame=3, command=16), RawItem(seq=2, frame=3, command=16)], "seq 2"),
        ([RawItem(seq=0, frame=3, command=16, mission_type=1)], "mission_type 1"),
        ([RawItem(seq=0, frame=3, command=16, x=950000000)], "latitude"),
        ([RawItem(seq=0, frame=3, command=16, y=-1810000000)], "longitude"),
        ([RawItem(seq=0, frame=300, command=16)], "frame"),
    ],
)
def test_validation_before_sending(bad, field):
    h = Harness(Upload, items=bad)
    assert h.take() == []
    assert h.op.error.kind == "invalid" and field in str(h.op.error)
    assert "Nothing was sent" in str(h.op.error)


def test_empty_upload_finishes_on_ack():
    h = Harness(Upload, items=[])
    assert h.take()[0].count == 0
    h.feed(ack(0))
    assert h.op.ok


def test_stale_request_during_an_empty_upload_is_ignored():
    h = Harness(Upload, items=[])
    h.take()
    assert h.feed(request(3)) == []
    assert h.op.step == Step.SEND_COUNT
    assert types(h.advance(1.5)) == ["MISSION_COUNT"]
    h.feed(ack(0))
    assert h.op.ok


def test_upload_window_keeps_items_in_flight_ahead_of_requests():
    h = Harness(Upload, items=items(6), config=TransferConfig(upload_window=3))
    h.take()
    assert [m.seq for m in h.feed(request(0))] == [0, 1, 2]
    assert [m.seq for m in h.feed(request(1))] == [3]  # 1 is already on its way
    assert [m.seq for m in h.feed(request(2))] == [4]
    assert [m.seq for m in h.feed(request(2))] == [2]  # asked again: it was lost, send it again
    h.advance(0.3)  # long after: a request for a pushed item means the push was lost
    assert [m.seq for m in h.feed(request(3))] == [3, 5]
    h.feed(request(4))
    h.feed(request(5))
    h.feed(ack(0))
    assert h.op.ok and h.progress[-1] == (6, 6)


def test_pipelined_upload_completes_even_without_seeing_every_request():
    h = Harness(Upload, items=items(3), config=TransferConfig(upload_window=3))
    h.feed(request(0))  # pushes 1 and 2; their requests get lost, the vehicle completes anyway
    h.feed(ack(0))
    assert h.op.ok


def test_pipelined_loss_is_repaired_on_the_first_invalid_sequence():
    h = Harness(Upload, items=items(6), config=TransferConfig(upload_window=4))
    h.feed(request(0))  # 0..3 go out; say 1 is lost
    h.now += 0.1
    assert [m.seq for m in h.feed(request(1))] == [4]  # 1 was pushed moments ago
    h.now += 0.2
    # 2 arrived without 1 and was thrown away: send 1 and the window behind it again now
    assert [m.seq for m in h.feed(ack(13))] == [1, 2, 3, 4]
    assert h.feed(ack(13)) == []  # 3 arrived too: the same loss, already repaired


def test_a_slow_first_round_trip_does_not_make_re_sends_rarer_than_the_vehicles_own_requests():
    """The COUNT's round trip sets the re-send interval, but a radio queue made it 2.4 s and at 30 %
    loss ArduPilot's 8 s upload timeout ran out between our re-sends: capped at its 1 s interval."""
    h = Harness(Upload, items=items(20), config=PUSH)
    h.advance(1.2)  # the first request takes 1.2 s (COUNT went once: its round trip is measured)
    h.feed(request(0))
    quiet = 0.0
    while not h.advance(0.05):
        quiet += 0.05
    assert quiet == pytest.approx(0.95, abs=0.06)  # re-sent after 1 s of silence, not 2.4 s


def test_a_vehicle_that_stopped_receiving_mid_upload_is_given_up_at_once_not_after_every_retry():
    many = TransferConfig(push_ahead=8, retries=40)
    h = Harness(Upload, items=items(20), config=many)
    for seq in range(6):
        h.feed(request(seq))
    h.feed(ack(1))  # ERROR: may be stale, so not fatal by itself ...
    h.advance(0.9)
    assert not h.op.finished
    h.feed(request(6))  # ... and it was: the vehicle still asks
    h.feed(ack(1))  # this time its upload timed out; it asks for nothing more
    stopped = h.now
    run_out(h, step=0.25, limit=400)
    assert h.op.error is not None and h.op.error.kind == "timeout"
    assert "stopped receiving the upload" in str(h.op.error) and "after 6 of 20 items" in str(h.op.error)
    assert h.now - stopped < 3.5  # two of its 1 s re-request intervals and one re-send, not 40 retries
