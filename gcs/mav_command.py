"""COMMAND_LONG with COMMAND_ACK: arm, disarm and mode changes, with retries and timeouts.

The MAVLink command protocol: send, wait for the COMMAND_ACK of that command, re-send with an
incremented `confirmation` when none comes, give up after a few tries. A refusal is reported with
the autopilot's own reason when it sent one (ArduPilot explains a failed arm in a STATUSTEXT such
as "PreArm: ..." just before its DENIED/FAILED ack). I/O goes through a gcs.link.Link.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.errors import GcsError


class CommandError(GcsError):
    """The vehicle refused a command (`result`: its MAV_RESULT) or never acknowledged it (None)."""

    def __init__(self, message: str, result: int | None = None) -> None:
        super().__init__(message)
        self.result = result


class CommandLink(Protocol):
    vehicle: Any  # gcs.link.Vehicle: sysid, compid, autopilot, mav_type
    clock: Callable[[], float]

    def send(self, msg: Any) -> None: ...

    def recv(self, timeout_s: float) -> Any | None: ...


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry else f"result {result}"


def command_long(link: CommandLink, command: int, params: tuple[float, ...] = (), *, what: str,
                 timeout_s: float = 1.0, retries: int = 8,
                 on_message: Callable[[Any], None] | None = None) -> None:
    """Send one command and wait for its accepted ack; CommandError otherwise.

    Messages that are not our ack are passed to `on_message`, so a caller following telemetry
    loses nothing while it waits."""
    p = tuple(float(x) for x in params) + (0.0,) * (7 - len(params))

    def message(vehicle: Any, confirmation: int) -> Any:
        return mavlink.MAVLink_command_long_message(vehicle.sysid, vehicle.compid, command, confirmation, *p)

    _acknowledged(link, command, message, what=what, timeout_s=timeout_s, retries=retries,
                  on_message=on_message)


def command_int(link: CommandLink, command: int, params: tuple[float, float, float, float], x: int, y: int,
                z: float, *, what: str, frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                timeout_s: float = 1.0, retries: int = 8,
                on_message: Callable[[Any], None] | None = None) -> None:
    """COMMAND_INT (positions to 1e-7 deg) and its COMMAND_ACK, as `command_long`. COMMAND_INT
    has no `confirmation`: a re-send is the same message again."""

    def message(vehicle: Any, _confirmation: int) -> Any:
        return mavlink.MAVLink_command_int_message(vehicle.sysid, vehicle.compid, frame, command, 0, 0,
                                                   *params, x, y, z)

    _acknowledged(link, command, message, what=what, timeout_s=timeout_s, retries=retries,
                  on_message=on_message)


def _acknowledged(link: CommandLink, command: int, message: Callable[[Any, int], Any], *, what: str,
                  timeout_s: float, retries: int, on_message: Callable[[Any], None] | None) -> None:
    """Send message(vehicle, confirmation) until its COMMAND_ACK says ACCEPTED; CommandError otherwise."""
    if link.vehicle is None:
        raise CommandError(f"Cannot {what}: no vehicle has been found on the link yet.")
    reason = ""
    for confirmation in range(retries + 1):
        link.send(message(link.vehicle, confirmation))
        end = link.clock() + timeout_s
        while (left := end - link.clock()) > 0:
            msg = link.recv(left)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "COMMAND_ACK" and msg.command == command:
                if msg.result == mavlink.MAV_RESULT_ACCEPTED:
                    return
                if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
                    end = link.clock() + timeout_s  # progress refreshes the timeout
                    continue
                why = f": {reason}" if reason else ""
                raise CommandError(f"The vehicle refused to {what} ({result_name(msg.result)}){why}.",
                                   result=msg.result)
            if kind == "STATUSTEXT":
                reason = str(msg.text).strip("\x00 ")
            if on_message is not None:
                on_message(msg)
    raise CommandError(
        f"The vehicle did not acknowledge the command to {what} within {timeout_s:.1f} s "
        f"({retries + 1} tries)."
    )


# Refusals that mean "not yet": a real autopilot fails its pre-arm checks for tens of seconds after
# boot (GPS fix, EKF settling), and says why in a STATUSTEXT each time.
NOT_READY = (mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_FAILED)


def arm(link: CommandLink, *, force: bool = False, wait_s: float = 0.0, retry_s: float = 2.0,
        on_message: Callable[[Any], None] | None = None,
        on_retry: Callable[[str], None] | None = None, **kw: Any) -> None:
    """Arm; with wait_s > 0 a refusal is retried every retry_s until wait_s has passed, since a
    vehicle that just booted is refused until its pre-arm checks pass. `on_retry` gets each
    refusal as a sentence, for a status line."""
    # 21196 is the documented "force" magic of MAV_CMD_COMPONENT_ARM_DISARM param2.
    params = (1, 21196 if force else 0)
    give_up_at = link.clock() + wait_s
    while True:
        try:
            command_long(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, params, what="arm",
                         on_message=on_message, **kw)
            return
        except CommandError as exc:
            if exc.result not in NOT_READY or link.clock() + retry_s > give_up_at:
                if wait_s > 0 and exc.result in NOT_READY:
                    raise CommandError(f"{str(exc).rstrip('.')}, still after waiting {wait_s:.0f} s for the "
                                       "vehicle to become ready.", result=exc.result) from None
                raise
            if on_retry is not None:
                on_retry(str(exc))
        _pass_time(link, retry_s, on_message)


def _pass_time(link: CommandLink, seconds: float, on_message: Callable[[Any], None] | None) -> None:
    """Keep reading (and handing on) what the vehicle sends for `seconds`."""
    end = link.clock() + seconds
    while (left := end - link.clock()) > 0:
        msg = link.recv(left)
        if msg is not None and on_message is not None:
            on_message(msg)


def disarm(link: CommandLink, **kw: Any) -> None:
    command_long(link, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, 0), what="disarm", **kw)


def mode_params(autopilot: str, mav_type: int, mode: str) -> tuple[float, float, float]:
    """DO_SET_MODE params (base mode, custom mode, custom sub-mode) for a mode name."""
    name = mode.upper()
    if autopilot == "px4":
        px4 = {"AUTO": "MISSION", "GUIDED": "OFFBOARD"}.get(name, name)
        if px4 not in mavutil.px4_map:
            raise CommandError(f"PX4 has no mode {mode!r} (known: {', '.join(sorted(mavutil.px4_map))}).")
        _, main, sub = mavutil.px4_map[px4]
        return (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    mapping = mavutil.mode_mapping_byname(mav_type) or mavutil.mode_mapping_byname(
        mavlink.MAV_TYPE_FIXED_WING)
    if name not in mapping:
        raise CommandError(f"The autopilot has no mode {mode!r} (known: {', '.join(sorted(mapping))}).")
    return (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mapping[name], 0)


def custom_mode(autopilot: str, mav_type: int, mode: str) -> int:
    """HEARTBEAT.custom_mode of a mode name (PX4: main mode in bits 16-23, sub mode in 24-31)."""
    _base, main, sub = mode_params(autopilot, mav_type, mode)
    return (int(main) << 16 | int(sub) << 24) if autopilot == "px4" else int(main)


def confirm_mode(link: CommandLink, mode: str, *, within_s: float = 5.0,
                 on_message: Callable[[Any], None] | None = None) -> None:
    """Until the vehicle's heartbeat shows `mode`; CommandError with what it said otherwise.

    An ACCEPTED DO_SET_MODE is not yet the mode: PX4 accepts MISSION, then finds its mission
    check failed and stays where it was ("Switching to Mission is currently not available")."""
    vehicle = link.vehicle
    if vehicle is None:
        raise CommandError(f"Cannot confirm {mode}: no vehicle has been found on the link yet.")
    want = custom_mode(vehicle.autopilot, vehicle.mav_type, mode)
    said: list[str] = []
    last = None
    end = link.clock() + within_s
    while (left := end - link.clock()) > 0:
        msg = link.recv(left)
        if msg is None:
            continue
        mine = msg.get_srcSystem() == vehicle.sysid
        if mine and msg.get_type() == "STATUSTEXT":
            text = str(msg.text).strip("\x00 ")
            if text and text not in said:
                said.append(text)
        if on_message is not None:
            on_message(msg)
        if mine and msg.get_type() == "HEARTBEAT" and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            last = mavutil.mode_string_v10(msg)
            if msg.custom_mode == want:
                return
    where = f"stayed in {last}" if last else "sent no heartbeat"
    why = f"; it said: {' / '.join(said[-4:])}" if said else ""
    raise CommandError(f"The vehicle accepted the switch to {mode.upper()} but {where} for "
                       f"{within_s:.0f} s{why}.")


def set_mode(link: CommandLink, mode: str, **kw: Any) -> None:
    if link.vehicle is None:
        raise CommandError(f"Cannot switch to {mode}: no vehicle has been found on the link yet.")
    params = mode_params(link.vehicle.autopilot, link.vehicle.mav_type, mode)
    command_long(link, mavlink.MAV_CMD_DO_SET_MODE, params, what=f"switch to {mode.upper()}", **kw)
