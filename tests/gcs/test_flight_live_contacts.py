"""A contact in the way of a live flight: re-planned, checked, uploaded, or kept off the vehicle."""

import dataclasses
import json

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.contacts import Contact, Policy, square
from gcs.errors import GcsError
from gcs.flight import ReplanFailed, ReplanSettings, follow
from planning.plan import Visit
from planning.tracking import Guidance
from tests.gcs.live_flight_fakes import (
    DriftingVehicle,
    convert,
    current,
    make,
    plan_through,
    position,
    radar,
)


def test_conflicting_contact_replans_uploads_and_sets_the_item_ahead(tmp_path):
    flight, vehicle, planner, clock = make(log=tmp_path / "f.jsonl")
    flight.handle(position(0.0, 70.0))
    flight.handle(mav.MAVLink_mission_current_message(seq=4, total=11, mission_state=3, mission_mode=1))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec is not None and rec.status == "verified"
    assert len(vehicle.uploads) == 1
    assert vehicle.backups == [convert(plan_through([(0.0, y) for y in range(0, 301, 30)]))[0]]
    # The planner started one lead second ahead of the fix and avoided the enlarged square.
    start, avoid = planner.calls[0]
    assert start == pytest.approx((0.0, 80.0, 0.0, 10.0), abs=0.01)
    assert avoid == [((-60.0, 140.0), (60.0, 140.0), (60.0, 260.0), (-60.0, 260.0))]
    # New mission: start(0,80) -> (70,110) -> (70,300) -> goal; the vehicle at (0,70) is on leg 1.
    assert vehicle.current == [2] and flight.current_seq == 2
    assert flight.plan is rec.plan and len(flight.plans) == 2
    assert rec.latency_s == pytest.approx(0.5)  # 0.2 s planning + 0.3 s upload on the fake clock
    lines = [json.loads(x) for x in (tmp_path / "f.jsonl").read_text().splitlines()]
    replans = [x for x in lines if x["type"] == "replan"]
    assert replans == [dict(replans[0], latency_s=0.5, contact=[0.0, 200.0], status="verified")]
    assert {"t", "type", "latency_s", "contact", "status"} <= set(replans[0])


def test_waypoints_flown_past_are_not_asked_for_again():
    flight, vehicle, planner, clock = make()
    # The a-priori plan visits scenario waypoints 0 and 1 at samples 1 and 6 (items 2 and 7).
    path = flight.plan.uavs[0]
    flight.plan = dataclasses.replace(flight.plan, uavs=(dataclasses.replace(
        path, visits=(Visit(waypoint=0, index=1), Visit(waypoint=1, index=6))),))
    flight.plans[0] = flight.plan
    flight.handle(position(0.0, 70.0))
    flight.handle(mav.MAVLink_mission_current_message(seq=4, total=11, mission_state=3, mission_mode=1))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec is not None and rec.status == "verified"
    assert planner.visited == [frozenset({0})] and flight.visited_waypoints == {0}


def test_contact_off_the_path_causes_no_replan():
    flight, vehicle, planner, _ = make()
    flight.handle(position(0.0, 10.0))
    assert flight.handle(radar(150.0, 150.0)) is None
    assert planner.calls == [] and vehicle.uploads == []
    assert flight.log.events[-1]["conflict"] is False


def test_remembered_contact_is_not_replanned_again_and_stays_avoided():
    flight, vehicle, planner, _ = make(Policy.REMEMBER)
    flight.handle(position(0.0, 70.0))
    flight.handle(radar(-150.0, 150.0, oid=2))  # seen, harmless, remembered
    assert flight.handle(radar(0.0, 200.0)).status == "verified"
    assert len(planner.calls[0][1]) == 2  # both contacts avoided
    assert flight.handle(radar(2.0, 203.0)) is None  # same obstacle, radar noise
    assert len(vehicle.uploads) == 1


