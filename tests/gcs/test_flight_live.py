"""LiveFlight driven by fakes: a manual clock, a fake vehicle port, a scripted planner."""

import dataclasses
import json
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.contacts import Contact, ContactTracker, Policy, square
from gcs.errors import GcsError
from gcs.flight import EventLog, LiveFlight, ReplanFailed, ReplanSettings, Rung, follow
from gcs.flight.prediction import lead, start_state
from missions.items import MissionSet, RawItem
from planning.plan import Plan, Sample, UavPath, Visit
from planning.problem import G
from planning.safety import check_plan
from planning.site import Home

HOME = Home(lat=60.0, lon=10.0, alt=0.0)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def to_local(lat: float, lon: float) -> tuple[float, float]:
    # A flat stand-in: 1e-5 degree = 1 m. Geodesy has its own tests.
    return ((lat - 60.0) * 1e5, (lon - 10.0) * 1e5)


def plan_through(points: list[tuple[float, float]], dt: float = 3.0) -> Plan:
    samples = tuple(Sample(t=i * dt, x=x, y=y, vx=0.0, vy=5.0) for i, (x, y) in enumerate(points))
    return Plan(status="optimal", objective=1.0, bound=1.0, mip_gap=0.0, solve_time_s=0.1, dt=dt,
                home=HOME, altitude=100.0, uavs=(UavPath(name="uav1", samples=samples),), safe=True)


def convert(plan: Plan):
    samples = plan.uavs[0].samples
    items = tuple(RawItem(seq=i + 1, frame=6, command=16, x=int((60 + s.x / 1e5) * 1e7),
                          y=int((10 + s.y / 1e5) * 1e7), z=100.0) for i, s in enumerate(samples))
    return MissionSet(mission=items), {i + 1: i for i in range(len(samples))}


def safety(plan, polygons):
    report = check_plan(plan, polygons)
    return None if report.safe else report.summary()


class FakeVehicle:
    name = "uav1"
    received_at = None  # every message is read as it comes

    def __init__(self, clock: Clock, upload_s: float = 0.3, fail: bool = False):
        self.clock, self.upload_s, self.fail = clock, upload_s, fail
        self.uploads: list[MissionSet] = []
        self.backups: list[MissionSet | None] = []
        self.current: list[int] = []
        self.inbox: list = []
        self.holds: list = []
        self.modes: list[str] = []

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        self.backups.append(backup)
        self.clock.t += self.upload_s
        if self.fail:
            raise GcsError("verification failed after 5 retries; previous mission restored")
        self.uploads.append(missions)
        return self.upload_s

    def set_current(self, seq: int) -> None:
        self.current.append(seq)

    def hold(self, hold, lat, lon, alt, radius) -> None:
        self.holds.append((hold, lat, lon, alt, radius))

    def set_mode(self, mode: str) -> None:
        self.modes.append(mode)

    def recv(self, timeout: float):
        if self.inbox:
            return self.inbox.pop(0)
        self.clock.t += timeout
        return None


class Planner:
    """Detours north of everything it is asked to avoid; or fails, as scripted."""

    def __init__(self, clock: Clock, fail: ReplanFailed | None = None, through: bool = False):
        self.clock, self.fail, self.through = clock, fail, through
        self.calls: list[tuple] = []
        self.visited: list[frozenset[int]] = []

    def __call__(self, start, avoid, time_limit=None, visited=frozenset()):
        self.calls.append((start, list(avoid)))
        self.visited.append(visited)
        self.clock.t += 0.2
        if self.fail:
            raise self.fail
        x0, y0 = start[0], start[1]
        if self.through:
            return plan_through([(x0, y0), (0.0, 300.0)])
        north = max(max(p[0] for p in poly) for poly in avoid) + 10.0
        return plan_through([(x0, y0), (north, y0 + 30), (north, 300.0), (0.0, 300.0)])


