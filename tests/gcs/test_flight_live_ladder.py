"""The re-plan ladder of a live flight: fallback rungs, turning away first, holds and resuming."""

import dataclasses
import json
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.contacts import square
from gcs.flight import ReplanFailed, ReplanSettings, Rung, follow
from tests.gcs.live_flight_fakes import (
    Clock,
    DriftingVehicle,
    Planner,
    TimedVehicle,
    current,
    make,
    position,
    radar,
    to_global,
)


def test_a_failed_replan_falls_back_to_the_next_rung_and_logs_why(tmp_path):
    detour = Planner(Clock())
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("no_solution", "no plan in 0.4 s"),
                                           fallbacks=[Rung(name="detour", planner=detour, margin=20.0)],
                                           log=tmp_path / "f.jsonl")
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified" and rec.rung == "detour"
    assert len(vehicle.uploads) == 1 and flight.plans[-1] is rec.plan
    # The rung planned with its own margin around the 50-m contact.
    assert max(p[0] for p in detour.calls[0][1][0]) == 70.0
    events = [json.loads(line) for line in (tmp_path / "f.jsonl").read_text().splitlines()]
    fb = [e for e in events if e["type"] == "fallback"]
    assert fb == [{"t": fb[0]["t"], "type": "fallback", "uav": "uav1", "id": "radar:1", "rung": "milp",
                   "status": "no_solution", "reason": fb[0]["reason"]}]
    assert "no plan in 0.4 s" in fb[0]["reason"]
    assert [e["rung"] for e in events if e["type"] == "replan"] == ["milp", "detour"]


def test_no_replan_in_time_holds_clear_of_the_contact_then_resumes_from_the_hold(tmp_path):
    said = []
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("infeasible", "horizon too short"),
                                           log=tmp_path / "f.jsonl")
    flight.say = said.append
    flight.handle(position(0.0, 60.0, vy=20.0))  # 4.25 s from the contact's margin at 20 m/s
    flight.handle(current(4))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "infeasible"
    assert flight.holding is not None and len(vehicle.holds) == 1
    hold, lat, lon, alt, radius = vehicle.holds[0]
    assert hold.kind == "loiter" and hold.clear and radius == 60.0 and alt == 100.0
    # The loiter circle keeps the margin from the obstacle (a 100-m square at (0, 200)).
    from shapely.geometry import Point, Polygon
    ring = Point(hold.centre).buffer(60.0).exterior
    assert ring.distance(Polygon(square((0.0, 200.0), 50.0))) >= 10.0
    assert (lat, lon) == to_global(*hold.centre)
    assert vehicle.uploads == []  # the verified mission stays on the vehicle, paused
    assert said and "is in the way" in said[0] and "loitering at" in said[0]
    events = [json.loads(line) for line in (tmp_path / "f.jsonl").read_text().splitlines()]
    held = [e for e in events if e["type"] == "hold"]
    assert held[0]["status"] == "commanded" and "horizon too short" in held[0]["reason"]
    # The mission's items say nothing while holding.
    flight.handle(mav.MAVLink_mission_item_reached_message(seq=11))
    assert not flight.complete
    # Too soon (vehicle time) for a re-plan from the hold; then one, which now succeeds.
    flight.handle(position(-10.0, 80.0, vx=-10, vy=15, t_ms=1000))
    assert len(planner.calls) == 1
    planner.fail = None
    rec = flight.handle(position(-40.0, 110.0, vx=-15, vy=5, t_ms=2500))
    assert rec.status == "verified" and rec.resume
    assert vehicle.modes == ["AUTO"] and vehicle.current and flight.holding is None
    assert "leaving the hold" in said[-1]


def test_a_slow_rung_is_kept_for_the_hold_and_resumes_from_it():
    slow = Planner(Clock())
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("infeasible", "horizon too short"),
                                           fallbacks=[Rung(name="receding", planner=slow, from_hold=True)])
    flight.handle(position(0.0, 60.0, vy=20.0))
    flight.handle(current(4))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "infeasible" and flight.holding is not None
    assert slow.calls == []  # racing the contact it is not tried: the hold is
    flight.handle(position(-40.0, 110.0, vx=-15, vy=5, t_ms=2500))
    rec = flight.replans[-1]
    assert len(slow.calls) == 1 and rec.status == "verified" and rec.rung == "receding" and rec.resume
    assert flight.holding is None and vehicle.modes[-1] == "AUTO"


