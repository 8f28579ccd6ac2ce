"""The mission protocol state machine with a fake clock: ArduPlane's and PX4's observable behaviour."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.autopilot import home_item
from sitl.mission_server import MissionServer
from tests.sitl.helpers import GCS, HOME, LAT, OTHER_GCS, FakeClock, ack_of, item_int, types


def server(
    autopilot: str = "ardupilot",
    write_mode: str = "in-place",
    clock: FakeClock | None = None,
    no_space: float = 0.0,
) -> tuple[MissionServer, FakeClock]:
    clock = clock or FakeClock()
    return MissionServer(
        autopilot=autopilot,
        write_mode=write_mode,
        home=lambda: home_item(HOME),
        clock=clock,
        boot_no_space_s=no_space,
    ), clock


def count(n: int, mission_type: int = 0) -> mav.MAVLink_mission_count_message:
    return mav.MAVLink_mission_count_message(1, 1, n, mission_type)


def upload(srv: MissionServer, items: list, peer=GCS) -> list:
    """Answer every request the server makes; returns everything it sent."""
    sent = srv.handle(count(len(items), items[0].mission_type if items else 0), peer)
    log = list(sent)
    while sent and sent[-1].msg.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
        sent = srv.handle(items[sent[-1].msg.seq], peer)
        log += sent
    return log


def mission(n: int, z: float = 50.0) -> list:
    return [item_int(i, x=LAT + 1000 * i, z=z) for i in range(n)]


def test_ardupilot_requests_with_legacy_mission_request_and_accepts_item_int():
    srv, _ = server()
    sent = srv.handle(count(3), GCS)
    assert types(sent) == ["MISSION_REQUEST"]
    assert (sent[0].msg.seq, sent[0].msg.target_system, sent[0].msg.target_component) == (0, 255, 190)
    log = upload(srv, mission(3))
    assert ack_of(log) == mav.MAV_MISSION_ACCEPTED
    assert "STATUSTEXT" in types(log)


def test_seq0_reads_back_as_home_and_frame6_as_frame3_and_radii_as_whole_metres():
    srv, _ = server()
    items = mission(3)
    items[1] = item_int(1, x=LAT + 1000, params=(7.0, 12.7, 3.2, 45.0), z=50.123)
    upload(srv, items)
    stored = srv.items()
    assert (
        stored[0].x == round(HOME[0] * 1e7) and stored[0].frame == 0 and stored[0].z == pytest.approx(12.34)
    )
    assert stored[1].frame == 3
    assert (stored[1].param1, stored[1].param2, stored[1].param3, stored[1].param4) == (0.0, 12.0, 3.0, 0.0)
    assert stored[1].z == pytest.approx(50.12, abs=1e-4)


@pytest.mark.parametrize(
    ("msg", "code"),
    [
        (item_int(1, frame=mav.MAV_FRAME_LOCAL_NED), mav.MAV_MISSION_UNSUPPORTED_FRAME),
        (item_int(1, command=31337), mav.MAV_MISSION_UNSUPPORTED),
        (item_int(1, x=950000000), mav.MAV_MISSION_INVALID_PARAM5_X),
        (item_int(1, y=1810000000), mav.MAV_MISSION_INVALID_PARAM6_Y),
    ],
)
def test_bad_items_end_the_upload_with_the_matching_result(msg, code):
    srv, _ = server()
    srv.handle(count(2), GCS)
    srv.handle(item_int(0), GCS)
    assert ack_of(srv.handle(msg, GCS)) == code
    assert not srv.receiving()


def test_mission_count_during_boot_window_gets_no_space_then_works():
    srv, clock = server(no_space=1.0)
    assert ack_of(srv.handle(count(2), GCS)) == mav.MAV_MISSION_NO_SPACE
    clock.advance(1.01)
    assert types(srv.handle(count(2), GCS)) == ["MISSION_REQUEST"]
    srv.reboot()
    assert ack_of(srv.handle(count(2), GCS)) == mav.MAV_MISSION_NO_SPACE


def test_second_gcs_is_denied_while_an_upload_runs_and_first_can_restart():
    srv, _ = server()
    srv.handle(count(3), GCS)
    assert ack_of(srv.handle(count(3), OTHER_GCS)) == mav.MAV_MISSION_DENIED
    assert ack_of(srv.handle(item_int(0), OTHER_GCS)) == mav.MAV_MISSION_DENIED
    assert (
        ack_of(srv.handle(mav.MAVLink_mission_request_list_message(1, 1, 0), OTHER_GCS))
        == mav.MAV_MISSION_DENIED
    )
    assert types(srv.handle(count(2), GCS)) == ["MISSION_REQUEST"]  # the same GCS may start over


def test_out_of_sequence_item_gets_invalid_sequence_but_transfer_continues():
    srv, _ = server()
    srv.handle(count(3), GCS)
    srv.handle(item_int(0), GCS)
    assert ack_of(srv.handle(item_int(0), GCS)) == mav.MAV_MISSION_INVALID_SEQUENCE  # a duplicate
    assert srv.receiving()
    assert srv.handle(item_int(1), GCS)[-1].msg.seq == 2


def test_item_without_upload_gets_error():
    srv, _ = server()
    assert ack_of(srv.handle(item_int(0), GCS)) == mav.MAV_MISSION_ERROR


def test_stalled_upload_is_rerequested_each_second_then_cancelled_after_8s():
    srv, clock = server()
    srv.handle(count(3), GCS)
    srv.handle(item_int(0), GCS)
    assert srv.tick() == []
    clock.advance(1.05)
    again = srv.tick()
    assert types(again) == ["MISSION_REQUEST"] and again[0].msg.seq == 1
    assert srv.next_deadline() == pytest.approx(clock.t + 1.0)
    for _ in range(7):
        clock.advance(1.05)
        last = srv.tick()
    assert ack_of(last) == mav.MAV_MISSION_OPERATION_CANCELLED
    assert not srv.receiving()


def test_in_place_broken_upload_leaves_mixed_mission_atomic_keeps_old():
    for mode, expect_new_at_1 in (("in-place", True), ("atomic", False)):
        srv, clock = server(write_mode=mode)
        upload(srv, mission(4, z=100.0))
        srv.handle(count(4), GCS)
        srv.handle(item_int(0, z=200.0), GCS)
        srv.handle(item_int(1, x=LAT + 1000, z=200.0), GCS)
        clock.advance(9.0)
        srv.tick()
        stored = srv.items()
        assert len(stored) == 4
        assert (stored[1].z == 200.0) is expect_new_at_1
        assert stored[2].z == 100.0


def test_in_place_count_truncates_longer_old_mission():
    srv, _ = server()
    upload(srv, mission(6))
    srv.handle(count(3), GCS)
    assert srv.count() == 3


def test_download_answers_item_int_to_request_int_and_item_to_legacy_request():
    srv, _ = server()
    upload(srv, mission(3))
    sent = srv.handle(mav.MAVLink_mission_request_list_message(1, 1, 0), GCS)
    assert types(sent) == ["MISSION_COUNT"] and sent[0].msg.count == 3
    as_int = srv.handle(mav.MAVLink_mission_request_int_message(1, 1, 2, 0), GCS)[0].msg
    legacy = srv.handle(mav.MAVLink_mission_request_message(1, 1, 2, 0), GCS)[0].msg
    assert as_int.get_type() == "MISSION_ITEM_INT" and as_int.x == LAT + 2000
    assert legacy.get_type() == "MISSION_ITEM" and legacy.x == pytest.approx((LAT + 2000) / 1e7)
    beyond = srv.handle(mav.MAVLink_mission_request_int_message(1, 1, 9, 0), GCS)
    assert types(beyond) == ["MISSION_COUNT", "MISSION_ACK"] and ack_of(beyond) == mav.MAV_MISSION_ERROR


def test_legacy_mission_item_upload_is_scaled_like_ardupilot():
    srv, _ = server()
    srv.handle(count(2), GCS)
    srv.handle(item_int(0), GCS)
    legacy = mav.MAVLink_mission_item_message(1, 1, 1, 3, 16, 0, 1, 0, 0, 0, 0, 67.2801, 14.4002, 80.0, 0)
    assert ack_of(srv.handle(legacy, GCS)) == mav.MAV_MISSION_ACCEPTED
    # ArduPilot multiplies in float32, whose step near 6.7e8 is 64: the latitude moves by up to ~1 cm.
    assert srv.items()[1].x == 672801024


def test_clear_all_empties_and_home_is_still_readable():
    srv, _ = server()
    upload(srv, mission(3))
    assert ack_of(srv.handle(mav.MAVLink_mission_clear_all_message(1, 1, 0), GCS)) == mav.MAV_MISSION_ACCEPTED
    assert srv.count() == 0
    assert (
        srv.handle(mav.MAVLink_mission_request_int_message(1, 1, 0, 0), GCS)[0].msg.get_type()
        == "MISSION_ITEM_INT"
    )


def test_fence_and_rally_have_their_own_stores_and_rules():
    srv, _ = server()
    fence = [
        item_int(i, command=5001, frame=0, params=(4, 0, 0, 0), z=0.0, mission_type=1, x=LAT + i * 100)
        for i in range(4)
    ]
    assert ack_of(upload(srv, fence)) == mav.MAV_MISSION_ACCEPTED
    rally = [item_int(0, command=5100, frame=6, z=80.7, mission_type=2)]
    assert ack_of(upload(srv, rally)) == mav.MAV_MISSION_ACCEPTED
    assert (
        srv.count(1) == 4 and srv.count(2) == 1 and srv.items(2)[0].z == 80.0 and srv.items(2)[0].frame == 3
    )
    assert srv.count(0) == 1  # the mission still holds only home
    bad_rally = [item_int(0, command=5100, frame=0, mission_type=2)]
    assert ack_of(upload(srv, bad_rally)) == mav.MAV_MISSION_UNSUPPORTED_FRAME


def test_px4_requests_int_keeps_seq0_and_frames():
    srv, _ = server(autopilot="px4", write_mode="atomic")
    sent = srv.handle(count(2), GCS)
    assert types(sent) == ["MISSION_REQUEST_INT"]
    items = [item_int(0, x=LAT + 5, z=30.0, params=(2.5, 0, 0, 0)), item_int(1, x=LAT + 1000)]
    assert ack_of(upload(srv, items)) == mav.MAV_MISSION_ACCEPTED
    stored = srv.items()
    assert stored[0].x == LAT + 5 and stored[0].frame == 6 and stored[0].param1 == 2.5
    assert srv.timing.request_resend_s == 0.25


def test_partial_write_replaces_a_range_in_place():
    srv, _ = server()
    upload(srv, mission(5, z=100.0))
    sent = srv.handle(mav.MAVLink_mission_write_partial_list_message(1, 1, 2, 3, 0), GCS)
    assert types(sent) == ["MISSION_REQUEST"] and sent[0].msg.seq == 2
    srv.handle(item_int(2, x=LAT + 2000, z=222.0), GCS)
    assert ack_of(srv.handle(item_int(3, x=LAT + 3000, z=333.0), GCS)) == mav.MAV_MISSION_ACCEPTED
    assert [i.z for i in srv.items()[1:]] == [100.0, 222.0, 333.0, 100.0]
    bad = mav.MAVLink_mission_write_partial_list_message(1, 1, 3, 9, 0)
    assert ack_of(srv.handle(bad, GCS)) == mav.MAV_MISSION_ERROR


def test_empty_count_ends_an_upload_in_progress():
    """MissionItemProtocol frees the upload before truncating, so a download works right after."""
    srv, _ = server()
    srv.handle(count(3), GCS)
    srv.handle(item_int(0), GCS)
    assert ack_of(srv.handle(count(0), GCS)) == mav.MAV_MISSION_ACCEPTED
    assert not srv.receiving() and srv.tick() == []
    assert types(srv.handle(mav.MAVLink_mission_request_list_message(1, 1, 0), GCS)) == ["MISSION_COUNT"]


def px4_receiving(n: int = 3, received: int = 1) -> tuple[MissionServer, FakeClock]:
    srv, clock = server(autopilot="px4", write_mode="atomic")
    srv.handle(count(n), GCS)
    for seq in range(received):
        srv.handle(item_int(seq), GCS)
    return srv, clock


def test_px4_ignores_an_out_of_sequence_item_but_it_keeps_the_upload_alive():
    srv, clock = px4_receiving()
    clock.advance(4.0)
    assert srv.handle(item_int(0), GCS) == []  # a duplicate: no answer at all
    clock.advance(4.0)  # 8 s after the last good item, 4 s after the duplicate
    assert types(srv.tick()) == ["MISSION_REQUEST_INT"] and srv.receiving()
    clock.advance(5.1)
    assert types(srv.tick()) == ["STATUSTEXT"] and not srv.receiving()  # given up, no ACK


def test_px4_second_count_re_requests_item_0_then_is_refused_once_items_arrived():
    srv, _ = px4_receiving(received=0)
    again = srv.handle(count(3), GCS)
    assert types(again) == ["MISSION_REQUEST_INT"] and again[0].msg.seq == 0
    srv.handle(item_int(0), GCS)
    assert ack_of(srv.handle(count(3), GCS)) == mav.MAV_MISSION_ERROR
    assert srv.receiving()  # still waiting for item 1
    assert ack_of(srv.handle(count(3), OTHER_GCS)) == mav.MAV_MISSION_ERROR


def test_px4_gcs_cancel_ends_the_upload_and_a_new_count_starts_afresh():
    srv, _ = px4_receiving()
    cancel = mav.MAVLink_mission_ack_message(1, 1, mav.MAV_MISSION_OPERATION_CANCELLED, 0)
    assert srv.handle(cancel, OTHER_GCS) == [] and srv.receiving()  # only the uploading GCS can
    assert srv.handle(cancel, GCS) == [] and not srv.receiving()
    assert srv.count() == 0  # atomic: nothing of the broken upload was kept
    assert types(srv.handle(count(2), GCS)) == ["MISSION_REQUEST_INT"]


def test_px4_re_acks_a_repeated_last_item_after_completing():
    srv, _ = px4_receiving(n=2, received=2)
    assert not srv.receiving()
    assert ack_of(srv.handle(item_int(1), GCS)) == mav.MAV_MISSION_ACCEPTED  # our ACK was lost
    assert ack_of(srv.handle(item_int(0), GCS)) == mav.MAV_MISSION_ERROR
    assert ack_of(srv.handle(item_int(1), OTHER_GCS)) == mav.MAV_MISSION_ERROR


def test_px4_ignores_downloads_and_clear_while_receiving_with_a_statustext_only():
    srv, _ = px4_receiving()
    for msg in (
        mav.MAVLink_mission_request_list_message(1, 1, 0),
        mav.MAVLink_mission_request_int_message(1, 1, 0, 0),
        mav.MAVLink_mission_clear_all_message(1, 1, 0),
    ):
        assert types(srv.handle(msg, GCS)) == ["STATUSTEXT"]
    assert srv.receiving()