def position(x: float, y: float, vx: float = 0.0, vy: float = 10.0, t_ms: int = 0):
    return mav.MAVLink_global_position_int_message(
        time_boot_ms=t_ms, lat=int((60 + x / 1e5) * 1e7), lon=int((10 + y / 1e5) * 1e7), alt=100000,
        relative_alt=100000, vx=int(vx * 100), vy=int(vy * 100), vz=0, hdg=9000)


def current(seq: int):
    return mav.MAVLink_mission_current_message(seq=seq)


def radar(x: float, y: float, oid: int = 1):
    return mav.MAVLink_obstacle_distance_3d_message(
        time_boot_ms=0, sensor_type=mav.MAV_DISTANCE_SENSOR_RADAR, frame=mav.MAV_FRAME_LOCAL_NED,
        obstacle_id=oid, x=x, y=y, z=0.0, min_distance=0.0, max_distance=130.0)


def make(policy=Policy.REMEMBER, fail_upload=False, planner_fail=None, through=False, log=None,
         fallbacks=()):
    clock = Clock()
    plan = plan_through([(0.0, y) for y in range(0, 301, 30)])
    missions, index_map = convert(plan)
    vehicle = FakeVehicle(clock, fail=fail_upload)
    planner = Planner(clock, fail=planner_fail, through=through)
    flight = LiveFlight(
        vehicle=vehicle, plan=plan, index_map=index_map, missions=missions, replanner=planner,
        fallbacks=fallbacks, to_global=lambda x, y: (60 + x / 1e5, 10 + y / 1e5), converter=convert,
        safety=safety, tracker=ContactTracker(policy=policy), to_local=to_local,
        settings=ReplanSettings(clock_rate=1.0, contact_half_size=50.0, margin=10.0, lead_s=1.0),
        log=EventLog(log, clock), clock=clock,
    )
    return flight, vehicle, planner, clock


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
    assert start == pytest.approx((0.0, 80.0, 0.0, 10.0))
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


def test_follow_stops_when_the_plans_last_item_is_reached():
    flight, vehicle, _, _ = make()
    vehicle.inbox = [position(0.0, 290.0), mav.MAVLink_mission_item_reached_message(seq=11)]
    assert follow(flight, timeout_s=5.0)
    assert flight.complete and flight.log.events[-1]["type"] == "complete"


def test_follow_gives_up_after_its_timeout():
    flight, _, _, clock = make()
    t0 = clock.t
    assert not follow(flight, timeout_s=2.0)
    assert clock.t - t0 == pytest.approx(2.0, abs=0.3)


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


def test_a_plan_ending_in_a_loiter_is_complete_once_the_vehicle_circles_there():
    flight, _, _, _ = make()
    last = flight.missions.mission[-1]
    flight.missions = MissionSet(mission=(*flight.missions.mission[:-1],
                                          RawItem(seq=last.seq, frame=6, command=17, param3=60.0,
                                                  x=last.x, y=last.y, z=100.0)))
    flight.handle(mav.MAVLink_mission_current_message(seq=11, total=12, mission_state=3, mission_mode=1))
    flight.handle(position(0.0, 150.0))
    assert not flight.complete  # on the last leg, far from the loiter
    flight.handle(position(60.0, 300.0))
    assert flight.complete and "loitering" in flight.log.events[-1]["why"]


def test_a_contact_with_a_reported_size_is_planned_at_that_size():
    flight, _, planner, _ = make()
    flight.handle(position(0.0, 70.0))
    sized = mav.MAVLink_obstacle_distance_3d_message(
        time_boot_ms=0, sensor_type=mav.MAV_DISTANCE_SENSOR_RADAR, frame=mav.MAV_FRAME_LOCAL_NED,
        obstacle_id=4, x=0.0, y=200.0, z=0.0, min_distance=30.0, max_distance=130.0)
    assert flight.handle(sized).status == "verified"
    assert planner.calls[0][1] == [((-40.0, 160.0), (40.0, 160.0), (40.0, 240.0), (-40.0, 240.0))]


