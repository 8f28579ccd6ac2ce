"""A real ArduPlane set up for a flight test: parameters set over PARAM_SET (the simulator's wind,
SIM_WIND_SPD / SIM_WIND_DIR) and a take-off in its own TAKEOFF mode, so that a plan is made for a
vehicle already flying. pymavlink alone, on a link of its own."""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

ARDUPLANE_TAKEOFF_MODE = 13


def set_params(url: str, values: dict[str, float]) -> None:
    """PARAM_SET each over a link of its own, until the vehicle echoes the value."""
    link = mavutil.mavlink_connection(url, source_system=247, source_component=190)
    try:
        if link.wait_heartbeat(timeout=20) is None:
            raise TimeoutError(f"no heartbeat on {url}")
        for name, value in values.items():
            for _ in range(10):
                link.mav.param_set_send(link.target_system, link.target_component, name.encode(), value,
                                        mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
                msg = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
                if msg is not None and msg.param_id == name and abs(msg.param_value - value) < 1e-3:
                    break
            else:
                raise TimeoutError(f"{name} was not set to {value:g}")
    finally:
        link.close()


def take_off_and_circle(url: str, *, altitude_m: float = 50.0, timeout_s: float = 120.0,
                        loiter_at: tuple[float, float] | None = None, near_m: float = 200.0) -> None:
    """Arm and TAKEOFF mode: ArduPlane climbs along its heading to TKOFF_ALT and then circles.
    `loiter_at` (lat, lon): then it is sent there in GUIDED (DO_REPOSITION) and this returns once
    it is within `near_m`, as an operator brings a launched plane back over the field."""
    set_params(url, {"TKOFF_ALT": altitude_m})
    link = mavutil.mavlink_connection(url, source_system=247, source_component=190)
    try:
        link.wait_heartbeat(timeout=20)
        end = time.monotonic() + timeout_s
        target = (link.target_system, link.target_component)
        while True:
            link.mav.command_long_send(*target, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=1.0)
            if ack is not None and ack.command == 400 and ack.result == 0:
                break
            if time.monotonic() > end:
                raise TimeoutError("the plane never armed")
            time.sleep(0.5)  # pre-arm checks settle in vehicle time, not ours to drive
        link.mav.command_long_send(*target, 176, 0, 1, ARDUPLANE_TAKEOFF_MODE, 0, 0, 0, 0, 0)
        while time.monotonic() < end:
            msg = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1.0)
            if msg is not None and msg.relative_alt / 1000.0 > altitude_m - 3.0:
                break
        else:
            raise TimeoutError(f"the plane did not reach {altitude_m:g} m in TAKEOFF mode")
        if loiter_at is None:
            return
        lat, lon = loiter_at
        link.mav.command_int_send(*target, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 192, 0, 0,
                                  -1, 1, 0, math.nan, int(lat * 1e7), int(lon * 1e7), altitude_m)
        while time.monotonic() < end:
            msg = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=1.0)
            if msg is None:
                continue
            north = (msg.lat / 1e7 - lat) * 111_320.0
            east = (msg.lon / 1e7 - lon) * 111_320.0 * math.cos(math.radians(lat))
            if math.hypot(north, east) < near_m:
                return
        raise TimeoutError(f"the plane did not come within {near_m:g} m of {lat:.5f}, {lon:.5f}")
    finally:
        link.close()