def test_fresh_policy_forgets_and_only_replans_while_in_the_way():
    flight, vehicle, planner, clock = make(Policy.FRESH)
    flight.handle(position(0.0, 70.0))
    flight.handle(radar(150.0, 150.0, oid=2))
    clock.t += 10.0  # contact 2 is out of sight long enough to be forgotten
    flight.handle(position(0.0, 70.0, t_ms=10000))
    assert flight.handle(radar(0.0, 200.0)).status == "verified"
    assert len(planner.calls[0][1]) == 1
    # Seen again: news under this policy, but the new path clears it, so no second re-plan.
    assert flight.handle(radar(0.0, 200.0)) is None
    assert len(vehicle.uploads) == 1


def test_infeasible_replan_keeps_the_previous_mission_says_so_and_retries_later():
    failure = ReplanFailed("infeasible", "start inside an obstacle")
    flight, vehicle, planner, clock = make(planner_fail=failure)
    old = flight.plan
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "infeasible"
    assert "start inside an obstacle" in rec.message and "previous verified mission" in rec.message
    assert flight.plan is old and vehicle.uploads == [] and vehicle.current == []
    assert flight.handle(radar(0.0, 200.0)) is None  # too soon to try again
    clock.t += 2.5  # vehicle seconds (extrapolated from its last fix): past retry_after_s
    assert flight.handle(radar(0.0, 200.0)).status == "infeasible"
    assert len(planner.calls) == 2
    assert vehicle.holds == []  # 7 s from the contact: time for more tries before holding


def test_upload_failure_keeps_the_previous_mission():
    flight, vehicle, _, _ = make(fail_upload=True)
    old = (flight.plan, flight.index_map, flight.missions)
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "upload_failed" and "previous verified mission" in rec.message
    assert (flight.plan, flight.index_map, flight.missions) == old
    assert vehicle.current == []
    assert flight.log.events[-1]["status"] == "upload_failed"


def test_unsafe_replan_is_never_uploaded():
    flight, vehicle, _, _ = make(through=True)
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "unsafe" and "enters obstacle" in rec.message
    assert vehicle.uploads == []


def test_external_contacts_are_polled_between_messages():
    flight, vehicle, _, _ = make()
    vehicle.inbox = [position(0.0, 70.0)]
    sent = [[Contact(id="ext:1", x=0.0, y=200.0, t=0.0, source="ext")]]
    follow(flight, timeout_s=0.5, poll=lambda: sent.pop() if sent else [])
    assert [r.status for r in flight.replans] == ["verified"]


def test_a_plan_that_cannot_become_a_mission_is_not_uploaded():
    flight, vehicle, _, _ = make()

    def refuse(plan):
        raise GcsError("The plan cannot become a mission for uav1: a loiter would enter an obstacle.")

    flight.converter = refuse
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "convert_failed" and "previous verified mission" in rec.message
    assert vehicle.uploads == []


def test_an_upload_whose_restore_also_failed_claims_nothing_about_the_vehicle():
    from gcs.transfer.session import UploadNotVerified, UploadReport

    flight, vehicle, _, _ = make()

    def broken(missions, backup=None):
        raise UploadNotVerified("The uav1 now holds an UNKNOWN mission.",
                                UploadReport(attempts=2, restored=False))

    vehicle.upload = broken
    flight.handle(position(0.0, 70.0))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "upload_failed_unknown"
    assert "previous verified mission" not in rec.message and "UNKNOWN" in rec.message


def test_a_contact_with_a_reported_size_is_planned_at_that_size():
    flight, _, planner, _ = make()
    flight.handle(position(0.0, 70.0))
    sized = mav.MAVLink_obstacle_distance_3d_message(
        time_boot_ms=0, sensor_type=mav.MAV_DISTANCE_SENSOR_RADAR, frame=mav.MAV_FRAME_LOCAL_NED,
        obstacle_id=4, x=0.0, y=200.0, z=0.0, min_distance=30.0, max_distance=130.0)
    assert flight.handle(sized).status == "verified"
    assert planner.calls[0][1] == [((-40.0, 160.0), (40.0, 160.0), (40.0, 240.0), (-40.0, 240.0))]