def test_mode_changes_the_vehicle_reports_are_logged_once_each():
    flight, _, _, _ = make()
    plane, ardupilot = mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    auto = mav.MAVLink_heartbeat_message(plane, ardupilot, 1, 10, 4, 3)
    rtl = mav.MAVLink_heartbeat_message(plane, ardupilot, 1, 11, 4, 3)
    for msg in (auto, auto, rtl):
        flight.handle(msg)
    assert [(e["mode"], e["source"]) for e in flight.log.events if e["type"] == "mode"] == [
        ("AUTO", "vehicle"), ("RTL", "vehicle")]


def test_a_start_inside_the_margin_shrinks_that_margin_but_never_the_obstacle():
    flight, _, planner, _ = make()
    flight.handle(position(0.0, 144.0))  # 6 m from the square's edge at y = 150 (margin 10)
    flight.settings = ReplanSettings(clock_rate=1.0, contact_half_size=50.0, margin=10.0, lead_s=0.0)
    flight.handle(radar(0.0, 200.0))
    got = [c for p in planner.calls[0][1][0] for c in p]
    assert got == pytest.approx([c for p in square((0.0, 200.0), 55.0) for c in p])  # 1 m of 6 left


# ---- the fallback ladder ---------------------------------------------------------------------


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
    assert (lat, lon) == (60 + hold.centre[0] / 1e5, 10 + hold.centre[1] / 1e5)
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
    import dataclasses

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
        flight.expected_upload_s = upload_s
        flight.handle(position(0.0, 70.0))
        flight.handle(radar(0.0, 200.0))
        starts.append(planner.calls[0][0][1])
    assert starts == [pytest.approx(80.0, abs=0.5), pytest.approx(100.0, abs=0.5)]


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
    flight.expected_upload_s = 4.6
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
    flight.expected_upload_s = 0.3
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
    flight.expected_upload_s = 2.0
    flight.handle(position(0.0, 0.0, vy=20.0))
    flight.handle(current(1))
    rec = flight.handle(radar(0.0, 200.0))
    assert len(planner.calls) == 1 and second.calls == []
    assert rec.status == "escaped" and len(vehicle.holds) == 1 and vehicle.holds[0][0].clear


class DriftingVehicle(FakeVehicle):
    """Telemetry that arrived during the upload says the vehicle flew on further than predicted."""

    def __init__(self, clock: Clock, then) -> None:
        super().__init__(clock)
        self.then = then

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        self.inbox.append(self.then)
        return super().upload(missions, backup)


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


def test_a_vehicle_on_its_way_to_the_hold_is_predicted_flying_towards_it():
    flight, vehicle, planner, clock = make(planner_fail=ReplanFailed("infeasible", "horizon too short"))
    flight.handle(position(0.0, 60.0, vy=20.0))
    flight.handle(current(4))
    flight.handle(radar(0.0, 200.0))
    assert flight.holding is not None
    cx, cy = flight.holding.centre
    tries = len(planner.calls)
    clock.t += 2.5
    far = (cx + 200.0, cy)  # 200 m north of the centre of a 60-m circle, flying south: not on it yet
    flight.handle(position(*far, vx=-20.0, vy=0.0, t_ms=round((clock.t - 100.0) * 1000)))
    assert len(planner.calls) == tries  # no re-plan from the hold before the vehicle circles
    x, y, vx, vy = start_state(flight, lead_s=1.0)
    assert math.dist((x, y), (cx, cy)) == pytest.approx(180.0, abs=1.0)  # 1 s at 20 m/s closer
    assert vx == pytest.approx(-20.0, abs=0.5)


class TimedVehicle(FakeVehicle):
    def __init__(self, clock: Clock) -> None:
        super().__init__(clock)
        self.current_at: list[float] = []

    def set_current(self, seq: int) -> None:
        self.current_at.append(self.clock.t)
        super().set_current(seq)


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
    cx, cy = flight.holding.centre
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