def test_a_hold_that_never_finds_a_route_leaves_the_flight_stuck_and_says_so():
    said = []
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("infeasible", "goal inside obstacle"))
    flight.say = said.append
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=50.0, margin=10.0, lead_s=1.0,
                                     max_resumes=3)
    flight.handle(position(0.0, 100.0, vy=20.0))
    flight.handle(current(5))
    flight.handle(radar(0.0, 200.0))
    for k in range(1, 10):
        flight.handle(position(0.0, 100.0, vy=20.0, t_ms=2100 * k))
    assert len(planner.calls) == 4  # the first try and three from the hold
    assert flight.stuck and "3 tries" in flight.stuck and "goal inside obstacle" in flight.stuck
    assert "left loitering" in said[-1]
    assert follow(flight, timeout_s=5.0) is False  # follow returns at once


def test_a_failed_upload_skips_the_other_rungs_and_holds():
    detour = Planner(Clock())
    flight, vehicle, planner, clock = make(fail_upload=True, fallbacks=[Rung(name="detour", planner=detour)])
    flight.handle(position(0.0, 100.0, vy=10.0))  # 4.5 s from the contact's margin
    flight.handle(current(5))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "upload_failed" and detour.calls == []
    assert len(vehicle.holds) == 1


def test_a_fallback_rung_plans_from_where_the_vehicle_is_once_the_rungs_before_it_gave_up():
    detour = Planner(Clock())
    flight, _, planner, _ = make(planner_fail=ReplanFailed("no_solution", "no plan in 0.4 s"),
                                 fallbacks=[Rung(name="detour", planner=detour, margin=20.0)])
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified" and rec.rung == "detour"
    # The MILP took 0.2 s (of a fake clock): at 10 m/s the vehicle flew 2 m more meanwhile.
    assert detour.calls[0][0][1] - planner.calls[0][0][1] == pytest.approx(2.0, abs=0.1)


def test_a_contact_closer_than_a_replan_takes_is_turned_away_from_first(tmp_path):
    # 6.25 s from the contact's margin at 20 m/s; the MILP may take 2.5 s and the upload 4.6 s: after
    # them the vehicle would be in the contact, with no way out. It holds first, without planning.
    flight, vehicle, planner, _ = make(log=tmp_path / "f.jsonl")
    flight.settings = dataclasses.replace(flight.settings, budget_s=5.0)
    flight.timings.upload_s = 4.6
    flight.handle(position(0.0, 20.0, vy=20.0))
    flight.handle(current(2))
    rec = flight.handle(radar(0.0, 200.0))
    assert planner.calls == [] and rec.status == "escaped" and rec.rung == "escape"
    assert len(vehicle.holds) == 1 and vehicle.holds[0][0].clear and vehicle.uploads == []
    assert "no clear hold would be left" in rec.message
    held = [json.loads(line) for line in (tmp_path / "f.jsonl").read_text().splitlines()]
    assert [e["status"] for e in held if e["type"] == "hold"] == ["commanded"]
    # From the hold it plans as usual, with all the time a circling vehicle gives.
    flight.handle(position(-40.0, 110.0, vx=-15, vy=5, t_ms=2500))
    assert len(planner.calls) == 1 and flight.replans[-1].status == "verified" and flight.replans[-1].resume


def test_a_contact_far_enough_for_the_ladder_is_planned_round_without_a_hold():
    flight, vehicle, planner, _ = make()
    flight.settings = dataclasses.replace(flight.settings, budget_s=5.0)
    flight.timings.upload_s = 0.3
    flight.handle(position(0.0, 20.0, vy=20.0))
    flight.handle(current(2))
    rec = flight.handle(radar(0.0, 200.0))
    assert len(planner.calls) == 1 and rec.status == "verified" and vehicle.holds == []