def test_a_start_inside_the_margin_shrinks_that_margin_but_never_the_obstacle():
    flight, _, planner, _ = make()
    flight.handle(position(0.0, 144.0))  # 6 m from the square's edge at y = 150 (margin 10)
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=50.0, margin=10.0, lead_s=0.0)
    flight.handle(radar(0.0, 200.0))
    got = [c for p in planner.calls[0][1][0] for c in p]
    assert got == pytest.approx([c for p in square((0.0, 200.0), 55.0) for c in p], abs=0.01)  # 1 m of 6 left


# ---- the fallback ladder ---------------------------------------------------------------------


def test_fresh_contacts_are_forgotten_by_vehicle_time_not_wall_time():
    flight, vehicle, planner, clock = make(Policy.FRESH)
    flight.handle(position(0.0, 70.0, t_ms=0))
    clock.t += 0.1
    flight.handle(position(0.0, 71.0, t_ms=1000))  # the simulator runs 10 x faster than the wall
    flight.handle(radar(150.0, 150.0, oid=2))
    clock.t += 0.2  # 0.2 s of wall time is 2 s of flight: still remembered
    flight.handle(position(0.0, 73.0, t_ms=3000))
    assert [c.id for c in flight.tracker.active(flight.vehicle_now())] == ["radar:2"]
    clock.t += 0.2  # another 2 s of flight: gone
    flight.handle(position(0.0, 75.0, t_ms=5000))
    assert flight.tracker.active(flight.vehicle_now()) == []


def test_a_replan_first_takes_the_fix_and_contacts_already_queued():
    flight, vehicle, planner, clock = make()
    flight.handle(position(0.0, 60.0))
    vehicle.inbox = [position(0.0, 75.0, t_ms=1500), radar(-150.0, 160.0, oid=7)]
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified" and len(planner.calls) == 1
    start, avoid = planner.calls[0]
    assert len(avoid) == 2  # the queued contact of the same sweep is avoided by this one re-plan
    assert start[1] > 75.0  # predicted on from the newest fix, not the one before
    assert {c.id for c, _ in flight.contacts} == {"radar:1", "radar:7"}


def test_a_plan_whose_turns_the_vehicle_cannot_fly_clear_is_not_uploaded():
    # The planner's detour swings 60 m north within 30 m of travel: fine for its samples, but a
    # fixed-wing at 20 m/s (41-m turns at 45 degrees of bank) overshoots into the obstacle.
    flight, vehicle, planner, clock = make()
    flight.handle(position(0.0, 100.0, vy=20.0))
    flight.handle(current(5))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "unflyable" and "would enter an obstacle" in rec.message
    assert vehicle.uploads == [] and len(vehicle.holds) == 1


def test_a_contact_seen_before_the_first_fix_is_planned_at_its_next_sighting():
    flight, vehicle, planner, clock = make()
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "no_position"
    flight.handle(position(0.0, 20.0, t_ms=500))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec is not None and rec.status == "verified"


def turning_at(turn_y: float, speed: float):
    """A re-planner whose route turns north at (0, turn_y), short of the contact at (0, 200), and
    passes its north side; its samples fly at `speed`."""
    def plan(start, avoid, time_limit=None, visited=frozenset()):
        route = plan_through([start[:2], (0.0, turn_y), (70.0, turn_y), (70.0, 300.0), (0.0, 300.0)])
        samples = tuple(dataclasses.replace(q, vx=0.0, vy=speed) for q in route.uavs[0].samples)
        return dataclasses.replace(route, uavs=(dataclasses.replace(route.uavs[0], samples=samples),))
    return plan


def flown_at_20(turn_y: float, speed: float, guidance: Guidance | None):
    flight, vehicle, _, _ = make()
    flight.replanner, flight.guidance = turning_at(turn_y, speed), guidance
    flight.handle(position(0.0, 40.0, vy=20.0))
    flight.handle(current(2))
    return flight.handle(radar(0.0, 200.0)), vehicle


