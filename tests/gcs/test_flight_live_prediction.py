"""Where a live flight predicts the vehicle will be when a re-plan is ready."""

import dataclasses
import math

import pytest

from gcs.flight import ReplanFailed, ReplanSettings
from gcs.flight.prediction import lead, start_state
from missions.items import MissionSet
from planning.problem import G
from tests.gcs.live_flight_fakes import (
    current,
    make,
    plan_through,
    position,
    radar,
)


def test_lead_follows_the_simulator_speedup_from_boot_time_and_is_capped():
    flight, _, planner, clock = make()
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=20.0, margin=10.0, lead_s=0.3,
                                     max_lead_s=4.0)
    flight.handle(position(0.0, 60.0, t_ms=0))
    clock.t += 1.0
    flight.handle(position(0.0, 70.0, t_ms=10_000))  # 10 vehicle seconds per wall second
    flight.handle(radar(0.0, 250.0))  # 15 vehicle s ahead: time for a re-plan
    # 0.3 wall s expected = 3 vehicle s at 10 m/s along the path it flies.
    assert planner.calls[0][0] == pytest.approx((0.0, 100.0, 0.0, 10.0), abs=0.2)
    # That re-plan took 0.5 wall s = 5 vehicle s: the next one is capped at 4.
    assert flight.replans[-1].status == "verified"
    assert lead(flight) == pytest.approx(4.0)


def test_the_predicted_start_follows_a_turning_path():
    flight, _, planner, _ = make()
    flight.plan = plan_through([(0.0, 0.0), (0.0, 60.0), (60.0, 60.0), (60.0, 300.0)])
    flight.index_map = {1: 0, 2: 1, 3: 2, 4: 3}
    flight.handle(position(0.0, 55.0, vx=0.0, vy=10.0))
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=20.0, margin=5.0, lead_s=2.0)
    flight.handle(radar(60.0, 150.0))
    # 20 m along: 5 m to the corner at (0, 60), then north, swinging a few metres wide of the corner
    # as a fixed-wing with a 45-degree bank limit does (turn radius 10 m at 10 m/s).
    x, y, vx, vy = planner.calls[0][0]
    assert 12.0 < x < 16.0 and 60.0 < y < 66.0
    assert vx == pytest.approx(10.0, abs=0.5) and abs(vy) < 2.0


def test_a_vehicle_heading_away_from_its_path_is_predicted_where_it_really_flies():
    # Just after take-off it flies north; the path goes east. At 20 m/s and 45 degrees of bank it
    # turns on a 41-m circle: in 2 s it covers 40 m of arc, about 55 degrees, not the path's 40 m east.
    flight, _, planner, _ = make()
    flight.handle(position(0.0, 0.0, vx=20.0, vy=0.0))
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=20.0, margin=5.0, lead_s=2.0)
    flight.handle(radar(0.0, 150.0))
    x, y, vx, vy = planner.calls[0][0]
    r = 400.0 / G
    assert x == pytest.approx(r * math.sin(40.0 / r), abs=1.0)
    assert y == pytest.approx(r * (1 - math.cos(40.0 / r)), abs=1.0)
    assert math.degrees(math.atan2(vy, vx)) == pytest.approx(math.degrees(40.0 / r), abs=3.0)


