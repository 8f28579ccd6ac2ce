"""Arm and mode commands against a scripted vehicle on a fake link with a manual clock."""

from dataclasses import dataclass

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.mav_command import CommandError, arm, command_int, mode_params, set_mode


@dataclass
class Target:
    sysid: int = 1
    compid: int = 1
    autopilot: str = "ardupilot"
    mav_type: int = mav.MAV_TYPE_FIXED_WING


class FakeLink:
    """Answers each COMMAND_LONG through `respond(msg, attempt)` -> list of replies."""

    def __init__(self, respond):
        self.vehicle = Target()
        self.t = 0.0
        self.sent: list = []
        self.inbox: list = []
        self.respond = respond

    def clock(self) -> float:
        return self.t

    def send(self, msg) -> None:
        self.sent.append(msg)
        self.inbox += self.respond(msg, len(self.sent))

    def recv(self, timeout_s: float):
        if self.inbox:
            return self.inbox.pop(0)
        self.t += timeout_s
        return None


def ack(msg, result):
    return mav.MAVLink_command_ack_message(command=msg.command, result=result)


def test_arm_accepted_first_time():
    link = FakeLink(lambda m, n: [ack(m, mav.MAV_RESULT_ACCEPTED)])
    arm(link)
    assert [(m.command, m.param1, m.target_system) for m in link.sent] == [
        (mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 1)]


def test_lost_acks_are_retried_with_rising_confirmation_and_other_messages_pass_through():
    seen = []
    heartbeat = mav.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3)
    link = FakeLink(lambda m, n: [heartbeat] if n < 3 else [ack(m, mav.MAV_RESULT_ACCEPTED)])
    set_mode(link, "auto", on_message=seen.append)
    assert [m.confirmation for m in link.sent] == [0, 1, 2]
    assert link.sent[0].param2 == 10.0  # ArduPlane AUTO
    assert len(seen) == 2 and link.t == pytest.approx(2.0)


def test_refusal_names_the_command_and_the_autopilots_reason():
    text = mav.MAVLink_statustext_message(severity=3, text=b"PreArm: Throttle not down")
    link = FakeLink(lambda m, n: [text, ack(m, mav.MAV_RESULT_DENIED)])
    why = r"refused to arm \(MAV_RESULT_DENIED\): PreArm: Throttle not down"
    with pytest.raises(CommandError, match=why):
        arm(link)
    assert len(link.sent) == 1  # a refusal is an answer; it is not retried


def test_silence_gives_up_after_the_retries():
    link = FakeLink(lambda m, n: [])
    why = "did not acknowledge the command to arm within 1.0 s \\(9 tries\\)"
    with pytest.raises(CommandError, match=why):
        arm(link)
    assert link.t == pytest.approx(9.0)  # 9 tries of 1 s


def test_mode_params_for_both_autopilots_and_unknown_modes():
    assert mode_params("ardupilot", mav.MAV_TYPE_FIXED_WING, "RTL") == (1, 11, 0)
    assert mode_params("px4", mav.MAV_TYPE_FIXED_WING, "AUTO") == (1, 4, 4)
    with pytest.raises(CommandError, match="no mode 'HOVERBOARD'"):
        mode_params("ardupilot", mav.MAV_TYPE_FIXED_WING, "HOVERBOARD")


def test_arm_waits_out_pre_arm_checks_then_arms():
    """A vehicle that just booted refuses until its checks pass; within wait_s that is retried."""
    text = mav.MAVLink_statustext_message(severity=3, text=b"PreArm: GPS 1: Bad fix")
    link = FakeLink(lambda m, n: [text, ack(m, mav.MAV_RESULT_FAILED)] if n < 4
                    else [ack(m, mav.MAV_RESULT_ACCEPTED)])
    refusals: list[str] = []
    arm(link, wait_s=30.0, retry_s=2.0, on_retry=refusals.append)
    assert len(link.sent) == 4 and link.t == pytest.approx(6.0)  # three refusals, 2 s apart
    assert refusals[0] == "The vehicle refused to arm (MAV_RESULT_FAILED): PreArm: GPS 1: Bad fix."


def test_arm_wait_ends_with_the_last_reason():
    text = mav.MAVLink_statustext_message(severity=3, text=b"PreArm: Throttle not down")
    link = FakeLink(lambda m, n: [text, ack(m, mav.MAV_RESULT_DENIED)])
    why = (r"refused to arm \(MAV_RESULT_DENIED\): PreArm: Throttle not down, still after waiting 10 s "
           "for the vehicle to become ready")
    with pytest.raises(CommandError, match=why):
        arm(link, wait_s=10.0, retry_s=2.0)
    assert len(link.sent) == 6 and link.t == pytest.approx(10.0)  # at 0, 2, ... 10 s


def test_arm_never_retries_an_unsupported_command():
    link = FakeLink(lambda m, n: [ack(m, mav.MAV_RESULT_UNSUPPORTED)])
    with pytest.raises(CommandError, match="MAV_RESULT_UNSUPPORTED"):
        arm(link, wait_s=30.0)
    assert len(link.sent) == 1


def test_command_int_carries_the_position_and_is_resent_unchanged_on_silence():
    link = FakeLink(lambda m, n: [] if n < 2 else [ack(m, mav.MAV_RESULT_ACCEPTED)])
    command_int(link, mav.MAV_CMD_DO_REPOSITION, (-1.0, 1.0, 60.0, 0.0), 634186000, 104020000, 50.0,
                what="hold at a point")
    first, again = link.sent
    assert (first.x, first.y, first.z, first.param3) == (634186000, 104020000, 50.0, 60.0)
    assert first.get_type() == again.get_type() == "COMMAND_INT" and again.x == first.x
    refused = FakeLink(lambda m, n: [ack(m, mav.MAV_RESULT_DENIED)])
    with pytest.raises(CommandError, match=r"refused to hold at a point \(MAV_RESULT_DENIED\)"):
        command_int(refused, mav.MAV_CMD_DO_REPOSITION, (-1.0, 1.0, 60.0, 0.0), 1, 2, 3.0,
                    what="hold at a point")
