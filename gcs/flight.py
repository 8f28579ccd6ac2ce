"""Flying a plan: telemetry in, radar contacts in, re-plans out (thesis 4.2-4.3, fig. 4.8).

`LiveFlight` follows one vehicle flying its verified mission. Each radar contact goes through the
tracker (new? moved?) and the conflict test against the path still to be flown; only a contact that
is news *and* in the way triggers a re-plan: the receding-horizon MILP from the vehicle's state a
little ahead in time (it keeps flying while we plan), with every active contact enlarged by the
safety margin. The new remaining mission is uploaded transactionally and the current item set to
the first one ahead of the vehicle; until that upload is verified the old mission stays on the
vehicle and stays the one we track. Latency is measured from the contact's arrival to the verified
upload and logged with every re-plan.

When that re-plan is not verified (infeasible, no solution in time, unsafe, unflyable, upload
refused) the vehicle must not fly on into the contact. A ladder follows, each rung logged with its
reason: a geometric detour (visibility graph, wide margin, entered by a turn the vehicle can fly),
then the MILP again with the autopilot's full bank and a metre of margin while there is time
before the vehicle reaches the contact; then a hold without any upload -- a loiter clear of every known
obstacle (MAV_CMD_DO_REPOSITION in GUIDED) or RTL when the way home is clear -- with the operator
told in a sentence, and re-plans from the hold until one is verified and AUTO resumes. Every plan
is also flown through a bank-limited model of the autopilot's guidance before upload, since clear
samples do not make clear turns. Timing policies run on the vehicle's clock (time_boot_ms).

Everything that touches the world is injected (vehicle port, planner, converter, geodesy, clock),
so this module is driven in unit tests by fakes and in the CLI by the real link.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Protocol

from pymavlink import mavutil

from gcs import commands_mav
from gcs.contacts import (
    Contact,
    ContactError,
    ContactTracker,
    ToLocal,
    VehiclePose,
    conflicts,
    decode_adsb_vehicle,
    decode_obstacle_distance_3d,
    square,
)
from gcs.errors import GcsError
from gcs.fallback import G, Hold, choose_hold, flown_conflict, fly_towards, predict_on_circle, time_to_entry
from gcs.inflight import keep_flown_prefix
from gcs.link import Link
from gcs.transfer.native_backend import NativeBackend
from gcs.transfer.session import TransactionalUpload
from missions.items import MissionSet
from planning.plan import Plan

State = tuple[float, float, float, float]  # x, y, vx, vy in the local frame
Polygon = tuple[tuple[float, float], ...]

MISSION_STATE_COMPLETE = 5  # MAVLink MISSION_STATE enum
KEPT = "the vehicle stays on its previous verified mission"
UPLOAD_FAILURES = ("upload_failed", "upload_failed_unknown")
LOITER_COMMANDS = (17, 18, 19, 31)  # MAV_CMD_NAV_LOITER_UNLIM, _TURNS, _TIME, _TO_ALT
MAV_CMD_NAV_TAKEOFF = 22


class FlightError(GcsError):
    """The flight could not go on (a verified mission is still on the vehicle unless said otherwise)."""


class ReplanFailed(Exception):
    """The planner found no usable plan; `reason` says why (e.g. which constraint family)."""

    def __init__(self, status: str, reason: str):
        super().__init__(reason)
        self.status = status
        self.reason = reason


class VehiclePort(Protocol):
    """What a flight needs from one vehicle; the real one wraps gcs.link and gcs.transfer."""

    name: str

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        """Upload transactionally and verify; return seconds taken. Raise GcsError if unverified
        (the session has then restored or kept the previous mission). `backup`: what the vehicle is
        known to hold (verified by us), so it need not be read back first."""
        ...

    def set_current(self, seq: int) -> None: ...

    def hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        """Make the vehicle hold now without a mission upload: loiter at (lat, lon) in GUIDED
        (MAV_CMD_DO_REPOSITION) or RTL, as `hold.kind` says. GcsError if it refuses."""
        ...

    def set_mode(self, mode: str) -> None: ...

    def recv(self, timeout: float) -> Any | None:
        """Next message from the vehicle (pymavlink message) or None on timeout."""
        ...


class Replanner(Protocol):
    """(start state, polygons to avoid, wall-time limit s, scenario waypoints already flown past)
    -> Plan whose first sample is `start`, or ReplanFailed."""

    def __call__(self, start: State, avoid: Sequence[Polygon], time_limit: float | None = None,
                 visited: frozenset[int] = frozenset()) -> Plan: ...
# Plan -> (missions, mission seq -> plan sample index)
Converter = Callable[[Plan], tuple[MissionSet, Mapping[int, int]]]
# (plan, true polygons) -> None, or a sentence saying why the plan is unsafe
SafetyCheck = Callable[[Plan, Sequence[Polygon]], str | None]
# (local x, y) -> (lat, lon)
ToGlobal = Callable[[float, float], tuple[float, float]]


@dataclass(frozen=True, kw_only=True)
class Rung:
    """One step of the re-plan ladder: a planner, the margin it plans with, its time cap (wall s)."""

    name: str
    planner: Replanner
    margin: float | None = None  # None: the settings' margin
    time_cap_s: float = 0.4
    quick: bool = False  # takes milliseconds: tried even when the deadline has passed, before a hold
    from_hold: bool = False  # only tried from a hold, where the vehicle waits safely for a slow planner


class EventLog:
    """JSON lines: one object per event, `t` in seconds since the flight log was opened."""

    def __init__(self, path: str | Path | None, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self._t0 = clock()
        self._fh: IO[str] | None = open(path, "w", encoding="utf-8") if path else None  # noqa: SIM115
        self.events: list[dict[str, Any]] = []

    def write(self, type_: str, **fields: Any) -> dict[str, Any]:
        ev = {"t": round(self._clock() - self._t0, 4), "type": type_, **fields}
        self.events.append(ev)
        if self._fh:
            self._fh.write(json.dumps(ev) + "\n")
            self._fh.flush()
        return ev

    def close(self) -> None:
        if self._fh:
            self._fh.close()
            self._fh = None


@dataclass(frozen=True, kw_only=True)
class ReplanSettings:
    enabled: bool = True
    contact_half_size: float = 50.0  # m, for a contact without a size (thesis 3.9: 100-m squares)
    # m added around each contact for planning (tracking error, wing span): at 5 m the simulated
    # ArduPlane's tracking entered 2 of 48 bench fields by up to 4 m; 8 m kept every rerun clear.
    margin: float = 8.0
    lead_s: float = 0.3  # wall seconds a first re-plan is expected to take (later: as measured)
    max_lead_s: float = 4.0  # vehicle seconds; beyond this a prediction is a guess
    retry_after_s: float = 2.0  # vehicle seconds before a failed re-plan (or a hold) is tried again
    budget_s: float = 0.8  # wall seconds the whole ladder may plan for one contact (latency goal 1 s)
    reserve_s: float = 1.5  # vehicle seconds before entering a contact by which a hold must be flown
    loiter_radius: float = 60.0  # m, the autopilot's loiter radius (ArduPlane WP_LOITER_RAD)
    max_bank_deg: float = 45.0  # the autopilot's bank limit (ArduPlane ROLL_LIMIT_DEG): hold turns
    loiter_ccw: bool = False  # the autopilot can be told to loiter counter-clockwise
    max_resumes: int = 8  # failed re-plans from a hold before the flight is left holding
    clock_rate: float | None = None  # vehicle s per wall s if known (1: a real vehicle); else measured


@dataclass(kw_only=True)
class ReplanRecord:
    contact: Contact
    vehicle_at: tuple[float, float]  # where the vehicle was when the contact arrived
    status: str  # "verified" | "infeasible" | "unsafe" | "upload_failed" | ...
    latency_s: float
    plan_time_s: float
    message: str = ""
    plan: Plan | None = None
    rung: str = "milp"  # which step of the ladder
    resume: bool = False  # a re-plan from a hold (latency counted from the attempt, not the contact)


@dataclass(kw_only=True)
class LiveFlight:
    """Follow one vehicle on a verified mission and re-plan on contacts that conflict with it."""

    vehicle: VehiclePort
    plan: Plan  # the plan behind the mission now verified on the vehicle
    index_map: Mapping[int, int]  # its mission seq -> plan sample
    missions: MissionSet
    replanner: Replanner
    fallbacks: Sequence[Rung] = ()  # tried in order when the replanner's plan is not verified
    converter: Converter
    safety: SafetyCheck
    tracker: ContactTracker
    to_local: ToLocal
    to_global: ToGlobal | None = None  # needed for a hold at a point
    settings: ReplanSettings = field(default_factory=ReplanSettings)
    log: EventLog = field(default_factory=lambda: EventLog(None))
    say: Callable[[str], None] = field(default=lambda _text: None)  # one sentence for the operator
    clock: Callable[[], float] = time.monotonic
    known_polygons: Sequence[Polygon] = ()  # a-priori obstacles, always avoided
    uav_index: int = 0
    in_place: bool = False  # the autopilot overwrites items as they arrive (ArduPilot): gcs/inflight.py
    visited_waypoints: set[int] = field(default_factory=set)  # scenario waypoint ids already flown past

    pose: VehiclePose | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    current_seq: int = 0
    reached: set[int] = field(default_factory=set)
    complete: bool = False
    track: list[tuple[float, float]] = field(default_factory=list)
    replans: list[ReplanRecord] = field(default_factory=list)
    contacts: list[tuple[Contact, tuple[float, float]]] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)  # every verified plan, in order
    mode: str | None = None  # as the vehicle's HEARTBEAT says
    vehicle_time_s: float | None = None  # the vehicle's clock (time_boot_ms) at the last fix
    complete_vehicle_time_s: float | None = None
    _rate: float | None = None  # vehicle seconds per wall second (SITL speed-up; 1 for real)
    _last_fix: tuple[float, float] | None = None  # (wall, vehicle time)
    _fix_wall: float | None = None  # wall time of the last position
    _draining: bool = False
    _lead_s: float | None = None
    _unresolved: dict[str, float] = field(default_factory=dict)  # contact id -> vehicle time of failure
    _first_conflict: dict[str, float] = field(default_factory=dict)  # contact id -> wall time in the way
    holding: Hold | None = None  # the hold commanded because no re-plan was verified in time
    hold_contact: Contact | None = None
    stuck: str | None = None  # why the flight was left holding (no more re-plans are tried)
    _hold_tries: int = 0
    _hold_last: float = -math.inf  # vehicle time of the last re-plan from the hold

    def __post_init__(self) -> None:
        self.plans.append(self.plan)

    # ---- telemetry ------------------------------------------------------------------------

    def handle(self, msg: Any) -> ReplanRecord | None:
        """Take one message from the vehicle; returns the re-plan it caused, if any."""
        kind = msg.get_type()
        now = self.clock()
        if kind == "GLOBAL_POSITION_INT":
            self._on_position(msg, now)
            self._check_loiter_end()
            if self.holding is not None and self.stuck is None and not self._draining:
                return self._resume()
        elif kind == "MISSION_CURRENT":
            if msg.seq != self.current_seq:
                self.current_seq = int(msg.seq)
                self.log.write("progress", uav=self.vehicle.name, current=self.current_seq)
            if getattr(msg, "mission_state", 0) == MISSION_STATE_COMPLETE:
                self._finish("mission_state complete")
            elif self.index_map and self.current_seq > max(self.index_map):
                # Past the plan's last item (e.g. on the closing RTL): the plan is flown, even if
                # the MISSION_ITEM_REACHED for that item was lost on the link.
                self._finish(f"current item {self.current_seq} is past the plan's last")
        elif kind == "MISSION_ITEM_REACHED":
            seq = int(msg.seq)
            if seq not in self.reached:
                self.reached.add(seq)
                self.log.write("reached", uav=self.vehicle.name, seq=seq)
            if self.index_map and seq >= max(self.index_map):
                self._finish(f"reached item {seq}, the plan's last")
        elif kind == "OBSTACLE_DISTANCE_3D":
            try:
                c = decode_obstacle_distance_3d(msg, now, self.pose)
            except ContactError as exc:
                self.log.write("contact_error", message=str(exc))
                return None
            return self.on_contact(c)
        elif kind == "ADSB_VEHICLE":
            return self.on_contact(decode_adsb_vehicle(msg, now, self.to_local))
        elif kind == "HEARTBEAT":
            mode = mavutil.mode_string_v10(msg)
            if mode != self.mode:
                self.mode = mode
                self.log.write("mode", uav=self.vehicle.name, mode=mode, source="vehicle")
        return None

    def _on_position(self, msg: Any, now: float) -> None:
        x, y = self.to_local(msg.lat / 1e7, msg.lon / 1e7)
        vx, vy = msg.vx / 100.0, msg.vy / 100.0
        if math.hypot(vx, vy) > 0.5:
            heading = math.atan2(vy, vx)
        else:
            heading = self.pose.heading_rad if self.pose else 0.0
        self.pose = VehiclePose(x=x, y=y, heading_rad=heading)
        self.velocity = (vx, vy)
        self.track.append((x, y))
        self._fix_wall = now
        vt = msg.time_boot_ms / 1000.0
        self.vehicle_time_s = vt
        if self._last_fix is not None:
            dw, dv = now - self._last_fix[0], vt - self._last_fix[1]
            if dw > 0.05 and dv > 0:
                r = dv / dw
                self._rate = r if self._rate is None else 0.8 * self._rate + 0.2 * r
        if self._last_fix is None or now - self._last_fix[0] > 0.05:
            self._last_fix = (now, vt)

    def _check_loiter_end(self) -> None:
        """A plan ending in a loiter is flown once the vehicle circles there (a loiter without end
        is never reported reached)."""
        if not self.index_map or self.pose is None or self.current_seq != max(self.index_map):
            return
        item = next((i for i in self.missions.mission if i.seq == self.current_seq), None)
        if item is None or item.command not in LOITER_COMMANDS:
            return
        k = self.index_map[self.current_seq]
        s = self.plan.uavs[self.uav_index].samples[k]
        radius = abs(item.param2 if item.command == 31 else item.param3) or 60.0
        if math.dist((self.pose.x, self.pose.y), (s.x, s.y)) <= 1.5 * radius + 10.0:
            self._finish(f"loitering at item {self.current_seq}, the plan's last")

    def _clock_rate(self) -> float:
        return self._rate or self.settings.clock_rate or 1.0

    def vehicle_now(self) -> float:
        """The vehicle's clock now: its last fix's time_boot_ms, run on at the measured rate. Every
        policy that depends on time uses it, so a simulator's speed-up changes nothing. Before the
        first fix there is no vehicle clock: 0."""
        if self.vehicle_time_s is None or self._last_fix is None:
            return 0.0
        return self.vehicle_time_s + (self.clock() - self._last_fix[0]) * self._clock_rate()

    def _finish(self, why: str) -> None:
        if self.holding is not None:
            return  # the mission is paused while the vehicle holds; its items say nothing
        if not self.complete:
            self.complete = True
            self.complete_vehicle_time_s = self.vehicle_time_s
            self.log.write("complete", uav=self.vehicle.name, why=why, vehicle_time_s=self.vehicle_time_s)

    # ---- path and contacts ----------------------------------------------------------------

    def remaining_path(self) -> list[tuple[float, float]]:
        """What the vehicle will fly: from where it is straight to its current item, then the plan's
        samples from there on (the thinned items lie on them)."""
        samples = self.plan.uavs[self.uav_index].samples
        mapped = sorted(s for s in self.index_map if s >= self.current_seq)
        first = self.index_map[mapped[0]] if mapped else len(samples) - 1
        pts = [(s.x, s.y) for s in samples[first:]]
        if self.pose is not None:
            pts.insert(0, (self.pose.x, self.pose.y))
        return pts

    def _half(self, c: Contact) -> float:
        """The contact's own size when its sensor reports one, else the configured default."""
        return c.half_size if c.half_size is not None else self.settings.contact_half_size

    def on_contact(self, c: Contact) -> ReplanRecord | None:
        event = self.tracker.observe(c, at=self.vehicle_now())
        where = (self.pose.x, self.pose.y) if self.pose else (math.nan, math.nan)
        seen_from = list(where) if self.pose else None  # JSON has no NaN
        retry = (event is None and c.id in self._unresolved
                 and self.vehicle_now() - self._unresolved[c.id] >= self.settings.retry_after_s)
        if event is None and not retry:
            return None
        if event == "new" and all(k.id != c.id for k, _ in self.contacts):
            self.contacts.append((c, where))
        # In the way: the path comes within half the safety margin of the obstacle. A re-planned
        # path keeps the whole margin, so it does not count as in the way of the same contact.
        if self.holding is not None:
            # Holding: the contact is remembered for the re-plan from the hold; it only matters now
            # if it is in the way of the hold itself.
            in_way = conflicts(square(c.position, self._half(c) + self.settings.margin / 2),
                               self._hold_ring())
            self.log.write("contact", uav=self.vehicle.name, id=c.id, contact=[c.x, c.y],
                           event=event or "retry", conflict=in_way, vehicle=seen_from, holding=True)
            if in_way and self.stuck is None:
                self._hold(c, "a new contact is in the way of the hold")
            return None
        in_way = conflicts(self._way_region(c), self.remaining_path())
        self.log.write("contact", uav=self.vehicle.name, id=c.id, contact=[c.x, c.y], event=event or "retry",
                       conflict=in_way, vehicle=seen_from)
        if self._draining:
            return None  # seen and remembered: the re-plan about to run avoids it too
        if not (in_way and self.settings.enabled) or self.complete:
            self._unresolved.pop(c.id, None)
            return None
        self._first_conflict.setdefault(c.id, c.t)
        self._drain()
        rec = self._replan(c, where)
        if rec.status == "verified" or self.holding is not None:
            self._unresolved.pop(c.id, None)
            self._first_conflict.pop(c.id, None)
        else:
            # Still in the way of the mission the vehicle flies: try again on a later sighting (at
            # once if there was no fix yet: then there is no vehicle clock to wait by either).
            self._unresolved[c.id] = self.vehicle_now() if rec.status != "no_position" else -math.inf
        return rec

    def _drain(self, limit: int = 64) -> None:
        """Take what the vehicle already sent before planning: the latest fix, and every contact
        of the same radar sweep, so one re-plan starts from fresh telemetry and avoids them all."""
        self._draining = True
        try:
            for _ in range(limit):
                msg = self.vehicle.recv(0.0)
                if msg is None:
                    break
                self.handle(msg)
        finally:
            self._draining = False

    def _way_region(self, c: Contact) -> Polygon:
        """In the way: the path comes within half the safety margin of the obstacle. A re-planned
        path keeps the whole margin, so it does not count as in the way of the same contact."""
        return square(c.position, self._half(c) + self.settings.margin / 2)

    def _hold_ring(self) -> list[tuple[float, float]]:
        assert self.holding is not None
        cx, cy = self.holding.centre
        r = self.settings.loiter_radius
        return [(cx + r * math.cos(a / 16 * math.pi), cy + r * math.sin(a / 16 * math.pi)) for a in range(33)]

    def _avoid_square(self, k: Contact, start: State, margin: float | None = None) -> Polygon:
        """The contact enlarged by the margin, unless the vehicle will already be inside that margin:
        then only as much of it as leaves the start outside (never less than the obstacle itself,
        so a start inside the true obstacle still fails)."""
        want = self.settings.margin if margin is None else margin
        half = self._half(k)
        gap = max(abs(start[0] - k.x), abs(start[1] - k.y)) - half  # Chebyshev: squares
        margin = want if gap > want else max(0.0, gap - 1.0)
        return square(k.position, half + margin)

    def _lead(self) -> float:
        """Vehicle seconds a re-plan is expected to take, so it starts where the vehicle will be."""
        lead = self._lead_s if self._lead_s is not None else self.settings.lead_s * self._clock_rate()
        return min(lead, self.settings.max_lead_s)

    def _start_state(self, lead: float | None = None) -> State:
        """Where the vehicle will be after the expected latency (vehicle seconds): flying its path
        (or its hold circle) from its present position, heading and speed, as a fixed-wing does --
        turning towards its next item no faster than its bank limit allows. So a vehicle heading
        away from the path (just after take-off, or swinging wide of a corner) is predicted where it
        really goes, not on the path."""
        assert self.pose is not None
        lead = self._lead() if lead is None else lead
        if self._fix_wall is not None:
            # The last fix is older than now when messages queued behind a re-plan: fly that too.
            stale = max(0.0, self.clock() - self._fix_wall) * self._clock_rate()
            lead = min(lead + stale, self.settings.max_lead_s)
        if self.holding is not None:
            return predict_on_circle((self.pose.x, self.pose.y), self.velocity, self.holding.centre, lead)
        samples = self.plan.uavs[self.uav_index].samples
        seq = self._first_item_ahead()
        k = self.index_map.get(seq, len(samples) - 1)
        targets = [(q.x, q.y) for q in samples[k:]]
        item = next((i for i in self.missions.mission if i.seq == self.current_seq), None)
        if item is not None and item.command == MAV_CMD_NAV_TAKEOFF:
            targets = []  # a take-off climbs straight ahead until its altitude, turning for nothing
        return fly_towards((self.pose.x, self.pose.y), self.velocity, targets, lead,
                           max_bank_deg=self.settings.max_bank_deg)

    def _time_to_conflict(self, active: Sequence[Contact]) -> float:
        """Vehicle seconds from now until the path flown enters any active contact's in-the-way
        region (the vehicle flew on since its last fix, while we planned)."""
        speed = max(math.hypot(*self.velocity), 1.0)
        path = self.remaining_path()
        ttc = min((time_to_entry(path, self._way_region(k), speed) for k in active), default=math.inf)
        if self._fix_wall is None:
            return ttc
        return ttc - (self.clock() - self._fix_wall) * self._clock_rate()

    def _replan(self, c: Contact, where: tuple[float, float], *, resume: bool = False) -> ReplanRecord:
        """The ladder: the MILP re-plan, then each fallback rung while there is time, each plan
        checked, uploaded and verified like the first; if none is verified before the vehicle would
        reach the contact, hold (`_hold`). Every step is logged with its reason."""
        t0 = self.clock() if resume else c.t
        if self.pose is None:
            return self._record(c, where, "no_position", t0, 0.0, "no vehicle position yet; not re-planned")
        if self._rate is None and self.settings.clock_rate is None:
            # One fix gives no clock rate (a simulator may run faster than the wall), and the start
            # state predicted without it could be far off: wait for the next fix and sighting.
            return self._record(c, where, "no_position", t0, 0.0,
                                "one vehicle position so far, not enough to predict its state; "
                                "re-planned at the next sighting")
        active = self.tracker.active(self.vehicle_now())
        start = self._start_state()
        truth = [*self.known_polygons, *(square(k.position, self._half(k)) for k in active)]
        rate = self._clock_rate()
        self.visited_waypoints |= self._passed_waypoints()
        if resume:
            deadline = self.clock() + self.settings.budget_s
        else:
            ttc = self._time_to_conflict(active)
            # Plan while the vehicle can still be turned away in time; never past the budget.
            deadline = min(c.t + self.settings.budget_s,
                           self.clock() + max(0.0, (ttc - self.settings.reserve_s) / rate - 0.05))
        cap = getattr(self.replanner, "time_limit", 0.5 * self.settings.budget_s)
        first = Rung(name="milp", planner=self.replanner, time_cap_s=min(cap, self.settings.budget_s))
        rungs = [first, *self.fallbacks]
        rec: ReplanRecord | None = None
        for i, rung in enumerate(rungs):
            if rung.from_hold and not resume:
                continue
            left = deadline - self.clock()
            if i > 0 and left <= 0.02 and not (rung.quick or rung.from_hold):
                self.log.write("fallback", uav=self.vehicle.name, id=c.id, rung=rung.name, status="skipped",
                               reason=f"no time left before the vehicle reaches the contact ({left:.2f} s)")
                continue
            avoid = [*self.known_polygons, *(self._avoid_square(k, start, rung.margin) for k in active)]
            rec = self._try(rung, c, where, t0, start, avoid, truth, min(rung.time_cap_s, max(left, 0.05)),
                            resume)
            if rec.status == "verified":
                return rec
            if i + 1 < len(rungs):
                self.log.write("fallback", uav=self.vehicle.name, id=c.id, rung=rung.name, status=rec.status,
                               reason=rec.message)
            if rec.status in UPLOAD_FAILURES or rec.status == "set_current_failed":
                break  # the link or the vehicle refuses missions: another plan would fare no better
        assert rec is not None
        if resume or rec.status == "upload_failed_unknown":
            return rec
        ttc = self._time_to_conflict(active)
        margin_s = self.settings.retry_after_s + self.settings.reserve_s + self._lead()
        if ttc > margin_s + self.settings.budget_s * rate:
            # Time enough for another try on a later sighting before a hold is needed.
            return rec
        self._hold(c, f"no re-plan was verified ({rec.status}: {rec.message})")
        return rec

    def _try(self, rung: Rung, c: Contact, where: tuple[float, float], t0: float, start: State,
             avoid: Sequence[Polygon], truth: Sequence[Polygon], limit: float, resume: bool) -> ReplanRecord:
        def record(status: str, plan_time: float, message: str, plan: Plan | None = None) -> ReplanRecord:
            return self._record(c, where, status, t0, plan_time, message, plan, rung=rung.name, resume=resume,
                                start=start)

        p0 = self.clock()
        try:
            # A waypoint already flown past is not flown to again.
            plan = rung.planner(start, avoid, limit, visited=frozenset(self.visited_waypoints))
        except ReplanFailed as exc:
            return record(exc.status, self.clock() - p0, f"re-plan failed ({exc.reason}); {KEPT}")
        plan_time = self.clock() - p0
        unsafe = self.safety(plan, truth)
        if unsafe:
            return record("unsafe", plan_time, f"re-plan is unsafe ({unsafe}); {KEPT}")
        try:
            missions, index_map = self.converter(plan)
        except GcsError as exc:
            return record("convert_failed", plan_time, f"{exc}; {KEPT}")
        hit = self._flown_conflict(plan, index_map, start, truth)
        if hit is not None:
            speed = math.hypot(*start[2:])
            return record("unflyable", plan_time,
                          f"flying its items from ({start[0]:.0f}, {start[1]:.0f}) at {speed:.0f} m/s with a "
                          f"{self.settings.max_bank_deg:.0f}-degree bank limit would enter an obstacle at "
                          f"({hit[0]:.0f}, {hit[1]:.0f}); {KEPT}")
        if self.in_place:
            missions, index_map = keep_flown_prefix(self.missions, self.current_seq, missions, index_map)
        try:
            upload_s = self.vehicle.upload(missions, backup=self.missions)
        except GcsError as exc:
            report = getattr(exc, "report", None)
            if report is not None and report.attempts > 0 and not report.restored:
                # The session could not put the previous mission back: say so, claim nothing.
                return record("upload_failed_unknown", plan_time,
                              f"upload failed and the vehicle's mission is not known to be either the "
                              f"old or the new one ({exc})")
            return record("upload_failed", plan_time, f"upload failed ({exc}); {KEPT}")
        self.plan, self.index_map, self.missions = plan, index_map, missions
        self.plans.append(plan)
        seq = self._first_item_ahead()
        try:
            self.vehicle.set_current(seq)
            if self.holding is not None:
                self.vehicle.set_mode("AUTO")
        except GcsError as exc:
            return record("set_current_failed", plan_time,
                          f"new mission verified but setting item {seq} (and AUTO) failed ({exc})", plan)
        self.current_seq = seq
        resumed = " and AUTO resumed from the hold" if self.holding is not None else ""
        if self.holding is not None:
            self.log.write("mode", uav=self.vehicle.name, mode="AUTO", source="ground station")
            self.say(f"{self.vehicle.name}: new route verified; leaving the hold for the mission.")
        self.holding = None
        rec = record("verified", plan_time, f"new mission verified ({upload_s:.2f} s upload, {rung.name}), "
                                            f"current item {seq}{resumed}", plan)
        if not resume:
            # What this re-plan took, in vehicle seconds, is the best guess for the next one.
            self._lead_s = rec.latency_s * self._clock_rate()
        return rec

    def _flown_conflict(self, plan: Plan, index_map: Mapping[int, int], start: State,
                        truth: Sequence[Polygon]) -> tuple[float, float] | None:
        """Where the vehicle would enter an obstacle flying the new mission's items as a
        fixed-wing does (`gcs.fallback.fly_track`) from the predicted start at its real speed; the
        plan's own samples are checked by `safety`, this checks the turns between its items."""
        samples = plan.uavs[0].samples
        seq0 = self._first_item_ahead(plan, index_map, (start[0], start[1]))
        targets = [(samples[index_map[q]].x, samples[index_map[q]].y) for q in sorted(index_map) if q >= seq0]
        speed = max(math.hypot(*self.velocity), math.hypot(start[2], start[3]))
        scale = speed / max(math.hypot(start[2], start[3]), 0.1)
        fly_from = (start[0], start[1], start[2] * scale, start[3] * scale)
        seconds = 1.5 * (samples[-1].t - samples[0].t) + 10.0
        return flown_conflict(fly_from, targets, truth, seconds=seconds,
                              max_bank_deg=self.settings.max_bank_deg)

    # ---- holding ---------------------------------------------------------------------------

    def _hold(self, c: Contact, why: str) -> None:
        """Last rung: make the vehicle hold clear of every known obstacle without a new mission, and
        say so; re-plans from the hold follow (`_resume`)."""
        assert self.pose is not None
        active = self.tracker.active(self.vehicle_now())
        polys = [*self.known_polygons, *(square(k.position, self._half(k)) for k in active)]
        speed = max(math.hypot(*self.velocity), 1.0)
        pos = (self.pose.x, self.pose.y)
        if self.holding is None:
            # It flies on along its path while the command goes out: hold from a moment ahead.
            ahead = self._start_state(lead=min(self._lead(), 0.5 * self._clock_rate()))
            pos = (ahead[0], ahead[1])
        turn_radius = speed ** 2 / (G * math.tan(math.radians(self.settings.max_bank_deg)))
        hold = choose_hold(pos, self.velocity, polys, radius=self.settings.loiter_radius,
                           margin=self.settings.margin, turn_radius=turn_radius, ccw=self.settings.loiter_ccw)
        lat, lon = self.to_global(*hold.centre) if self.to_global else (math.nan, math.nan)
        try:
            self.vehicle.hold(hold, lat, lon, self.plan.altitude, self.settings.loiter_radius)
        except GcsError as exc:
            msg = f"holding failed too ({exc}); {KEPT}, which may run into the contact"
            self.log.write("hold", uav=self.vehicle.name, id=c.id, status="failed", kind=hold.kind,
                           centre=list(hold.centre), reason=why, message=msg)
            self.say(f"{self.vehicle.name}: WARNING: {msg}. Take control.")
            return
        self.holding, self.hold_contact = hold, c
        self._hold_last = self.vehicle_now()
        what = ("returning to launch" if hold.kind == "rtl"
                else f"loitering at ({hold.centre[0]:.0f}, {hold.centre[1]:.0f}) in GUIDED")
        msg = f"{what}: {hold.why}"
        self.log.write("hold", uav=self.vehicle.name, id=c.id, status="commanded", kind=hold.kind,
                       centre=list(hold.centre), clear=hold.clear, clearance_m=round(hold.clearance_m, 1),
                       reason=why, message=msg)
        self.log.write("mode", uav=self.vehicle.name, mode="RTL" if hold.kind == "rtl" else "GUIDED",
                       source="ground station")
        self.say(f"{self.vehicle.name}: contact {c.id} at ({c.x:.0f}, {c.y:.0f}) is in the way and {why}; "
                 f"the vehicle is {msg}.")

    def _resume(self) -> ReplanRecord | None:
        """From the hold, try the ladder's plans again every retry interval (vehicle time)."""
        if self.vehicle_now() - self._hold_last < self.settings.retry_after_s or self.pose is None:
            return None
        assert self.hold_contact is not None
        self._hold_last = self.vehicle_now()
        self._hold_tries += 1
        rec = self._replan(self.hold_contact, (self.pose.x, self.pose.y), resume=True)
        if rec.status != "verified" and self._hold_tries >= self.settings.max_resumes:
            assert self.holding is not None
            doing = "returning to launch" if self.holding.kind == "rtl" else "loitering"
            cx, cy = self.holding.centre
            self.stuck = (f"no safe route from the hold was found in {self._hold_tries} tries (last: "
                          f"{rec.message}); the vehicle is left {doing} at ({cx:.0f}, {cy:.0f}) "
                          "for the operator")
            self.log.write("stuck", uav=self.vehicle.name, message=self.stuck)
            self.say(f"{self.vehicle.name}: {self.stuck}.")
        return rec

    def _record(self, c: Contact, where: tuple[float, float], status: str, t0: float, plan_time: float,
                message: str, plan: Plan | None = None, *, rung: str = "milp", resume: bool = False,
                start: State | None = None) -> ReplanRecord:
        rec = ReplanRecord(contact=c, vehicle_at=where, status=status, latency_s=self.clock() - t0,
                           plan_time_s=plan_time, message=message, plan=plan, rung=rung, resume=resume)
        self.replans.append(rec)
        extra: dict[str, Any] = {"start": [round(v, 2) for v in start]} if start is not None else {}
        if c.id in self._first_conflict:
            # From the first sighting that was in the way: retries and rungs included.
            extra["since_first_s"] = round(self.clock() - self._first_conflict[c.id], 4)
        self.log.write("replan", uav=self.vehicle.name, latency_s=round(rec.latency_s, 4),
                       contact=[c.x, c.y], id=c.id, status=status, plan_time_s=round(plan_time, 4),
                       rung=rung, resume=resume, message=message, **extra)
        return rec

    def _passed_waypoints(self) -> set[int]:
        """Scenario waypoints the current plan visits before the item the vehicle is flying to."""
        path = self.plan.uavs[self.uav_index if self.plan is self.plans[0] else 0]
        target = self.index_map.get(self.current_seq)
        if target is None:
            return set()
        return {v.waypoint for v in path.visits if v.index < target}

    def _first_item_ahead(self, plan: Plan | None = None, index_map: Mapping[int, int] | None = None,
                          at: tuple[float, float] | None = None) -> int:
        """The mapped item at the end of the plan leg nearest the vehicle now (or `at`)."""
        plan = plan or self.plan
        index_map = self.index_map if index_map is None else index_map
        samples = plan.uavs[0 if plan is not self.plan else self.uav_index].samples
        seqs = sorted(index_map)
        if not seqs:
            return 0
        pts = [(samples[index_map[s]].x, samples[index_map[s]].y) for s in seqs]
        assert self.pose is not None
        p = at if at is not None else (self.pose.x, self.pose.y)
        best, best_d = 0, math.inf
        for i in range(len(pts) - 1):
            d = _point_segment_distance(p, pts[i], pts[i + 1])
            if d < best_d - 1e-9:
                best, best_d = i + 1, d
        return seqs[best]


