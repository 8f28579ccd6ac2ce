"""The fixed-wing model flying missions, stepped directly (no clock, no sockets)."""

from __future__ import annotations

import math

import pytest

from missions.items import RawItem
from sitl.vehicle import MISSION_ACTIVE, MISSION_COMPLETE, Airframe, Vehicle

HOME = (67.28, 14.40, 10.0)


def wp_at(
    vehicle: Vehicle,
    seq: int,
    north: float,
    east: float,
    alt: float = 60.0,
    command: int = 16,
    params=(0.0, 0.0, 0.0, 0.0),
) -> RawItem:
    lat, lon, _ = vehicle.local_to_global(north, east, 0.0)
    return RawItem(
        seq=seq,
        frame=3,
        command=command,
        param1=params[0],
        param2=params[1],
        param3=params[2],
        param4=params[3],
        x=round(lat * 1e7),
        y=round(lon * 1e7),
        z=alt,
    )


def make(items_fn, airframe: Airframe | None = None) -> tuple[Vehicle, list]:
    store: list[RawItem] = []
    v = Vehicle(home=HOME, mission=lambda: store, airframe=airframe or Airframe())
    store.extend(items_fn(v))
    v.mission_changed()
    return v, store


def fly(v: Vehicle, seconds: float, dt: float = 0.1) -> list[dict]:
    events = []
    t = 0.0
    while t < seconds:
        v.step(dt)
        events += v.drain_events()
        t += dt
    return events


def square(v: Vehicle) -> list[RawItem]:
    home = RawItem(seq=0, frame=0, command=16, x=round(HOME[0] * 1e7), y=round(HOME[1] * 1e7), z=HOME[2])
    return [
        home,
        wp_at(v, 1, 0, 0, 50, command=22),
        wp_at(v, 2, 400, 0),
        wp_at(v, 3, 400, 400),
        wp_at(v, 4, 0, 400, params=(0, 10, 0, 0)),
        wp_at(v, 5, 0, 0, 0, command=21),
    ]


def test_flies_takeoff_waypoints_and_land_in_order():
    v, _ = make(square)
    v.arm()
    assert v.set_mode("AUTO")
    events = fly(v, 400)
    reached = [e["seq"] for e in events if e["event"] == "item_reached"]
    assert reached == [1, 2, 3, 4, 5]
    assert v.state.on_ground and not v.state.armed and v.state.mission_state == MISSION_COMPLETE
    assert "landed" in [e["event"] for e in events]


def test_turn_rate_respects_bank_limit_and_airspeed_limits():
    af = Airframe(max_bank_deg=30.0)
    v, _ = make(square, af)
    v.arm()
    v.set_mode("AUTO")
    prev = v.state.heading
    worst_rate, worst_bank, speeds = 0.0, 0.0, []
    for _ in range(3000):
        v.step(0.05)
        rate = abs(math.remainder(v.state.heading - prev, 2 * math.pi)) / 0.05
        prev = v.state.heading
        if not v.state.on_ground:
            worst_rate = max(worst_rate, rate)
            worst_bank = max(worst_bank, abs(v.state.bank))
            speeds.append(v.state.airspeed)
    limit = 9.80665 * math.tan(math.radians(30)) / af.min_airspeed
    assert worst_rate <= limit + 1e-6
    assert min(speeds) >= af.min_airspeed - 1e-9 and max(speeds) <= af.max_airspeed + 1e-9
    assert math.radians(20) < worst_bank <= math.radians(30) + 1e-6  # it did turn hard, within the limit


def test_acceptance_radius_param2_is_used():
    def items(v):
        home = RawItem(seq=0, frame=0, command=16, x=round(HOME[0] * 1e7), y=round(HOME[1] * 1e7), z=HOME[2])
        return [home, wp_at(v, 1, 1000, 0, 10, params=(0, 200, 0, 0)), wp_at(v, 2, 2000, 0, 10)]

    v, _ = make(items)
    v.state.on_ground = False
    v.state.armed = True
    v.state.airspeed = 22.0
    v.state.alt = HOME[2] + 10
    v.set_mode("AUTO")
    for _ in range(2000):
        v.step(0.05)
        if [e for e in v.drain_events() if e["event"] == "item_reached"]:
            break
    assert 790 <= v.state.x <= 820  # reached 200 m early, not at the waypoint


def test_change_speed_and_end_of_mission_rtl():
    def items(v):
        home = RawItem(seq=0, frame=0, command=16, x=round(HOME[0] * 1e7), y=round(HOME[1] * 1e7), z=HOME[2])
        return [home, RawItem(seq=1, frame=2, command=178, param1=0, param2=28.0), wp_at(v, 2, 500, 0)]

    v, _ = make(items)
    v.arm()
    v.set_mode("AUTO")
    fly(v, 15)
    assert v.state.airspeed == pytest.approx(28.0, abs=0.5)
    events = fly(v, 60)
    assert v.state.mode == "RTL" and v.state.mission_state == MISSION_COMPLETE
    assert {"event": "mode", "mode": "RTL", "previous": "AUTO"} in events


def test_loiter_turns_circle_the_point_then_continue():
    def items(v):
        home = RawItem(seq=0, frame=0, command=16, x=round(HOME[0] * 1e7), y=round(HOME[1] * 1e7), z=HOME[2])
        return [home, wp_at(v, 1, 300, 0, 60, command=18, params=(2, 0, 80, 0)), wp_at(v, 2, 0, 0)]

    v, _ = make(items)
    v.arm()
    v.set_mode("AUTO")
    dists = []
    for _ in range(20000):
        v.step(0.05)
        if v.state.current_seq == 1 and not v.state.on_ground:
            dists.append(math.hypot(v.state.x - 300, v.state.y))
        if v.state.current_seq == 2:
            break
    assert v.state.current_seq == 2
    circling = dists[len(dists) // 2 :]
    assert 60 < sum(circling) / len(circling) < 100


def test_set_current_and_modes():
    v, _ = make(square)
    assert v.set_current(3) and v.state.current_seq == 3
    assert not v.set_current(99)
    v.arm()
    v.set_mode("AUTO")
    assert v.state.mission_state == MISSION_ACTIVE and v.state.current_seq == 3
    assert not v.set_mode("ACRO")
    fly(v, 20)
    assert v.set_mode("LOITER") and not v.disarm()  # no disarming in flight
    x, y = v.state.x, v.state.y
    fly(v, 120)
    assert math.hypot(v.state.x - x, v.state.y - y) < 200


def test_state_converts_to_wgs84_at_home():
    v, _ = make(lambda v: [])
    lat, lon, alt = v.position()
    assert (lat, lon, alt) == pytest.approx(HOME)
    north, east = v.global_to_local(*v.local_to_global(100.0, -50.0, 0.0)[:2])
    assert (north, east) == pytest.approx((100.0, -50.0), abs=1e-6)


def test_landing_follows_a_glide_slope():
    v, _ = make(square)
    v.arm()
    v.set_mode("AUTO")
    heights = []
    for _ in range(8000):
        v.step(0.05)
        if v.state.current_seq == 5 and not v.state.on_ground:
            heights.append((math.hypot(v.state.x, v.state.y), v.state.alt - HOME[2]))
        if v.state.on_ground and heights:
            break
    assert v.state.on_ground
    far = [h for d, h in heights if d > 200]
    assert far and min(far) > 10  # still well above the ground 200 m out