def test_a_rung_that_would_end_too_late_is_not_tried_the_vehicle_turns_away():
    # The MILP fails after its 0.2 s; the second rung would take 2.5 s more and the upload 2 s,
    # after which no hold would be clear: the vehicle holds instead of trying it.
    second = Planner(Clock())
    flight, vehicle, planner, _ = make(planner_fail=ReplanFailed("no_solution", "no plan in 0.4 s"),
                                       fallbacks=[Rung(name="milp_full_bank", planner=second,
                                                        time_cap_s=2.5)])
    flight.settings = dataclasses.replace(flight.settings, budget_s=5.0)
    flight.replanner.time_limit = 0.2
    flight.timings.upload_s = 2.0
    flight.handle(position(0.0, 0.0, vy=20.0))
    flight.handle(current(1))
    rec = flight.handle(radar(0.0, 200.0))
    assert len(planner.calls) == 1 and second.calls == []
    assert rec.status == "escaped" and len(vehicle.holds) == 1 and vehicle.holds[0][0].clear


def test_a_verified_replan_the_vehicle_flew_past_meanwhile_is_not_flown_into_the_obstacle():
    flight, _, planner, clock = make()
    vehicle = DriftingVehicle(clock, position(0.0, 140.0, vx=0.0, vy=20.0, t_ms=500))
    flight.vehicle = vehicle
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    # Turning from (0, 140) at 20 m/s onto the new route's leg north of the obstacle cuts into it.
    assert rec.status == "stale" and "where it is now" in rec.message and "enter an obstacle" in rec.message
    assert len(vehicle.uploads) == 1 and vehicle.current == []
    assert flight.holding is not None and len(vehicle.holds) == 1
    assert flight.plan is rec.plan  # what the vehicle now stores, though it holds instead of flying it


def test_from_a_hold_a_plan_ready_early_waits_for_the_vehicle_to_reach_its_start():
    # From the hold a rung may plan for 2 s (a busy computer), so the plan starts where the circling
    # vehicle will be then; one ready after 0.2 s (and 0.3 s of upload) is not flown before.
    flight, _, planner, clock = make(planner_fail=ReplanFailed("infeasible", "horizon too short"))
    vehicle = TimedVehicle(clock)
    flight.vehicle = vehicle
    flight.handle(position(0.0, 60.0, vy=20.0))
    flight.handle(current(4))
    flight.handle(radar(0.0, 200.0))
    assert flight.holding is not None
    planner.fail = None
    cx, cy = flight.holding.hold.centre
    clock.t += 2.5  # the vehicle's clock runs with the wall's here
    on_circle = (cx - 60.0, cy)  # on the circle, 60 m south of its centre, flying east
    asked = clock.t
    rec = flight.handle(position(*on_circle, vx=0.0, vy=20.0, t_ms=round((clock.t - 100.0) * 1000)))
    assert rec.status == "verified" and rec.resume
    start = planner.calls[-1][0]
    # Predicted 2.3 s (plan, upload, commands) round the circle: 46 m of arc, 44 degrees.
    assert math.dist(start[:2], (cx, cy)) == pytest.approx(60.0, abs=0.5)
    swept = math.atan2(start[1] - cy, start[0] - cx) - math.atan2(0.0, -60.0)
    assert math.degrees(abs((swept + math.pi) % (2 * math.pi) - math.pi)) == pytest.approx(44.0, abs=2.0)
    # Set current once the vehicle is a command's time (0.3 s) short of the start, not at once.
    assert vehicle.current_at[-1] - asked == pytest.approx(2.0, abs=0.1)


def test_where_uploads_keep_the_items_flown_a_replan_ready_early_is_flown_from_its_start():
    # ArduPilot keeps the items being flown, so the vehicle flies on its old way until the new
    # mission is made current: that waits until it reaches the start predicted one lead second on.
    flight, vehicle, _, clock = make()
    flight.in_place = True
    flight.vehicle = TimedVehicle(clock)
    flight.handle(position(0.0, 70.0))
    fix = clock.t
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified"
    # 0.2 s planning + 0.3 s upload; then current once a command's time (0.3 s) short of the start.
    assert flight.vehicle.current_at[-1] - fix == pytest.approx(0.7, abs=0.06)