def test_with_one_fix_and_an_unknown_clock_rate_the_replan_waits_for_the_next_fix():
    flight, vehicle, planner, clock = make()
    flight.settings = ReplanSettings(contact_half_size=50.0, margin=10.0, lead_s=1.0)  # rate unknown
    flight.handle(position(0.0, 20.0, t_ms=0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "no_position" and "next sighting" in rec.message and planner.calls == []
    clock.t += 0.1
    flight.handle(position(0.0, 23.0, t_ms=300))  # 3 vehicle seconds per wall second
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified"
    assert planner.calls[0][0][1] == pytest.approx(23.0 + 10.0 * 3.0 * 1.0, abs=0.5)  # lead 1 s wall


def test_during_take_off_the_start_is_predicted_straight_ahead():

    flight, _, planner, _ = make()
    items = list(flight.missions.mission)
    items[0] = dataclasses.replace(items[0], command=22)  # seq 1: NAV_TAKEOFF, climbing straight
    flight.missions = MissionSet(mission=tuple(items))
    flight.handle(position(0.0, 0.0, vx=20.0, vy=0.0))
    flight.handle(current(1))
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=20.0, margin=5.0, lead_s=2.0)
    flight.handle(radar(0.0, 150.0))
    assert planner.calls[0][0] == pytest.approx((40.0, 0.0, 20.0, 0.0), abs=1e-6)


def test_the_first_replan_starts_where_the_vehicle_is_after_planning_and_the_expected_upload():
    # Over a lossy link the upload takes most of a re-plan's latency (1-2.5 s at 20 % loss):
    # before any re-plan has been measured, the start is predicted for planning plus upload.
    starts = []
    for upload_s in (0.0, 2.0):
        flight, _, planner, _ = make()
        flight.timings.upload_s = upload_s
        flight.handle(position(0.0, 70.0))
        flight.handle(radar(0.0, 200.0))
        starts.append(planner.calls[0][0][1])
    assert starts == [pytest.approx(80.0, abs=0.5), pytest.approx(100.0, abs=0.5)]


def test_a_vehicle_on_its_way_to_the_hold_is_predicted_flying_towards_it():
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("infeasible", "horizon too short"))
    flight.handle(position(0.0, 60.0, vy=20.0))
    flight.handle(current(4))
    flight.handle(radar(0.0, 200.0))
    assert flight.holding is not None
    cx, cy = flight.holding.hold.centre
    tries = len(planner.calls)
    clock.t += 2.5
    far = (cx + 200.0, cy)  # 200 m north of the centre of a 60-m circle, flying south: not on it yet
    flight.handle(position(*far, vx=-20.0, vy=0.0, t_ms=round((clock.t - 100.0) * 1000)))
    assert len(planner.calls) == tries  # no re-plan from the hold before the vehicle circles
    x, y, vx, vy = start_state(flight, lead_s=1.0)
    assert math.dist((x, y), (cx, cy)) == pytest.approx(180.0, abs=1.0)  # 1 s at 20 m/s closer
    assert vx == pytest.approx(-20.0, abs=0.5)


def test_the_autopilots_guidance_is_flown_from_where_the_vehicle_is_when_its_item_is_made_current():
    # A left turn at (0, 200) at 22 m/s: ArduPlane's L1 swings 62 m wide of it before it settles.
    from types import SimpleNamespace

    from gcs.flight.prediction import guided_entry
    from missions.items import RawItem
    from planning.geodesy import LocalFrame
    from planning.tracking import Guidance
    from tests.gcs.live_flight_fakes import HOME

    corners = [(0.0, 0.0), (0.0, 200.0), (300.0, 200.0)]
    frame = LocalFrame(HOME.lat, HOME.lon, HOME.alt)
    items = []
    for seq, p in enumerate(corners, start=1):
        lat, lon = frame.point_to_geodetic(*p)
        items.append(RawItem(seq=seq, frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=100.0))
    plan = plan_through(corners)
    index_map = {1: 0, 2: 1, 3: 2}
    view = SimpleNamespace(guidance=Guidance.arduplane(), wind=SimpleNamespace(plan_wind=(0.0, 0.0)),
                           first_item_ahead=lambda plan, index_map, at: 2)
    outside = [(20.0, 210.0), (120.0, 210.0), (120.0, 260.0), (20.0, 260.0)]  # 10 m off the second leg
    far = [(30.0, 0.0), (100.0, 0.0), (100.0, 60.0), (30.0, 60.0)]
    entry = guided_entry(view, plan, items, index_map, (0.0, 0.0, 0.0, 22.0), [far, outside])
    assert entry is not None and entry[0] == 1 and entry[1] > 1.0
    assert guided_entry(view, plan, items, index_map, (0.0, 0.0, 0.0, 22.0), [far]) is None
    # no model of the autopilot's guidance (PX4, or the pursuit model alone): nothing to say
    assert guided_entry(SimpleNamespace(guidance=None), plan, items, index_map, (0.0, 0.0, 0.0, 22.0),
                        [outside]) is None
