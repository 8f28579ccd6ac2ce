"""Commands and telemetry of the autopilot, sans-IO (vehicle stepped directly, fake clock)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.autopilot import PX4_MODES, Autopilot, Identity, home_item
from sitl.mission_server import MissionServer
from sitl.vehicle import Vehicle
from tests.sitl.helpers import GCS, HOME, FakeClock, item_int


def autopilot(kind: str = "ardupilot") -> Autopilot:
    clock = FakeClock()
    holder: dict = {}
    missions = MissionServer(
        autopilot=kind,
        write_mode="in-place",
        home=lambda: home_item(HOME),
        clock=clock,
        boot_no_space_s=0.0,
        current_seq=lambda: holder["v"].state.current_seq,
        on_change=lambda mission_type: holder["v"].mission_changed(),
    )
    vehicle = Vehicle(
        home=HOME, mission=lambda: missions.stored(0), first_item=1 if kind == "ardupilot" else 0
    )
    holder["v"] = vehicle
    return Autopilot(Identity(autopilot=kind), vehicle, missions)


def long(cmd: int, *p: float) -> mav.MAVLink_command_long_message:
    params = list(p) + [0.0] * (7 - len(p))
    return mav.MAVLink_command_long_message(1, 1, cmd, 0, *params)


def result(ap: Autopilot, msg) -> int:
    return next(s.msg.result for s in ap.handle(msg, GCS) if s.msg.get_type() == "COMMAND_ACK")


def load_mission(ap: Autopilot, n: int = 4) -> None:
    ap.handle(mav.MAVLink_mission_count_message(1, 1, n, 0), GCS)
    for i in range(n):
        ap.handle(item_int(i, x=672800000 + 3000 * i), GCS)


def test_arm_mode_and_mission_current_commands():
    ap = autopilot()
    assert result(ap, long(mav.MAV_CMD_DO_SET_MODE, 1, 10)) == mav.MAV_RESULT_FAILED  # AUTO needs a mission
    load_mission(ap)
    assert result(ap, long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)) == mav.MAV_RESULT_ACCEPTED
    for name, number in (("GUIDED", 15), ("LOITER", 12), ("RTL", 11), ("MANUAL", 0), ("AUTO", 10)):
        assert result(ap, long(mav.MAV_CMD_DO_SET_MODE, 1, number)) == mav.MAV_RESULT_ACCEPTED
        assert ap.vehicle.state.mode == name
        assert ap.heartbeat().custom_mode == number
    assert result(ap, long(mav.MAV_CMD_DO_SET_MODE, 1, 99)) == mav.MAV_RESULT_FAILED
    assert result(ap, long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2)) == mav.MAV_RESULT_ACCEPTED
    assert ap.vehicle.state.current_seq == 2
    assert result(ap, long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 40)) == mav.MAV_RESULT_FAILED
    ap.vehicle.step(30.0)
    assert not ap.vehicle.state.on_ground
    assert result(ap, long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)) == mav.MAV_RESULT_FAILED  # in flight
    hb = ap.heartbeat()
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED and hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA


def test_legacy_set_mode_and_mission_set_current():
    ap = autopilot()
    load_mission(ap)
    acks = ap.handle(mav.MAVLink_set_mode_message(1, 1, 12), GCS)
    assert (
        acks[0].msg.command == mav.MAVLINK_MSG_ID_SET_MODE and acks[0].msg.result == mav.MAV_RESULT_ACCEPTED
    )
    assert ap.vehicle.state.mode == "LOITER"
    sent = ap.handle(mav.MAVLink_mission_set_current_message(1, 1, 3), GCS)
    assert sent[0].msg.get_type() == "MISSION_CURRENT" and sent[0].msg.seq == 3


def test_request_message_replies_after_the_ack_and_unknown_commands_are_unsupported():
    ap = autopilot()
    sent = ap.handle(long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION), GCS)
    assert [s.msg.get_type() for s in sent] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert result(ap, long(mav.MAV_CMD_REQUEST_MESSAGE, 99999)) == mav.MAV_RESULT_FAILED
    assert result(ap, long(mav.MAV_CMD_DO_DIGICAM_CONTROL)) == mav.MAV_RESULT_UNSUPPORTED
    other = mav.MAVLink_command_long_message(7, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert ap.handle(other, GCS) == []  # addressed to another vehicle


def test_command_int_reposition_sets_guided():
    ap = autopilot()
    msg = mav.MAVLink_command_int_message(
        1,
        1,
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mav.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        0,
        0,
        0,
        672810000,
        144000000,
        80.0,
    )
    assert result(ap, msg) == mav.MAV_RESULT_ACCEPTED and ap.vehicle.state.mode == "GUIDED"


def test_telemetry_rates_in_simulated_time_and_set_message_interval():
    ap = autopilot()
    names = lambda msgs: sorted(m.get_type() for m in msgs)  # noqa: E731
    first = ap.telemetry(0.0)
    assert {
        "HEARTBEAT",
        "SYS_STATUS",
        "GLOBAL_POSITION_INT",
        "ATTITUDE",
        "VFR_HUD",
        "MISSION_CURRENT",
    } <= set(names(first))
    assert names(ap.telemetry(0.1)) == []
    assert names(ap.telemetry(0.25)) == ["ATTITUDE", "GLOBAL_POSITION_INT"]
    assert result(ap, long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 100_000)) == 0
    ap.telemetry(0.3)
    assert "ATTITUDE" in names(ap.telemetry(0.4))


def test_mission_current_total_and_state_and_reached_events():
    ap = autopilot()
    cur = ap._mission_current()
    assert cur.total == 0xFFFF and cur.mission_state == mav.MISSION_STATE_NO_MISSION
    load_mission(ap, 4)
    cur = ap._mission_current()
    assert (cur.total, cur.mission_state) == (3, mav.MISSION_STATE_NOT_STARTED)  # home is not counted
    out = ap.events_to_messages([{"event": "item_reached", "seq": 2}])
    assert [m.get_type() for m in out][:2] == ["MISSION_ITEM_REACHED", "STATUSTEXT"] and out[0].seq == 2


def test_global_position_is_the_true_state():
    ap = autopilot()
    gpi = ap._global_position()
    assert (gpi.lat, gpi.lon, gpi.alt, gpi.relative_alt) == (672800000, 144000000, 12340, 0)


@pytest.mark.parametrize("mode", ["AUTO", "LOITER", "RTL"])
def test_px4_modes_and_heartbeat(mode):
    ap = autopilot("px4")
    load_mission(ap, 2)
    custom = PX4_MODES[mode]
    main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
    assert result(ap, long(mav.MAV_CMD_DO_SET_MODE, 1, main, sub)) == mav.MAV_RESULT_ACCEPTED
    hb = ap.heartbeat()
    assert hb.autopilot == mav.MAV_AUTOPILOT_PX4 and hb.custom_mode == custom


def test_forced_disarm_in_flight_is_accepted():
    ap = autopilot()
    load_mission(ap)
    result(ap, long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    result(ap, long(mav.MAV_CMD_DO_SET_MODE, 1, 10))
    ap.vehicle.step(30.0)
    assert not ap.vehicle.state.on_ground
    assert result(ap, long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)) == mav.MAV_RESULT_ACCEPTED
    assert ap.vehicle.state.armed is False
    assert {"event": "arm", "armed": False, "forced": True} in ap.vehicle.drain_events()
