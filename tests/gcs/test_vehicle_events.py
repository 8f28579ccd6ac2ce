"""A vehicle's messages as the typed events a live flight decides on."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.vehicle_events import (
    ContactMessage,
    Heading,
    Heartbeat,
    ItemReached,
    MissionCurrent,
    PositionFix,
    StatusText,
    WindEstimate,
    event_of,
)


def test_a_fix_is_in_degrees_metres_and_seconds():
    msg = mav.MAVLink_global_position_int_message(12_500, 634_186_000, 104_020_000, 0, 40_000, 1_250, -300,
                                                  0, 9_000)
    assert event_of(msg) == PositionFix(lat=63.4186, lon=10.402, vn=12.5, ve=-3.0, relative_alt_m=40.0,
                                        vehicle_time_s=12.5, heading_deg=90.0)


def test_headings_come_from_the_fix_the_attitude_and_the_hud():
    import math

    fix = mav.MAVLink_global_position_int_message(0, 634_186_000, 104_020_000, 0, 0, 0, 0, 0, 27_050)
    assert event_of(fix).heading_deg == pytest.approx(270.5)
    unknown = mav.MAVLink_global_position_int_message(0, 634_186_000, 104_020_000, 0, 0, 0, 0, 0, 65535)
    assert event_of(unknown).heading_deg is None
    yaw = event_of(mav.MAVLink_attitude_message(0, 0.0, 0.0, math.radians(-90.0), 0, 0, 0))
    assert yaw == Heading(degrees=pytest.approx(270.0), from_hud=False)
    hud = mav.MAVLink_vfr_hud_message(20.0, 21.0, 95, 50, 100.0, 1.0)
    assert event_of(hud) == Heading(degrees=95.0, from_hud=True)


def test_a_fix_from_before_the_ekf_had_an_origin_is_no_fix():
    # ArduPlane 4.7 SITL streams its dead-reckoned offset from 0, 0 until then
    msg = mav.MAVLink_global_position_int_message(1_000, 12, -40, 0, 0, 0, 0, 0, 65535)
    assert event_of(msg) is None


def test_heartbeats_give_the_mode_by_name_and_a_ground_stations_none():
    armed = mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    plane = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, armed,
                                          10, 4, 3)
    assert event_of(plane) == Heartbeat(mode="AUTO", armed=True)  # ArduPlane custom mode 10
    gcs = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    assert event_of(gcs) is None


def test_mission_progress_text_and_wind():
    assert event_of(mav.MAVLink_mission_current_message(4, 9, 3)) == MissionCurrent(seq=4, mission_state=3)
    assert event_of(mav.MAVLink_mission_item_reached_message(7)) == ItemReached(seq=7)
    text = mav.MAVLink_statustext_message(6, b"Reached waypoint #7\x00\x00")
    assert event_of(text) == StatusText(text="Reached waypoint #7", severity=6)
    wind = event_of(mav.MAVLink_wind_message(-90.0, 8.0, 0.0))  # ArduPilot sends -180..180
    assert isinstance(wind, WindEstimate)
    assert (wind.speed, wind.from_deg) == pytest.approx((8.0, 270.0))


def test_radar_messages_are_passed_whole_and_the_rest_dropped():
    adsb = mav.MAVLink_adsb_vehicle_message(1, 634_186_000, 104_020_000, 0, 50_000, 0, 0, 0, b"X", 0, 1, 0, 0)
    assert event_of(adsb) == ContactMessage(kind="ADSB_VEHICLE", msg=adsb)
    assert event_of(mav.MAVLink_system_time_message(0, 0)) is None
