"""What a vehicle reports before planning becomes part of the problem: its heading on the ground,
its state in the air."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.vehicle_state import StateReader, VehicleState, read_state, with_vehicle_states
from planning.geodesy import LocalFrame
from planning.problem import Problem, Uav
from planning.site import Home

HOME = Home(lat=63.43, lon=10.39, alt=10.0)
FRAME = LocalFrame(HOME.lat, HOME.lon, HOME.alt)


def heartbeat(armed: bool):
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0, 0, 3, 3)


def position(n: float, e: float, rel_alt: float, vn: float = 0.0, ve: float = 0.0, hdg: int = 65535):
    lat, lon = FRAME.point_to_geodetic(n, e)
    return mav.MAVLink_global_position_int_message(0, round(lat * 1e7), round(lon * 1e7), 0,
                                                   round(rel_alt * 1000),
                                                   round(vn * 100), round(ve * 100), 0, hdg)


def problem(**uav) -> Problem:
    return Problem(home=HOME, uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(0.0, 500.0), **uav),))


def test_reader_takes_attitude_yaw_as_the_heading_and_ignores_a_ground_stations_heartbeat():
    r = StateReader()
    gcs_beat = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 128, 0, 0, 3)
    r.feed(gcs_beat)
    assert r.armed is None
    r.feed(heartbeat(False))
    r.feed(position(0.0, 0.0, 0.0, hdg=4500))
    assert r.heading == pytest.approx(45.0)
    r.feed(mav.MAVLink_attitude_message(0, 0.0, 0.0, math.radians(-90.0), 0, 0, 0))
    assert r.complete and r.heading == pytest.approx(270.0)
    state = r.state()
    assert state is not None and not state.armed and not state.airborne


def test_the_huds_rounded_heading_only_stands_in_until_the_attitude_gives_one():
    r = StateReader()
    r.feed(mav.MAVLink_vfr_hud_message(0.0, 0.0, 95, 0, 0.0, 0.0))
    assert r.heading == pytest.approx(95.0)
    r.feed(mav.MAVLink_attitude_message(0, 0.0, 0.0, math.radians(100.4), 0, 0, 0))
    r.feed(mav.MAVLink_vfr_hud_message(0.0, 0.0, 95, 0, 0.0, 0.0))
    assert r.heading == pytest.approx(100.4)


def test_reader_skips_arduplanes_position_before_its_ekf_has_an_origin():
    r = StateReader()
    r.feed(mav.MAVLink_global_position_int_message(0, 12, -40, 0, 0, 0, 0, 0, 65535))
    assert r.position is None


def test_read_state_gives_up_at_its_deadline_with_what_it_heard():
    now = [0.0]
    queue = [heartbeat(True)]

    def recv(timeout: float):
        now[0] += timeout
        return queue.pop() if queue else None

    state = read_state(recv, lambda: now[0], within_s=1.0)
    assert state == VehicleState(armed=True)
    assert 1.0 <= now[0] < 1.3
    assert read_state(recv, lambda: now[0], within_s=0.5) is None  # not one heartbeat


def test_a_grounded_vehicle_lends_its_heading_when_the_scenario_has_none():
    prepared = with_vehicle_states(problem(), {0: VehicleState(armed=False, lat=HOME.lat, lon=HOME.lon,
                                                               relative_alt=0.0, heading_deg=123.4)},
                                   FRAME.point_to_local)
    assert prepared.problem.uavs[0].heading == pytest.approx(123.4)
    assert prepared.airborne == frozenset()
    assert prepared.notes == ("u: takes off along its vehicle's heading, 123 deg",)


def test_a_scenario_heading_is_kept_but_a_disagreeing_vehicle_is_named():
    state = VehicleState(armed=False, lat=HOME.lat, lon=HOME.lon, relative_alt=0.0, heading_deg=200.0)
    prepared = with_vehicle_states(problem(heading=90.0), {0: state}, FRAME.point_to_local)
    assert prepared.problem.uavs[0].heading == 90.0
    (note,) = prepared.notes
    assert "launch heading is 090 deg but its vehicle points 200 deg" in note
    close = VehicleState(armed=False, lat=HOME.lat, lon=HOME.lon, relative_alt=0.0, heading_deg=100.0)
    assert with_vehicle_states(problem(heading=90.0), {0: close}, FRAME.point_to_local).notes == ()


def test_a_flying_vehicle_is_planned_from_where_it_flies_with_no_take_off():
    lat, lon = FRAME.point_to_geodetic(300.0, -50.0)
    state = VehicleState(armed=True, lat=lat, lon=lon, relative_alt=80.0, vn=3.0, ve=21.0, heading_deg=80.0)
    prepared = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local)
    start = prepared.problem.uavs[0].start
    assert start == pytest.approx((300.0, -50.0, 3.0, 21.0), abs=0.01)
    assert prepared.airborne == frozenset({"u"})
    assert prepared.problem.uavs[0].heading is None


def test_a_vehicle_far_from_the_scenario_start_is_named_and_a_silent_one_too():
    lat, lon = FRAME.point_to_geodetic(0.0, 900.0)
    far = VehicleState(armed=False, lat=lat, lon=lon, relative_alt=0.0, heading_deg=0.0)
    notes = with_vehicle_states(problem(), {0: far}, FRAME.point_to_local).notes
    assert any("stands 900 m from the scenario's start" in n for n in notes)
    assert with_vehicle_states(problem(), {0: None}, FRAME.point_to_local).notes == (
        "u: its vehicle sent no state, so the scenario's start is planned as given",)


def test_a_flying_vehicles_wind_estimate_is_planned_with_when_the_scenario_has_none():
    import dataclasses

    from planning.problem import Wind

    lat, lon = FRAME.point_to_geodetic(300.0, -50.0)
    state = VehicleState(armed=True, lat=lat, lon=lon, relative_alt=80.0, vn=3.0, ve=21.0, heading_deg=80.0,
                         wind=(7.2, 270.1))  # as real ArduPlane 4.7 SITL estimated SIM_WIND 8 m/s from 270
    taken = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local, wind_given=False)
    assert taken.problem.wind == Wind(speed=7.2, from_deg=270.1)
    assert any("estimates the wind at 7.2 m/s from 270 deg; planned with it" in n for n in taken.notes)
    # a scenario's own wind is kept, and a different estimate named
    given = dataclasses.replace(problem(), wind=Wind(speed=8.0, from_deg=90.0))
    kept = with_vehicle_states(given, {0: state}, FRAME.point_to_local, wind_given=True)
    assert kept.problem.wind == Wind(speed=8.0, from_deg=90.0)
    assert any("the scenario says 8 m/s from 090 deg; planned with the scenario's" in n for n in kept.notes)
    close = dataclasses.replace(problem(), wind=Wind(speed=8.0, from_deg=265.0))
    assert not any("wind" in n for n in with_vehicle_states(close, {0: state}, FRAME.point_to_local).notes)
    # on the ground there is no estimate worth the name
    ground = dataclasses.replace(state, relative_alt=0.0, armed=False)
    assert with_vehicle_states(problem(), {0: ground}, FRAME.point_to_local, wind_given=False).problem.wind \
        == Wind()


def test_the_reader_waits_for_the_wind_and_the_turn_of_a_flying_vehicle():
    r = StateReader()
    r.feed(heartbeat(True))
    fix = position(0.0, 0.0, 50.0, vn=20.0, hdg=0)
    fix.time_boot_ms = 100_000
    r.feed(fix, wall_s=10.0)
    r.feed(mav.MAVLink_wind_message(-89.9, 7.2, 0.0))
    assert not r.complete  # one fix: no turn rate yet
    later = position(10.0, 10.0, 50.0, vn=20.0 * math.cos(0.5), ve=20.0 * math.sin(0.5), hdg=0)
    later.time_boot_ms = 103_000  # 3 vehicle s later, 0.3 wall s: a SITL at speed-up 10
    r.feed(later, wall_s=10.3)
    state = r.state()
    assert r.complete and state.wind == pytest.approx((7.2, 270.1))
    assert state.turn_rate_dps == pytest.approx(math.degrees(0.5) / 3.0, rel=1e-3)  # cm/s velocities
    assert state.clock_rate == pytest.approx(10.0)


def test_a_flying_vehicle_is_planned_from_where_it_will_be_when_its_mission_starts():
    from gcs.flight.vehicle_state import predict_turning

    # north at 20 m/s turning right at 10 deg/s (a 115 m circle): a quarter turn in 9 s
    assert predict_turning((0.0, 0.0, 20.0, 0.0), 10.0, 9.0) == pytest.approx(
        (114.59, 114.59, 0.0, 20.0), abs=0.01)
    assert predict_turning((0.0, 0.0, 20.0, 5.0), 0.0, 2.0) == (40.0, 10.0, 20.0, 5.0)
    lat, lon = FRAME.point_to_geodetic(0.0, 0.0)
    state = VehicleState(armed=True, lat=lat, lon=lon, relative_alt=60.0, vn=20.0, ve=0.0, heading_deg=0.0,
                         turn_rate_dps=10.0, clock_rate=3.0)
    prepared = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local, lead_wall_s=3.0)
    assert prepared.problem.uavs[0].start == pytest.approx((114.59, 114.59, 0.0, 20.0), abs=0.05)
    assert prepared.pace == {}  # circling: it comes by the start each lap, whenever the plan is ready
    assert "planned from where it will be 9 s on" in prepared.notes[-1]
    straight = with_vehicle_states(problem(), {0: VehicleState(**{**state.__dict__, "turn_rate_dps": 0.0})},
                                   FRAME.point_to_local, lead_wall_s=3.0)
    assert straight.problem.uavs[0].start == pytest.approx((180.0, 0.0, 20.0, 0.0))
    assert straight.pace == {"u": pytest.approx(60.0)}  # metres per wall second it would overshoot by
    # put on a loiter, it is predicted round that circle's centre
    circled = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local, lead_wall_s=3.0,
                                  circles={0: (0.0, 100.0)})
    x, y, vx, vy = circled.problem.uavs[0].start
    assert math.dist((x, y), (0.0, 100.0)) == pytest.approx(100.0)
    assert math.hypot(vx, vy) == pytest.approx(20.0)


def test_round_its_loiter_in_wind_a_vehicle_keeps_its_airspeed_not_its_ground_speed():
    import dataclasses

    from gcs.flight.vehicle_state import over_ground
    from planning.problem import Wind

    assert over_ground((1.0, 0.0), 22.0, (-8.0, 0.0)) == pytest.approx((14.0, 0.0))  # into the wind
    assert over_ground((0.0, -3.0), 22.0, (-8.0, 0.0)) == pytest.approx((0.0, -math.sqrt(22**2 - 64)))
    # flying north into 8 m/s from the north (14 m/s over the ground), predicted half a lap on,
    # heading south with the wind behind: 30 m/s over the ground, 22 through the air
    lat, lon = FRAME.point_to_geodetic(0.0, 0.0)
    state = VehicleState(armed=True, lat=lat, lon=lon, relative_alt=60.0, vn=14.0, ve=0.0, heading_deg=0.0,
                         wind=(8.0, 0.0), clock_rate=1.0)
    windy = dataclasses.replace(problem(), wind=Wind(speed=8.0, from_deg=0.0))
    half_lap = math.pi * 80.0 / 14.0  # at its present ground speed
    out = with_vehicle_states(windy, {0: state}, FRAME.point_to_local, lead_wall_s=half_lap,
                              circles={0: (0.0, 80.0)})
    x, y, vx, vy = out.problem.uavs[0].start
    assert (x, y) == pytest.approx((0.0, 160.0), abs=0.5)
    assert (vx, vy) == pytest.approx((-30.0, 0.0), abs=0.1)


def test_a_heading_just_west_of_north_is_lent_as_000_not_360():
    state = VehicleState(armed=False, lat=HOME.lat, lon=HOME.lon, relative_alt=0.0, heading_deg=359.97)
    prepared = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local)
    assert prepared.problem.uavs[0].heading == 0.0  # PX4 SIH pointing north reported 359.97


def test_a_plan_may_start_a_quarter_lap_furtherround_the_loiter():
    lat, lon = FRAME.point_to_geodetic(0.0, 0.0)
    # at the circle's west point, flying north: clockwise round (0, 100), seen from above
    state = VehicleState(armed=True, lat=lat, lon=lon, relative_alt=60.0, vn=20.0, ve=0.0, heading_deg=0.0,
                         turn_rate_dps=11.5, clock_rate=1.0)
    now = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local, circles={0: (0.0, 100.0)})
    on = with_vehicle_states(problem(), {0: state}, FRAME.point_to_local, circles={0: (0.0, 100.0)},
                             circle_phase_deg=90.0)
    assert now.problem.uavs[0].start == pytest.approx((0.0, 0.0, 20.0, 0.0), abs=0.5)
    assert on.problem.uavs[0].start == pytest.approx((100.0, 100.0, 0.0, 20.0), abs=0.5)  # north point, east
    assert "on its loiter" in on.notes[-1]


def test_round_the_loiter_keeps_the_first_start_whose_track_keeps_the_margin():
    from gcs.flight import FlightError
    from gcs.vehicle_starts import LOITER_PHASES_DEG, round_the_loiter

    tried: list[float] = []

    def prepare_now(phase: float):
        tried.append(phase)
        return f"state at {phase:g}"

    def plan_from(state: str):
        if state == "state at 90":
            raise FlightError("No plan to fly: obstacle blocks the way.")
        lacking = {"state at 0": 6.0, "state at 180": 0.0}[state]
        return f"plan from {state}", lacking

    said: list[str] = []
    plan, state = round_the_loiter("state at 0", plan_from, prepare_now, said.append)
    assert (plan, state) == ("plan from state at 180", "state at 180")
    assert tried == [90.0, 180.0]  # and no further once one keeps the margin
    assert "lack 6.0 m" in said[0] and "no plan (No plan to fly" in said[1]
    # none keeps it: the one that lacks least, for check_as_flown to refuse with its sentence
    plan, _ = round_the_loiter("s", lambda s: (f"plan {len(tried)}", 3.0 + len(tried)),
                                tried.append, None)
    assert plan == "plan 2" and len(LOITER_PHASES_DEG) == 4

    def nowhere(_state):
        raise FlightError("No plan to fly: obstacle blocks the way.")

    with pytest.raises(FlightError, match="From none of 4 starts round its loiter.*blocks the way"):
        round_the_loiter("s", nowhere, lambda p: "s", None)
