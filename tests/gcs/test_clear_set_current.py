import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.transfer.base import POSSIBLY_STALE
from gcs.transfer.clear import Clear
from gcs.transfer.results import RESULT_NAME
from gcs.transfer.set_current import SetCurrent
from tests.gcs.fakes import Harness, ack, run_out, types


def test_clear_acknowledged():
    h = Harness(Clear, mission_type=2)
    sent = h.take()
    assert types(sent) == ["MISSION_CLEAR_ALL"] and sent[0].mission_type == 2
    h.feed(ack(0, mission_type=0))  # someone else's mission ACK
    assert not h.op.finished
    h.feed(ack(0, mission_type=2))
    assert h.op.ok


@pytest.mark.parametrize("result", [r for r in RESULT_NAME if r != 0])
def test_clear_rejected(result):
    h = Harness(Clear)
    h.feed(ack(result))
    if result in POSSIBLY_STALE:
        run_out(h, 1.5)
        assert h.op.error.kind == "timeout"
    else:
        assert h.op.error.result == result
    assert RESULT_NAME[result] in str(h.op.error)


def test_clear_retries_then_times_out():
    h = Harness(Clear)
    h.take()
    for _ in range(5):
        assert types(h.advance(1.5)) == ["MISSION_CLEAR_ALL"]
    h.advance(1.5)
    assert h.op.error.kind == "timeout"


def command_ack(result: int, command: int = mavlink.MAV_CMD_DO_SET_MISSION_CURRENT):
    return mavlink.MAVLink_command_ack_message(command, result)


def test_set_current_accepted_after_a_resend_with_confirmation():
    h = Harness(SetCurrent, seq=4)
    first = h.take()[0]
    assert first.command == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT and first.param1 == 4
    again = h.advance(1.5)[0]
    assert again.confirmation == 1
    h.feed(command_ack(0, command=400))  # an ACK for arming: not ours
    assert not h.op.finished
    h.feed(command_ack(0))
    assert h.op.ok


def test_set_current_denied():
    h = Harness(SetCurrent, seq=99)
    h.feed(command_ack(2))
    assert "refused" in str(h.op.error) and "DENIED" in str(h.op.error)


def test_set_current_falls_back_to_the_message_when_the_command_is_unsupported():
    """PX4 answers DO_SET_MISSION_CURRENT with UNSUPPORTED and takes MISSION_SET_CURRENT instead."""
    h = Harness(SetCurrent, seq=3)
    h.take()
    sent = h.feed(command_ack(3))
    assert types(sent) == ["MISSION_SET_CURRENT"] and sent[0].seq == 3
    assert not h.op.finished
    assert types(h.advance(1.5)) == ["MISSION_SET_CURRENT"]  # no answer yet: sent again
    h.feed(mavlink.MAVLink_mission_current_message(seq=2))  # still the old item
    assert not h.op.finished
    h.feed(mavlink.MAVLink_mission_current_message(seq=3))
    assert h.op.ok


def test_set_current_by_message_times_out_when_the_item_never_becomes_current():
    h = Harness(SetCurrent, seq=3)
    h.feed(command_ack(3))
    run_out(h, 1.5)
    assert h.op.error.kind == "timeout"