def test_a_replan_the_autopilots_guidance_would_swing_into_the_contact_is_not_uploaded():
    # Its samples and a bank-limited pursuit clear the contact; ArduPlane's L1 guidance swings
    # wide of the turn at (0, 100), 56 m on at 20 m/s, into it.
    assert flown_at_20(100.0, 20.0, None)[0].status == "verified"
    rec, vehicle = flown_at_20(100.0, 20.0, Guidance.arduplane())
    assert rec.status == "unflyable" and "as the autopilot's guidance flies its items" in rec.message
    assert vehicle.uploads == []
    # a turn that leaves room for the swing is flown as before
    rec, vehicle = flown_at_20(80.0, 20.0, Guidance.arduplane())
    assert rec.status == "verified" and len(vehicle.uploads) == 1


def test_the_guidance_is_flown_from_the_vehicles_own_speed_before_upload_and_again_once_uploaded():
    # Before upload: the plan's samples fly 15 m/s, the vehicle 20. From the predicted start at its
    # own speed the guidance swings into the contact: refused, nothing uploaded.
    rec, vehicle = flown_at_20(100.0, 15.0, Guidance.arduplane())
    assert rec.status == "unflyable" and "as the autopilot's guidance flies its items" in rec.message
    assert vehicle.uploads == []

    # Once uploaded: planned at the vehicle's 15 m/s, but the fix that came in during the upload
    # says it sped up to 20. From there its guidance swings into the contact, so it holds instead.
    def flown(then, guidance):
        flight, vehicle, _, _ = make(vehicle_of=lambda clock: DriftingVehicle(clock, then))
        flight.replanner, flight.guidance = turning_at(100.0, 15.0), guidance
        flight.handle(position(0.0, 40.0, vy=15.0))
        flight.handle(current(2))
        return flight.handle(radar(0.0, 200.0)), vehicle

    rec, vehicle = flown(position(0.0, 55.0, vy=20.0, t_ms=500), Guidance.arduplane())
    assert rec.status == "stale" and "its guidance would fly its items" in rec.message
    assert len(vehicle.uploads) == 1 and len(vehicle.holds) == 1 and vehicle.current == []
    assert flown(position(0.0, 55.0, vy=20.0, t_ms=500), None)[0].status == "verified"  # pursuit sees nothing
    assert flown(position(0.0, 55.0, vy=15.0, t_ms=500), Guidance.arduplane())[0].status == "verified"


def test_the_second_uav_of_the_first_plan_is_followed_through_its_replans():
    # `gcs fly --uav uav2`: the vehicle flies the first plan's second path; a re-plan is for it alone
    from planning.plan import Sample, UavPath

    flight, vehicle, _, clock = make()
    other = UavPath(name="uav0", samples=tuple(Sample(t=3.0 * i, x=-500.0, y=y, vx=0.0, vy=10.0)
                                               for i, y in enumerate(range(0, 301, 30))))
    first = dataclasses.replace(flight.plan, uavs=(other, flight.plan.uavs[0]))
    flight.plan, flight.plans[0], flight.uav_index = first, first, 1
    flight.handle(position(0.0, 70.0))
    flight.handle(current(4))
    assert flight.remaining_path()[1] == (0.0, 90.0)  # its own path, not uav0's
    assert flight.handle(radar(0.0, 200.0)).status == "verified"
    assert len(flight.plan.uavs) == 1 and flight.flown_path() is flight.plan.uavs[0]
    clock.t += 1.0
    flight.handle(position(10.0, 90.0, t_ms=1000))  # telemetry on the new route goes on being followed
    flight.handle(current(3))
    assert flight.remaining_path()[0] == pytest.approx((10.0, 90.0), abs=0.01)
    assert flight.first_item_ahead() >= 2


def test_an_item_reached_during_the_upload_is_the_old_missions_not_the_new_plans_last():
    # ArduPlane reports items of the mission it flies while the new one arrives; the new plan has
    # four items, so read under its numbering, the old item 4 would end the flight at once.

    reached = mav.MAVLink_mission_item_reached_message(seq=4)
    flight, _, _, _ = make(vehicle_of=lambda clock: DriftingVehicle(clock, reached))
    flight.handle(position(0.0, 70.0))
    flight.handle(current(4))
    rec = flight.handle(radar(0.0, 200.0))
    assert rec.status == "verified" and len(flight.plan.uavs[0].samples) == 4
    assert 4 in flight.reached and not flight.complete