def _point_segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n = dx * dx + dy * dy
    u = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / n))
    return math.hypot(p[0] - ax - u * dx, p[1] - ay - u * dy)


def follow(flight: LiveFlight, *, timeout_s: float, poll: Callable[[], Sequence[Contact]] | None = None,
           status: Callable[[LiveFlight], None] | None = None, recv_timeout: float = 0.2) -> bool:
    """Feed the vehicle's messages (and any external contacts) to `flight` until its plan is
    flown or `timeout_s` of wall time passes; True when complete."""
    deadline = flight.clock() + timeout_s
    while not flight.complete and flight.stuck is None and flight.clock() < deadline:
        msg = flight.vehicle.recv(recv_timeout)
        if msg is not None:
            flight.handle(msg)
        if poll is not None:
            for c in poll():
                flight.on_contact(c)
        if status is not None:
            status(flight)
    return flight.complete


# ---- vehicles ------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class UavTarget:
    """Which vehicle flies the scenario's UAV number `index`."""

    index: int
    name: str
    connect: str
    sysid: int | None = None


def uav_targets(tables: Mapping[str, Any], default_connect: str | None) -> list[UavTarget]:
    """Read each [[uav]]'s `connect` and `sysid` (falling back to --connect); errors name the field."""
    out = []
    for i, t in enumerate(tables.get("uav", [])):
        name = t.get("name", f"uav{i + 1}")
        connect = t.get("connect", default_connect)
        if connect is None:
            raise FlightError(f"uav[{i}] ('{name}') has no vehicle to fly it: give --connect URL or "
                              "connect = \"tcp:HOST:PORT\" in its [[uav]] table.")
        if not isinstance(connect, str) or not connect:
            raise FlightError(f"uav[{i}].connect must be a connection string such as \"tcp:127.0.0.1:5760\".")
        sysid = t.get("sysid")
        bad = isinstance(sysid, bool) or not isinstance(sysid, int) or not 1 <= sysid <= 255
        if sysid is not None and bad:
            raise FlightError(f"uav[{i}].sysid must be an integer 1..255, not {sysid!r}.")
        out.append(UavTarget(index=i, name=name, connect=connect, sysid=sysid))
    if not out:
        raise FlightError("The scenario has no [[uav]] table.")
    return out


