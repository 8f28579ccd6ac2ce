"""What the vehicle's own messages tell a live flight: progress, the end, modes, failsafes."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight import follow
from missions.items import MissionSet, RawItem
from tests.gcs.live_flight_fakes import (
    current,
    ending_in_a_landing,
    heartbeat,
    make,
    position,
)


def test_follow_stops_when_the_plans_last_item_is_reached():
    flight, vehicle, _, _ = make()
    vehicle.inbox = [position(0.0, 290.0), mav.MAVLink_mission_item_reached_message(seq=11)]
    assert follow(flight, timeout_s=5.0)
    assert flight.complete and flight.log.events[-1]["type"] == "complete"


def test_follow_gives_up_after_its_timeout():
    flight, _, _, clock = make()
    t0 = clock.t
    assert not follow(flight, timeout_s=2.0)
    assert clock.t - t0 == pytest.approx(2.0, abs=0.3)


def test_a_plan_ending_in_a_loiter_is_complete_once_the_vehicle_circles_there():
    flight, _, _, _ = make()
    last = flight.missions.mission[-1]
    flight.missions = MissionSet(mission=(*flight.missions.mission[:-1],
                                          RawItem(seq=last.seq, frame=6, command=17, param3=60.0,
                                                  x=last.x, y=last.y, z=100.0)))
    flight.handle(mav.MAVLink_mission_current_message(seq=11, total=12, mission_state=3, mission_mode=1))
    flight.handle(position(0.0, 150.0))
    assert not flight.complete  # on the last leg, far from the loiter
    flight.handle(position(60.0, 300.0))
    assert flight.complete and "loitering" in flight.log.events[-1]["why"]


def test_mode_changes_the_vehicle_reports_are_logged_once_each():
    flight, _, _, _ = make()
    plane, ardupilot = mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    auto = mav.MAVLink_heartbeat_message(plane, ardupilot, 1, 10, 4, 3)
    rtl = mav.MAVLink_heartbeat_message(plane, ardupilot, 1, 11, 4, 3)
    for msg in (auto, auto, rtl):
        flight.handle(msg)
    assert [(e["mode"], e["source"]) for e in flight.log.events if e["type"] == "mode"] == [
        ("AUTO", "vehicle"), ("RTL", "vehicle")]


def test_a_landing_ends_the_flight_when_the_vehicle_disarms_on_it():
    """ArduPlane never reports its landing item reached nor the mission complete: it lands, disarms
    and stays on the item (seen on ArduPlane 4.7 SITL)."""
    flight, *_ = make()
    land = ending_in_a_landing(flight)
    flight.handle(heartbeat(armed=False))  # on the ground before the flight
    flight.handle(heartbeat(armed=True))
    flight.handle(current(land))
    assert not flight.complete  # still descending
    flight.handle(heartbeat(armed=False))
    assert flight.complete and flight.armed is False


def test_a_disarm_anywhere_but_the_landing_is_not_the_end():
    flight, *_ = make()
    ending_in_a_landing(flight)
    flight.handle(heartbeat(armed=True))
    flight.handle(current(3))
    flight.handle(heartbeat(armed=False))
    assert not flight.complete


def test_a_ground_stations_heartbeat_says_nothing_about_the_vehicle():
    flight, *_ = make()
    land = ending_in_a_landing(flight)
    flight.handle(heartbeat(armed=True))
    flight.handle(current(land))
    flight.handle(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    assert not flight.complete and flight.armed is True


def test_a_position_at_0_0_before_the_ekf_has_an_origin_is_no_fix():
    flight, _vehicle, _planner, _clock = make()
    for lat, lon in ((0, 0), (-44, 2197)):  # ArduPlane's first reports, before GPS and origin
        flight.handle(mav.MAVLink_global_position_int_message(
            time_boot_ms=500, lat=lat, lon=lon, alt=0, relative_alt=0, vx=0, vy=0, vz=0, hdg=0))
    assert flight.pose is None and flight.track == [] and flight.vehicle_time_s is None
    flight.handle(position(0.0, 30.0, t_ms=1000))
    assert flight.pose is not None and abs(flight.pose.y - 30.0) < 1.0 and len(flight.track) == 1


def test_leaving_auto_on_its_own_before_the_end_stops_the_flight_with_the_reason():
    """PX4's geofence failsafe switched a take-off to LOITER (seen on PX4 SITL): waiting for the
    plan's end would wait for the whole timeout."""
    flight, *_ = make()
    told: list[str] = []
    flight.say = told.append
    flight.handle(heartbeat(armed=True, mode=10))  # AUTO
    flight.handle(current(2))
    flight.handle(mav.MAVLink_statustext_message(severity=4, text=b"Geofence breached"))
    flight.handle(heartbeat(armed=True, mode=11))  # RTL
    assert flight.stuck is not None and "left AUTO for RTL on its own at item 2" in flight.stuck
    assert "Geofence breached" in flight.stuck
    assert [e["type"] for e in flight.log.events].count("stuck") == 1
    # The operator is told, in the same sentence a hold that gives up says.
    assert any("left AUTO for RTL on its own" in t for t in told)


def test_leaving_auto_at_the_plans_last_item_or_for_our_own_hold_is_not_a_failsafe():
    flight, *_ = make()
    flight.handle(heartbeat(armed=True, mode=10))
    flight.handle(current(max(flight.index_map)))  # ArduPlane's closing RTL item comes next
    flight.handle(heartbeat(armed=True, mode=11))
    assert flight.stuck is None
    flight, *_ = make()
    flight.handle(heartbeat(armed=True, mode=10))
    flight.handle(current(1))
    flight.holding = object()  # a hold of ours, commanded: GUIDED is expected
    flight.handle(heartbeat(armed=True, mode=15))
    assert flight.stuck is None
