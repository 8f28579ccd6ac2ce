"""What the vehicle says while an upload or a command waits for its own replies is kept for the
flight, with the time it was read: planned from a fix as old as the upload, a re-plan starts behind
the vehicle."""

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.link_vehicle import LinkVehicle


class Clock:
    def __init__(self) -> None:
        self.t = 10.0

    def __call__(self) -> float:
        return self.t


class ScriptedLink:
    """Hands out queued messages, showing each to the observer as gcs.link.Link does."""

    def __init__(self, clock: Clock, messages: list) -> None:
        self.clock, self.messages, self.observer = clock, list(messages), None

    def recv(self, timeout: float):
        self.clock.t += 0.01
        if not self.messages:
            return None
        msg = self.messages.pop(0)
        if self.observer is not None:
            self.observer(msg)
        return msg


class ReadingBackend:
    """A set-current that reads three messages from the link before its ack."""

    def __init__(self, link: ScriptedLink) -> None:
        self.link = link

    def set_current(self, seq: int) -> None:
        for _ in range(3):
            self.link.recv(0.1)


def position(t_ms: int):
    return mav.MAVLink_global_position_int_message(t_ms, 600000000, 100000000, 0, 0, 0, 0, 0, 0)


def heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0, 3)


def vehicle(tmp_path, messages):
    clock = Clock()
    link = ScriptedLink(clock, messages)
    return LinkVehicle(link, name="uav1", state_dir=tmp_path, backend=ReadingBackend(link)), link, clock


def test_fixes_read_during_a_command_are_handed_out_after_it_with_their_time(tmp_path):
    port, link, clock = vehicle(tmp_path, [position(1000), heartbeat(), position(1250), position(1500)])
    port.set_current(5)
    assert link.observer is None  # only while the command runs
    clock.t = 20.0
    first = port.recv(0.0)
    assert first.get_type() == "GLOBAL_POSITION_INT" and first.time_boot_ms == 1000
    assert port.received_at == 10.01  # read off the link then, not now
    # The heartbeat (its mode is sent again every second, and would undo a mode change) is not kept.
    assert port.recv(0.0).time_boot_ms == 1250
    # Then the link again: the last position was not read during the command, and is fresh.
    assert port.recv(0.0).time_boot_ms == 1500 and port.received_at is None


def test_a_command_that_passes_messages_on_drops_the_kept_ones(tmp_path):
    port, link, _ = vehicle(tmp_path, [position(1000), position(1250), position(1500)])
    port.set_current(5)
    passed = []
    link.messages = [heartbeat()]

    def fake_set_mode(lnk, mode, on_message=None):
        on_message(lnk.recv(0.1))

    import gcs.flight.link_vehicle as lv
    real, lv.mav_command.set_mode = lv.mav_command.set_mode, fake_set_mode
    try:
        port.set_mode("AUTO", on_message=passed.append)
    finally:
        lv.mav_command.set_mode = real
    assert [m.get_type() for m in passed] == ["HEARTBEAT"]
    assert port.recv(0.0) is None