@dataclass(kw_only=True)
class UploadOutcome:
    target: UavTarget
    ok: bool
    seconds: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    error: str = ""


def upload_all(
    targets: Sequence[UavTarget],
    missions_for: Callable[[UavTarget], MissionSet],
    open_vehicle: Callable[[UavTarget], VehiclePort],
    *,
    clock: Callable[[], float] = time.monotonic,
) -> tuple[list[UploadOutcome], dict[str, VehiclePort]]:
    """Open and upload every UAV's missions, going on past failures so each one is named.

    Returns the outcomes and the open vehicles (the caller closes them); raises nothing itself:
    `require_all` turns failures into one error."""
    outcomes: list[UploadOutcome] = []
    ports: dict[str, VehiclePort] = {}
    for target in targets:
        t0 = clock()
        try:
            port = open_vehicle(target)
            ports[target.name] = port
            missions = missions_for(target)
            seconds = port.upload(missions)
        except GcsError as exc:
            outcomes.append(UploadOutcome(target=target, ok=False, seconds=clock() - t0, error=str(exc)))
            continue
        counts = {k: len(getattr(missions, k)) for k in ("mission", "fence", "rally")}
        outcomes.append(UploadOutcome(target=target, ok=True, seconds=seconds, counts=counts))
    return outcomes, ports


