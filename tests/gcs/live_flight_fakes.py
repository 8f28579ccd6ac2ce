"""The fakes a LiveFlight is driven by in tests: a manual clock, a vehicle port, a scripted planner,
and the messages a vehicle sends."""

import dataclasses

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.contacts import ContactTracker, Policy
from gcs.errors import GcsError
from gcs.flight import EventLog, LiveFlight, ReplanFailed, ReplanSettings
from missions.items import MissionSet, RawItem
from planning.geodesy import LocalFrame
from planning.plan import Plan, Sample, UavPath
from planning.safety import check_plan
from planning.site import Home

HOME = Home(lat=60.0, lon=10.0, alt=0.0)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


FRAME = LocalFrame(HOME.lat, HOME.lon, HOME.alt)


def to_local(lat: float, lon: float) -> tuple[float, float]:
    # The same frame the missions are read back in (missions/as_flown.py flies their items)
    return FRAME.point_to_local(lat, lon)


def to_global(x: float, y: float) -> tuple[float, float]:
    return FRAME.point_to_geodetic(x, y)


def plan_through(points: list[tuple[float, float]], dt: float = 3.0) -> Plan:
    samples = tuple(Sample(t=i * dt, x=x, y=y, vx=0.0, vy=5.0) for i, (x, y) in enumerate(points))
    return Plan(status="optimal", objective=1.0, bound=1.0, mip_gap=0.0, solve_time_s=0.1, dt=dt,
                home=HOME, altitude=100.0, uavs=(UavPath(name="uav1", samples=samples),), safe=True)


def convert(plan: Plan):
    samples = plan.uavs[0].samples
    at = [to_global(s.x, s.y) for s in samples]
    items = tuple(RawItem(seq=i + 1, frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=100.0)
                  for i, (lat, lon) in enumerate(at))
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
    lat, lon = to_global(x, y)
    return mav.MAVLink_global_position_int_message(
        time_boot_ms=t_ms, lat=round(lat * 1e7), lon=round(lon * 1e7), alt=100000,
        relative_alt=100000, vx=int(vx * 100), vy=int(vy * 100), vz=0, hdg=9000)


def current(seq: int):
    return mav.MAVLink_mission_current_message(seq=seq)


def radar(x: float, y: float, oid: int = 1):
    return mav.MAVLink_obstacle_distance_3d_message(
        time_boot_ms=0, sensor_type=mav.MAV_DISTANCE_SENSOR_RADAR, frame=mav.MAV_FRAME_LOCAL_NED,
        obstacle_id=oid, x=x, y=y, z=0.0, min_distance=0.0, max_distance=130.0)


def make(policy=Policy.REMEMBER, fail_upload=False, planner_fail=None, through=False, log=None,
         fallbacks=(), vehicle_of=None):
    """`vehicle_of`: the vehicle, made from the clock (default: a FakeVehicle)."""
    clock = Clock()
    plan = plan_through([(0.0, y) for y in range(0, 301, 30)])
    missions, index_map = convert(plan)
    vehicle = vehicle_of(clock) if vehicle_of is not None else FakeVehicle(clock, fail=fail_upload)
    planner = Planner(clock, fail=planner_fail, through=through)
    flight = LiveFlight(
        vehicle=vehicle, plan=plan, index_map=index_map, missions=missions, replanner=planner,
        fallbacks=fallbacks, to_global=to_global, converter=convert,
        safety=safety, tracker=ContactTracker(policy=policy), to_local=to_local,
        settings=ReplanSettings(clock_rate=1.0, contact_half_size=50.0, margin=10.0, lead_s=1.0),
        log=EventLog(log, clock), clock=clock,
    )
    return flight, vehicle, planner, clock


class DriftingVehicle(FakeVehicle):
    """Telemetry that arrived during the upload says the vehicle flew on further than predicted."""

    def __init__(self, clock: Clock, then) -> None:
        super().__init__(clock)
        self.then = then

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        self.inbox.append(self.then)
        return super().upload(missions, backup)


class TimedVehicle(FakeVehicle):
    def __init__(self, clock: Clock) -> None:
        super().__init__(clock)
        self.current_at: list[float] = []

    def set_current(self, seq: int) -> None:
        self.current_at.append(self.clock.t)
        super().set_current(seq)


def heartbeat(armed: bool, mode: int = 10):
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         flags, mode, mav.MAV_STATE_ACTIVE, 3)


def ending_in_a_landing(flight):
    last = flight.missions.mission[-1]
    land = dataclasses.replace(last, command=21, frame=3, param1=0.0, param2=0.0, param3=0.0, param4=0.0)
    flight.missions = dataclasses.replace(flight.missions, mission=(*flight.missions.mission[:-1], land))
    return land.seq