def _heartbeat(armed: bool, mode: int = 10):
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         flags, mode, mav.MAV_STATE_ACTIVE, 3)


def _ending_in_a_landing(flight):
    last = flight.missions.mission[-1]
    land = dataclasses.replace(last, command=21, frame=3, param1=0.0, param2=0.0, param3=0.0, param4=0.0)
    flight.missions = dataclasses.replace(flight.missions, mission=(*flight.missions.mission[:-1], land))
    return land.seq


def test_a_landing_ends_the_flight_when_the_vehicle_disarms_on_it():
    """ArduPlane never reports its landing item reached nor the mission complete: it lands, disarms
    and stays on the item (seen on ArduPlane 4.7 SITL)."""
    flight, *_ = make()
    land = _ending_in_a_landing(flight)
    flight.handle(_heartbeat(armed=False))  # on the ground before the flight
    flight.handle(_heartbeat(armed=True))
    flight.handle(current(land))
    assert not flight.complete  # still descending
    flight.handle(_heartbeat(armed=False))
    assert flight.complete and flight.armed is False


def test_a_disarm_anywhere_but_the_landing_is_not_the_end():
    flight, *_ = make()
    _ending_in_a_landing(flight)
    flight.handle(_heartbeat(armed=True))
    flight.handle(current(3))
    flight.handle(_heartbeat(armed=False))
    assert not flight.complete


def test_a_ground_stations_heartbeat_says_nothing_about_the_vehicle():
    flight, *_ = make()
    land = _ending_in_a_landing(flight)
    flight.handle(_heartbeat(armed=True))
    flight.handle(current(land))
    flight.handle(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    assert not flight.complete and flight.armed is True


def test_a_position_at_0_0_before_the_ekf_has_an_origin_is_no_fix():
    flight, _vehicle, _planner, _clock = make()
    for lat, lon in ((0, 0), (-44, 2197)):  # ArduPlane's first reports, before GPS and origin
        flight.handle(mav.MAVLink_global_position_int_message(
            time_boot_ms=500, lat=lat, lon=lon, alt=0, relative_alt=0, vx=0, vy=0, vz=0, hdg=0))
    assert flight.pose is None and flight.track == [] and flight.vehicle_time_s is None
    flight.handle(position(0.0, 30.0, t_ms=1000))
    assert flight.pose is not None and abs(flight.pose.y - 30.0) < 1.0 and len(flight.track) == 1


def test_leaving_auto_on_its_own_before_the_end_stops_the_flight_with_the_reason():
    """PX4's geofence failsafe switched a take-off to LOITER (seen on PX4 SITL): waiting for the
    plan's end would wait for the whole timeout."""
    flight, *_ = make()
    flight.handle(_heartbeat(armed=True, mode=10))  # AUTO
    flight.handle(current(2))
    flight.handle(mav.MAVLink_statustext_message(severity=4, text=b"Geofence breached"))
    flight.handle(_heartbeat(armed=True, mode=11))  # RTL
    assert flight.stuck is not None and "left AUTO for RTL on its own at item 2" in flight.stuck
    assert "Geofence breached" in flight.stuck
    assert any(e["type"] == "stuck" for e in flight.log.events)


def test_leaving_auto_at_the_plans_last_item_or_for_our_own_hold_is_not_a_failsafe():
    flight, *_ = make()
    flight.handle(_heartbeat(armed=True, mode=10))
    flight.handle(current(max(flight.index_map)))  # ArduPlane's closing RTL item comes next
    flight.handle(_heartbeat(armed=True, mode=11))
    assert flight.stuck is None
    flight, *_ = make()
    flight.handle(_heartbeat(armed=True, mode=10))
    flight.handle(current(1))
    flight.holding = object()  # a hold of ours, commanded: GUIDED is expected
    flight.handle(_heartbeat(armed=True, mode=15))
    assert flight.stuck is None