def require_all(outcomes: Sequence[UploadOutcome]) -> None:
    failed = [o for o in outcomes if not o.ok]
    if not failed:
        return
    done = [o.target.name for o in outcomes if o.ok]
    lines = "; ".join(f"{o.target.name} ({o.target.connect}): {o.error}" for o in failed)
    rest = f" Uploaded and verified: {', '.join(done)}." if done else " No UAV was uploaded."
    raise FlightError(f"{len(failed)} of {len(outcomes)} UAV upload(s) failed: {lines}.{rest}")


class LinkVehicle:
    """VehiclePort over a gcs.link.Link: transactional upload, set-current, arm and mode commands."""

    def __init__(self, link: Link, *, name: str, state_dir: Path, say: Callable[[str], None] | None = None,
                 backend: Any | None = None) -> None:
        self.link = link
        self.name = name
        self.backend = backend or NativeBackend(link)
        self.state_dir = Path(state_dir)
        self.say = say
        self.last_report: Any = None

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        t0 = self.link.clock()
        # In flight every re-plan's latency counts (thesis 4.2: the vehicle keeps flying while we
        # plan); reading back a mission we verified seconds ago would add a whole download.
        # The first upload is a whole planned set: it also clears a fence or rally points left from
        # an earlier mission that this plan does not have. In flight only the mission changes.
        session = TransactionalUpload(self.backend, state_dir=self.state_dir, say=self.say,
                                      vehicle_name=self.name, known_backup=backup,
                                      replace_all=backup is None)
        self.last_report = session.run(missions)
        return self.link.clock() - t0

    def set_current(self, seq: int) -> None:
        self.backend.set_current(seq)

    def hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        if hold.kind == "rtl":
            commands_mav.command_long(self.link, mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (),
                                      what="return to launch", timeout_s=0.5, retries=4)
            return
        if not (math.isfinite(lat) and math.isfinite(lon)):
            raise FlightError("No local-to-global conversion was given, so no hold point can be sent.")
        # ArduPlane DO_REPOSITION: param2 bit 0 switches to GUIDED; param3 the loiter radius, negative
        # for counter-clockwise as in its loiter items. COMMAND_INT only: the position needs 1e-7 deg.
        # Telemetry arriving meanwhile (a few ms) is not passed on: the next fix replaces it.
        commands_mav.command_int(self.link, mavutil.mavlink.MAV_CMD_DO_REPOSITION,
                                 (-1.0, 1.0, -radius if hold.ccw else radius, math.nan),
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), alt, what="hold at a point",
                                 timeout_s=0.5, retries=4)

    def set_mode(self, mode: str, on_message: Callable[[Any], None] | None = None) -> None:
        commands_mav.set_mode(self.link, mode, on_message=on_message)

    def recv(self, timeout: float) -> Any | None:
        return self.link.recv(timeout)

    def arm(self, on_message: Callable[[Any], None] | None = None, wait_s: float = 0.0) -> None:
        """Arm; refusals are asked again for up to wait_s (pre-arm checks still settling)."""
        say = self.say or (lambda _text: None)
        commands_mav.arm(self.link, on_message=on_message, wait_s=wait_s,
                         on_retry=lambda why: say(f"{self.name}: {why} Asking again."))

    def close(self) -> None:
        self.link.close()
