"""Starting the mission of a vehicle already flying: on a loiter first, AUTO as it passes the start."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.join import at_start, hold_for_plan, wait_for_start
from gcs.flight.ports import FlightError
from planning.geodesy import LocalFrame

FRAME = LocalFrame(63.43, 10.39, 10.0)


def fix(n: float, e: float, vn: float = 0.0, ve: float = 0.0):
    lat, lon = FRAME.point_to_geodetic(n, e)
    return mav.MAVLink_global_position_int_message(0, round(lat * 1e7), round(lon * 1e7), 0, 60000,
                                                   round(vn * 100), round(ve * 100), 0, 0)


def circle(centre, radius, speed, step_deg, laps, clockwise=True):
    """Fixes round a circle (clockwise on the map: north, then east)."""
    out = []
    for k in range(int(360 * laps / step_deg)):
        a = math.radians(k * step_deg) * (1 if clockwise else -1)
        n, e = centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)
        s = 1 if clockwise else -1
        out.append(fix(n, e, -s * speed * math.sin(a), s * speed * math.cos(a)))
    return out


def test_at_start_needs_the_place_and_the_heading():
    start = (100.0, 0.0, 0.0, 20.0)  # heading east
    assert at_start((100.0, -2.0), (0.0, 20.0), start, lead_s=0.1)
    assert not at_start((100.0, -2.0), (0.0, -20.0), start, lead_s=0.1)  # going the other way round
    assert not at_start((100.0, -60.0), (0.0, 20.0), start, lead_s=0.1)
    assert at_start((100.0, -60.0), (0.0, 20.0), start, lead_s=3.0)  # there once the command is flown
    assert at_start((100.0, -40.0), (0.0, 20.0), start, lead_s=0.0, fix_spacing_m=80.0)  # sparse fixes


class Port:
    def __init__(self, messages):
        self.messages = list(messages)
        self.holds: list[tuple] = []
        self.t = 0.0

    def clock(self) -> float:
        return self.t

    def recv(self, timeout: float):
        self.t += 0.1
        return self.messages.pop(0) if self.messages else None

    def hold(self, hold, lat, lon, alt, radius):
        self.holds.append((hold.centre, radius))


def test_a_flying_vehicle_is_put_on_a_clear_loiter_and_counted_settled_only_once_it_flies_it():
    # crossing the ring on the way in is not settling: the fixes must go round it
    crossing = [fix(80.0 + k, 0.0, 20.0, 0.0) for k in range(0, 40, 10)]
    port = Port([*crossing, *circle((0.0, 80.0), 80.0, 20.0, 15.0, 0.5)])
    hold = hold_for_plan(port, (0.0, 0.0), (20.0, 0.0), [], radius=80.0, margin=20.0, altitude=60.0,
                         frame=FRAME, clock=port.clock, name="uav1")
    assert hold.kind == "loiter" and port.holds == [(hold.centre, 80.0)]
    assert hold.centre == pytest.approx((0.0, 80.0))  # tangent, to the right of its track
    left = len(port.messages)
    assert 0 < left < 12 - 90 // 15  # returned a quarter lap in, not before and not at the end
    never = Port([fix(500.0, 500.0)] * 5)
    with pytest.raises(FlightError, match="did not settle on its 80 m loiter"):
        hold_for_plan(never, (0.0, 0.0), (20.0, 0.0), [], radius=80.0, margin=20.0, altitude=60.0,
                      frame=FRAME, clock=never.clock, name="uav1", timeout_s=2.0)
    # walled in: a 120-m cell, with walls 60 m off on every side, has room for no 80-m loiter
    walls = [((60.0, -2000.0), (2000.0, -2000.0), (2000.0, 2000.0), (60.0, 2000.0)),
             ((-2000.0, -2000.0), (-60.0, -2000.0), (-60.0, 2000.0), (-2000.0, 2000.0)),
             ((-60.0, 60.0), (60.0, 60.0), (60.0, 2000.0), (-60.0, 2000.0)),
             ((-60.0, -2000.0), (60.0, -2000.0), (60.0, -60.0), (-60.0, -60.0))]
    with pytest.raises(FlightError, match="no loiter near it is clear"):
        hold_for_plan(Port([]), (0.0, 0.0), (20.0, 0.0), walls, radius=80.0, margin=20.0, altitude=60.0,
                      frame=FRAME, clock=lambda: 0.0, name="uav1")
    boxed = [((-300.0, -300.0), (-300.0, 300.0), (300.0, 300.0), (300.0, -300.0))]
    with pytest.raises(FlightError, match="flying inside obstacle 0 at"):
        hold_for_plan(Port([]), (0.0, 0.0), (20.0, 0.0), boxed, radius=80.0, margin=20.0, altitude=60.0,
                      frame=FRAME, clock=lambda: 0.0, name="uav1")


def test_auto_waits_until_the_vehicle_comes_round_to_the_start():
    centre = (0.0, 80.0)
    fixes = circle(centre, 80.0, 20.0, 10.0, 1.5)
    start = (0.0, 160.0, -20.0, 0.0)  # east of the centre, heading south: a quarter lap round
    seen: list = []
    state = {}

    def where():
        if "pos" not in state:
            return None
        return state["pos"], state["vel"], 1.0, 14.0

    def on_message(msg):
        seen.append(msg)
        state["pos"] = FRAME.point_to_local(msg.lat / 1e7, msg.lon / 1e7)
        state["vel"] = (msg.vx / 100.0, msg.vy / 100.0)

    port = Port(fixes)
    wait_for_start(port.recv, on_message, where, start, clock=port.clock, timeout_s=100.0, name="uav1")
    assert math.dist(state["pos"], start[:2]) <= 25.0 and 6 <= len(seen) <= 10
    # going the other way round it never matches the start's heading
    other = Port(circle(centre, 80.0, 20.0, 10.0, 1.5, clockwise=False))
    state.clear()
    with pytest.raises(FlightError, match=r"nearest pass \d+ m, heading 1[5-8]\d deg off"):
        wait_for_start(other.recv, on_message, where, start, clock=other.clock, timeout_s=5.0, name="uav1")
