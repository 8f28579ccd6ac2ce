"""The live-flight state machine: one vehicle's messages in, decisions out.

`LiveFlight` follows one vehicle flying its verified mission. Each radar contact goes through the
tracker (new? moved?) and the conflict test against the path still to be flown; only a contact that
is news *and* in the way climbs the re-plan ladder (`gcs.flight.ladder`). Until a new mission is
verified the old one stays on the vehicle and stays the one we track. Timing policies run on the
vehicle's clock (time_boot_ms), so a simulator's speed-up changes nothing.

The modules that act on a flight (ladder, hold, prediction) see it through
`gcs.flight.flight_view.FlightView`, so they import that and not this module.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from gcs.contacts import (
    Contact,
    ContactError,
    ContactTracker,
    ToLocal,
    VehiclePose,
    conflicts,
    decode_adsb_vehicle,
    decode_obstacle_distance_3d,
)
from gcs.flight import ladder, progress
from gcs.flight.contact_regions import true_squares, way_region
from gcs.flight.event_log import EventLog
from gcs.flight.hold import command_hold, hold_ring
from gcs.flight.hold_circle import Hold, HoldState
from gcs.flight.ports import (
    Converter,
    Polygon,
    Replanner,
    ReplanRecord,
    ReplanStatus,
    Rung,
    SafetyCheck,
    State,
    ToGlobal,
    VehiclePort,
)
from gcs.flight.progress import MAV_CMD_NAV_TAKEOFF
from gcs.flight.replan_timings import ReplanTimings
from gcs.flight.settings import ReplanSettings
from gcs.flight.vehicle_clock import VehicleClock
from gcs.flight.vehicle_events import (
    ContactMessage,
    Heartbeat,
    ItemReached,
    MissionCurrent,
    PositionFix,
    StatusText,
    VehicleEvent,
    WindEstimate,
    event_of,
)
from gcs.flight.vehicle_state import AIRBORNE_ALT_M
from gcs.flight.wind_watch import WindWatch
from missions.convert import launch_of
from missions.items import MissionSet
from planning.plan import Plan, UavPath
from planning.tracking import Guidance

AUTO_MODES = frozenset({"AUTO", "MISSION"})  # ArduPilot's and PX4's names (pymavlink mode_string_v10)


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
    # The autopilot's own guidance (ArduPlane's L1, planning/tracking.py): a re-plan's mission is
    # flown through it before upload, since L1 turns early and cuts the inside of every corner.
    guidance: Guidance | None = None
    settings: ReplanSettings = field(default_factory=ReplanSettings)
    log: EventLog = field(default_factory=lambda: EventLog(None))
    say: Callable[[str], None] = field(default=lambda _text: None)  # one sentence for the operator
    clock: Callable[[], float] = time.monotonic
    known_polygons: Sequence[Polygon] = ()  # a-priori obstacles, always avoided
    uav_index: int = 0
    in_place: bool = False  # the autopilot stores items as they arrive (ArduPilot): inflight.py
    visited_waypoints: set[int] = field(default_factory=set)  # scenario waypoint ids already flown past
    # What re-plans take: the first upload's seconds until re-plans measure their own.
    timings: ReplanTimings = field(default_factory=ReplanTimings)

    pose: VehiclePose | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    current_seq: int = 0
    reached: set[int] = field(default_factory=set)
    complete: bool = False
    track: list[tuple[float, float]] = field(default_factory=list)
    track_times_s: list[float] = field(default_factory=list)  # the vehicle's clock at each track fix
    speeds: list[float] = field(default_factory=list)  # ground speed at each track fix, m/s
    said: list[str] = field(default_factory=list)  # the vehicle's STATUSTEXTs, in order
    mission_state: int = 0  # MISSION_CURRENT.mission_state last reported (0: unknown)
    replans: list[ReplanRecord] = field(default_factory=list)
    contacts: list[tuple[Contact, tuple[float, float]]] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)  # every verified plan, in order
    plan_times_s: list[float] = field(default_factory=list)  # vehicle time each was verified (-inf: first)
    mode: str | None = None  # as the vehicle's HEARTBEAT says
    armed: bool | None = None  # likewise (base_mode's safety-armed flag)
    vehicle_time_s: float | None = None  # the vehicle's clock (time_boot_ms) at the last fix
    relative_alt_m: float | None = None  # above home, at the last fix
    auto_time_s: float | None = None  # vehicle time it was first seen in AUTO: the mission flown from there
    complete_vehicle_time_s: float | None = None
    vehicle_clock: VehicleClock = field(default_factory=VehicleClock)
    _unresolved: dict[str, float] = field(default_factory=dict)  # contact id -> vehicle time of failure
    first_conflict: dict[str, float] = field(default_factory=dict)  # contact id -> wall time in the way
    holding: HoldState | None = None  # the hold commanded because no re-plan was verified in time
    stuck: str | None = None  # why the flight was left holding (no more re-plans are tried)
    hold_tries: int = 0  # re-plans from holds, the whole flight (settings.max_resumes)
    wind: WindWatch = field(init=False)  # the vehicle's wind estimate against the plan's

    def __post_init__(self) -> None:
        self.wind = WindWatch(plan_wind=self.plan.wind)
        self.plans.append(self.plan)
        self.plan_times_s.append(-math.inf)


    # ---- telemetry ------------------------------------------------------------------------

    def handle(self, msg: Any) -> ReplanRecord | None:
        """Take one message from the vehicle; returns the re-plan it caused, if any."""
        event = event_of(msg)
        return None if event is None else self.apply(event)

    def adopt(self, plan: Plan, index_map: Mapping[int, int], missions: MissionSet) -> None:
        """The re-plan's mission is verified on the vehicle: from here on what the vehicle says
        about its items is read under its numbering (it may not be current yet)."""
        self.plan, self.index_map, self.missions = plan, index_map, missions
        self.plans.append(plan)
        self.plan_times_s.append(self.vehicle_now())

    def now_flying(self, seq: int) -> None:
        """Item `seq` of the adopted mission was made current (and AUTO resumed, from a hold)."""
        self.current_seq = seq
        if self.holding is not None:
            self.log.write("mode", uav=self.vehicle.name, mode="AUTO", source="ground station")
            self.say(f"{self.vehicle.name}: new route verified; leaving the hold for the mission.")
        self.holding = None

    def hold_for(self, hold: Hold, contact: Contact) -> None:
        """A hold for `contact` was commanded: re-plans are tried from it (ladder.resume)."""
        self.holding = HoldState(hold=hold, contact=contact, last_try_s=self.vehicle_now())

    def try_from_hold(self) -> int:
        """A re-plan from the hold begins now; how many the flight has tried so far, this one too."""
        assert self.holding is not None
        self.holding.last_try_s = self.vehicle_now()
        self.hold_tries += 1
        return self.hold_tries

    def give_up(self, why: str) -> None:
        """No more re-plans are tried: the vehicle is left holding, for the operator."""
        self.stuck = why
        self.log.write("stuck", uav=self.vehicle.name, message=why)
        self.say(f"{self.vehicle.name}: {why}.")

    def passed(self, waypoints: set[int]) -> None:
        """Scenario waypoints flown past: no re-plan flies to them again."""
        self.visited_waypoints |= waypoints

    def keep(self, record: ReplanRecord) -> None:
        self.replans.append(record)

    def take(self, msg: Any) -> None:
        """Take one message for what it says, starting nothing: the fixes and contacts that queue
        while a re-plan runs are remembered (the re-plan about to run avoids them too) but
        neither climb the ladder again nor resume from a hold."""
        event = event_of(msg)
        if event is not None:
            self.apply(event, decide=False)

    def apply(self, event: VehicleEvent, *, decide: bool = True) -> ReplanRecord | None:
        """Take what one message said (gcs.flight.vehicle_events); returns the re-plan it caused
        (none when not `decide`: see `take`)."""
        now = self.clock()
        match event:
            case PositionFix():
                # (a fix the link kept during an upload is as old as when it was read)
                kept = self.vehicle.received_at
                self._on_position(event, now if kept is None else kept)
                if progress.loitering_at_end(self.flown_path().samples, self.missions, self.index_map,
                                             self.current_seq, self.pose):
                    self._finish(f"loitering at item {self.current_seq}, the plan's last")
                if decide and self.holding is not None and self.stuck is None:
                    return ladder.resume(self)
            case MissionCurrent(seq=seq, mission_state=state):
                self.mission_state = state
                if seq != self.current_seq:
                    self.current_seq = seq
                    self.log.write("progress", uav=self.vehicle.name, current=self.current_seq)
                if state == progress.MISSION_STATE_COMPLETE:
                    self._finish("mission_state complete")
                elif self.index_map and self.current_seq > max(self.index_map):
                    # Past the plan's last item (e.g. on the closing RTL): the plan is flown, even if
                    # the MISSION_ITEM_REACHED for that item was lost on the link.
                    self._finish(f"current item {self.current_seq} is past the plan's last")
            case ItemReached(seq=seq):
                if seq not in self.reached:
                    self.reached.add(seq)
                    self.log.write("reached", uav=self.vehicle.name, seq=seq)
                if self.index_map and seq >= max(self.index_map):
                    self._finish(f"reached item {seq}, the plan's last")
            case ContactMessage(kind="OBSTACLE_DISTANCE_3D", msg=msg):
                try:
                    c = decode_obstacle_distance_3d(msg, now, self.pose)
                except ContactError as exc:
                    self.log.write("contact_error", message=str(exc))
                    return None
                return self.on_contact(c, decide=decide)
            case ContactMessage(msg=msg):
                return self.on_contact(decode_adsb_vehicle(msg, now, self.to_local), decide=decide)
            case StatusText(text=text, severity=severity):
                if text:
                    self.said.append(text)
                    self.log.write("statustext", uav=self.vehicle.name, severity=severity, text=text)
            case WindEstimate(speed=speed, from_deg=from_deg) if self.vehicle_time_s is not None:
                flying = bool(self.armed) and (self.relative_alt_m or 0.0) > AIRBORNE_ALT_M
                sentence = self.wind.feed(self.vehicle_time_s, speed, from_deg, flying)
                if sentence is not None:
                    self.log.write("wind", uav=self.vehicle.name, speed=round(speed, 1),
                                   from_deg=round(from_deg, 1), message=sentence)
                    self.say(sentence)
            case Heartbeat(mode=mode, armed=armed):
                self._on_heartbeat(mode, armed)
        return None

    def _on_heartbeat(self, mode: str, armed: bool) -> None:
        if mode != self.mode:
            left_auto, before = self._left_auto_on_its_own(mode), self.mode
            self.mode = mode
            self.log.write("mode", uav=self.vehicle.name, mode=mode, source="vehicle")
            if mode in AUTO_MODES and self.auto_time_s is None:
                self.auto_time_s = self.vehicle_time_s
            if left_auto:
                said = f" (it said: {' / '.join(self.said[-3:])})" if self.said else ""
                self.give_up(f"the vehicle left {before} for {mode} on its own at item "
                             f"{self.current_seq}, before the plan's end: a failsafe (geofence, battery, "
                             f"RC or link loss) or the pilot{said}")
        if armed != self.armed:
            self.log.write("armed" if armed else "disarmed", uav=self.vehicle.name, source="vehicle")
        if self.armed and not armed and progress.on_final_landing(self.missions, self.current_seq):
            self._finish(f"landed: disarmed on item {self.current_seq}, the mission's landing")
        self.armed = armed

    def _left_auto_on_its_own(self, mode: str) -> bool:
        """A change out of AUTO that no hold of ours asked for, with plan items still to fly."""
        if self.mode not in AUTO_MODES or mode in AUTO_MODES or self.holding is not None:
            return False
        if self.complete or self.stuck is not None or not self.index_map:
            return False
        # (at the plan's last item ArduPlane may switch to RTL for the mission's closing item)
        return self.current_seq < max(self.index_map)

    def _on_position(self, fix: PositionFix, now: float) -> None:
        x, y = self.to_local(fix.lat, fix.lon)
        vx, vy = fix.vn, fix.ve
        if math.hypot(vx, vy) > 0.5:
            heading = math.atan2(vy, vx)
        else:
            heading = self.pose.heading_rad if self.pose else 0.0
        self.pose = VehiclePose(x=x, y=y, heading_rad=heading)
        self.velocity = (vx, vy)
        self.track.append((x, y))
        self.track_times_s.append(fix.vehicle_time_s)
        self.relative_alt_m = fix.relative_alt_m
        self.speeds.append(math.hypot(vx, vy))
        self.vehicle_time_s = fix.vehicle_time_s
        self.vehicle_clock.on_fix(now, fix.vehicle_time_s)

    def clock_rate(self) -> float:
        """Vehicle seconds per wall second, as measured (a SITL's speed-up; 1 for a real vehicle)."""
        return self.vehicle_clock.rate(self.settings.clock_rate)

    def stale_s(self) -> float:
        """Vehicle seconds since the last fix: how far the vehicle flew on since it was seen."""
        return self.vehicle_clock.stale_s(self.clock(), self.settings.clock_rate)

    def vehicle_now(self) -> float:
        """The vehicle's clock now: its last fix's time_boot_ms, run on at the measured rate. Every
        policy that depends on time uses it, so a simulator's speed-up changes nothing. Before the
        first fix there is no vehicle clock: 0."""
        return self.vehicle_clock.now(self.clock(), self.settings.clock_rate)

    def _finish(self, why: str) -> None:
        if self.holding is not None:
            return  # the mission is paused while the vehicle holds; its items say nothing
        if not self.complete:
            self.complete = True
            self.complete_vehicle_time_s = self.vehicle_time_s
            self.log.write("complete", uav=self.vehicle.name, why=why, vehicle_time_s=self.vehicle_time_s)

    # ---- path and contacts ----------------------------------------------------------------

    def truth(self) -> list[Polygon]:
        """What must not be entered now: the known obstacles and the true squares of the contacts
        the tracker holds active (a contact's margin is the planners' business, not the truth's)."""
        return [*self.known_polygons, *true_squares(self.tracker.active(self.vehicle_now()), self.settings)]

    def flown_path(self) -> UavPath:
        """This vehicle's path in the plan it flies now: its UAV's in the first plan, the only one
        in a re-plan (the re-planners plan for this vehicle alone)."""
        return self.plan.uavs[self.uav_index if self.plan is self.plans[0] else 0]

    def remaining_path(self) -> list[tuple[float, float]]:
        """What the vehicle will fly: from where it is straight to its current item, then the plan's
        samples from there on."""
        return progress.remaining_path(self.flown_path().samples, self.index_map,
                                       self.current_seq, self.pose)

    def on_contact(self, c: Contact, *, decide: bool = True) -> ReplanRecord | None:
        """Track contact `c`; where it is news in the way of the mission flown (and `decide`),
        climb the re-plan ladder for it. Holding, one in the way of the hold moves the hold."""
        event = self.tracker.observe(c, at=self.vehicle_now())
        where = (self.pose.x, self.pose.y) if self.pose else (math.nan, math.nan)
        seen_from = list(where) if self.pose else None  # JSON has no NaN
        retry = (event is None and c.id in self._unresolved
                 and self.vehicle_now() - self._unresolved[c.id] >= self.settings.retry_after_s)
        if event is None and not retry:
            return None
        if event == "new" and all(k.id != c.id for k, _ in self.contacts):
            self.contacts.append((c, where))
        if self.holding is not None:
            # Holding: the contact is remembered for the re-plan from the hold; it only matters now
            # if it is in the way of the hold itself.
            ring = hold_ring(self.holding.hold, self.settings.loiter_radius)
            in_way = conflicts(way_region(c, self.settings), ring)
            self.log.write("contact", uav=self.vehicle.name, id=c.id, contact=[c.x, c.y],
                           event=event or "retry", conflict=in_way, vehicle=seen_from, holding=True)
            if in_way and self.stuck is None:
                command_hold(self, c, "a new contact is in the way of the hold")
            return None
        in_way = conflicts(way_region(c, self.settings), self.remaining_path())
        self.log.write("contact", uav=self.vehicle.name, id=c.id, contact=[c.x, c.y], event=event or "retry",
                       conflict=in_way, vehicle=seen_from)
        if not decide:
            return None  # seen and remembered: the re-plan about to run avoids it too
        if not (in_way and self.settings.enabled) or self.complete:
            self._unresolved.pop(c.id, None)
            return None
        self.first_conflict.setdefault(c.id, c.t)
        self.drain()
        rec = ladder.replan(self, c, where)
        if rec.status == ReplanStatus.VERIFIED or self.holding is not None:
            self._unresolved.pop(c.id, None)
            self.first_conflict.pop(c.id, None)
        else:
            # Still in the way of the mission the vehicle flies: try again on a later sighting (at
            # once if there was no fix yet: then there is no vehicle clock to wait by either).
            no_clock = rec.status == ReplanStatus.NO_POSITION
            self._unresolved[c.id] = -math.inf if no_clock else self.vehicle_now()
        return rec

    def drain(self, limit: int = 64) -> None:
        """Take what the vehicle already sent before planning: the latest fix, and every contact
        of the same radar sweep, so one re-plan starts from fresh telemetry and avoids them all."""
        for _ in range(limit):
            msg = self.vehicle.recv(0.0)
            if msg is None:
                break
            self.take(msg)

    def climb_out_end(self) -> tuple[int, State] | None:
        """While the vehicle flies the first plan's take-off, or is still to: its item's seq, and
        the state where the climb-out ends (planning/launch.py). A plane holds its take-off course
        until then, so a re-plan starts there and keeps the take-off."""
        # Still to come counts too: on its take-off roll ArduPlane may report the item before it
        # (or none) as current, and a contact seen from the runway must not be planned from there.
        item = next((i for i in self.missions.mission if i.command == MAV_CMD_NAV_TAKEOFF), None)
        if item is None or self.current_seq > item.seq:
            return None
        first = self.plans[0]
        name = first.uavs[self.uav_index].name
        launch = launch_of(first, name)
        if launch is None:
            return None
        samples = first.uavs[self.uav_index].samples
        s = samples[min(launch[0], len(samples) - 1)]
        return item.seq, (s.x, s.y, s.vx, s.vy)

    def first_item_ahead(self, plan: Plan | None = None, index_map: Mapping[int, int] | None = None,
                          at: tuple[float, float] | None = None) -> int:
        """The mapped item at the end of the plan leg nearest the vehicle now (or `at`)."""
        plan = plan or self.plan
        index_map = self.index_map if index_map is None else index_map
        samples = (plan.uavs[0] if plan is not self.plan else self.flown_path()).samples
        if not index_map:
            return 0
        assert self.pose is not None
        p = at if at is not None else (self.pose.x, self.pose.y)
        return progress.first_item_ahead(samples, index_map, p)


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
