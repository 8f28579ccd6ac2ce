import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.contacts import (
    Contact,
    ContactError,
    ContactTracker,
    Policy,
    VehiclePose,
    conflicts,
    decode_adsb_vehicle,
    decode_json_line,
    decode_obstacle_distance_3d,
    square,
)


def obstacle_msg(frame: int, x: float, y: float, oid: int = 7, half: float = 0.0):
    return mav.MAVLink_obstacle_distance_3d_message(
        time_boot_ms=1000, sensor_type=mav.MAV_DISTANCE_SENSOR_RADAR, frame=frame, obstacle_id=oid,
        x=x, y=y, z=0.0, min_distance=half, max_distance=130.0,
    )


def fake_to_local(lat: float, lon: float) -> tuple[float, float]:
    return ((lat - 60.0) * 1000.0, (lon - 10.0) * 500.0)


def test_local_ned_contact_is_taken_as_is():
    c = decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_LOCAL_NED, 10.0, 200.0), 5.0, None)
    assert (c.id, c.x, c.y, c.t, c.source, c.half_size) == ("radar:7", 10.0, 200.0, 5.0, "radar", None)


def test_min_distance_carries_the_obstacles_half_size():
    c = decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_LOCAL_NED, 0.0, 0.0, half=50.0), 0.0, None)
    assert c.half_size == 50.0


def test_offset_and_body_frames_are_relative_to_the_vehicle():
    pose = VehiclePose(x=100.0, y=50.0, heading_rad=math.pi / 2)  # flying east
    off = decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_LOCAL_OFFSET_NED, 10.0, 0.0), 0, pose)
    assert (off.x, off.y) == pytest.approx((110.0, 50.0))
    # 30 m ahead and 10 m right while heading east: 30 m east and 10 m south.
    body = decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_BODY_FRD, 30.0, 10.0), 0, pose)
    assert (body.x, body.y) == pytest.approx((90.0, 80.0))


def test_relative_frame_without_a_pose_and_unknown_frame_are_clear_errors():
    with pytest.raises(ContactError, match="no vehicle position"):
        decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_BODY_FRD, 1.0, 1.0), 0, None)
    with pytest.raises(ContactError, match="frame 0 is not supported"):
        decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_GLOBAL, 1.0, 1.0), 0, None)
    with pytest.raises(ContactError, match="non-finite"):
        decode_obstacle_distance_3d(obstacle_msg(mav.MAV_FRAME_LOCAL_NED, float("nan"), 1.0), 0, None)


def test_adsb_traffic_becomes_a_moving_contact():
    msg = mav.MAVLink_adsb_vehicle_message(
        ICAO_address=0x4840D6, lat=int(60.1e7), lon=int(10.2e7), altitude_type=0, altitude=100000,
        heading=9000, hor_velocity=2000, ver_velocity=0, callsign=b"TEST1234", emitter_type=1,
        tslc=1, flags=0, squawk=0,
    )
    c = decode_adsb_vehicle(msg, 2.0, fake_to_local)
    assert c.id == "adsb:4840D6"
    assert (c.x, c.y) == pytest.approx((100.0, 100.0))
    assert (c.vx, c.vy) == pytest.approx((0.0, 20.0), abs=1e-9)


def test_json_lines_in_local_or_geographic_form():
    a = decode_json_line(b'{"id": "r1", "x": 1.5, "y": -2, "half_size": 30}', 1.0, fake_to_local)
    assert (a.id, a.x, a.y, a.half_size) == ("ext:r1", 1.5, -2.0, 30.0)
    b = decode_json_line('{"id": 4, "lat": 60.01, "lon": 10.02}', 1.0, fake_to_local)
    assert (b.id, b.x, b.y) == ("ext:4", pytest.approx(10.0), pytest.approx(10.0))


@pytest.mark.parametrize(
    "line, field",
    [
        (b"not json", "not JSON"),
        (b"[1, 2]", "JSON object"),
        (b'{"x": 1, "y": 2}', "'id'"),
        (b'{"id": 1, "x": "a", "y": 2}', "'x'"),
        (b'{"id": 1, "x": 1}', "'x' and 'y'"),
        (b'{"id": 1, "lat": 91, "lon": 0}', "'lat'/'lon'"),
        (b'{"id": 1, "x": 1, "y": 2, "half_size": -1}', "'half_size'"),
    ],
)
def test_bad_json_lines_name_the_field(line, field):
    with pytest.raises(ContactError, match=field):
        decode_json_line(line, 0.0, fake_to_local)


def c(cid: str, x: float, y: float, t: float) -> Contact:
    return Contact(id=cid, x=x, y=y, t=t, source="radar")


def test_remember_policy_reports_new_and_moved_only_and_never_forgets():
    tr = ContactTracker(policy=Policy.REMEMBER, move_threshold_m=20.0)
    assert tr.observe(c("a", 0, 200, 0.0)) == "new"
    assert tr.observe(c("a", 5, 203, 1.0)) is None  # radar noise within the threshold
    assert tr.active(100.0)[0].position == (0, 200)  # the first position is kept
    assert tr.observe(c("a", 30, 200, 2.0)) == "moved"
    assert tr.observe(c("b", 9, 9, 3.0)) == "new"
    assert {k.id for k in tr.active(1e6)} == {"a", "b"}
    assert [k.position for k in tr.active(1e6) if k.id == "a"] == [(30, 200)]


def test_fresh_policy_treats_every_sighting_as_new_and_forgets_unseen_contacts():
    tr = ContactTracker(policy=Policy.FRESH, forget_after_s=3.0)
    assert tr.observe(c("a", 0, 200, 0.0)) == "new"
    assert tr.observe(c("a", 0, 200, 1.0)) == "new"
    assert tr.observe(c("b", 50, 50, 2.0)) == "new"
    assert {k.id for k in tr.active(3.5)} == {"a", "b"}
    assert {k.id for k in tr.active(4.5)} == {"b"}
    assert tr.active(10.0) == []


def test_fresh_policy_forgets_on_the_clock_it_is_given_not_the_receive_time():
    # Sightings stamped with the vehicle's clock (`at`), received at wall times far away.
    tr = ContactTracker(policy=Policy.FRESH, forget_after_s=3.0)
    tr.observe(c("a", 0, 200, 5000.0), at=10.0)
    tr.observe(c("b", 50, 50, 5000.1), at=12.0)
    assert {k.id for k in tr.active(12.5)} == {"a", "b"}
    assert {k.id for k in tr.active(13.5)} == {"b"}


def test_conflict_with_the_remaining_path():
    region = square((0.0, 200.0), 50.0)
    assert conflicts(region, [(0, 0), (0, 300)])
    assert not conflicts(region, [(0, 0), (100, 100), (100, 300)])
    assert conflicts(region, [(0, 160)])  # the vehicle itself is inside
    assert not conflicts(region, [])
    # A segment crossing only a corner still conflicts (no sample lies inside).
    assert conflicts(region, [(60, 140), (40, 160)])
