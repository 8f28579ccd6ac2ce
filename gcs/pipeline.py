"""Scenario -> Plan -> MissionSet -> vehicles -> flight: the work behind plan-and-upload, fly and demo.

Each step is a function of the previous step's value; the planners stay pure (no clocks, no I/O)
and everything that talks to a vehicle goes through gcs.flight's LinkVehicle over gcs.link.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shapely.geometry import Point

from gcs.contacts import Contact, ContactTracker, Policy, square
from gcs.errors import GcsError
from gcs.flight import (
    EventLog,
    FlightError,
    LinkVehicle,
    LiveFlight,
    Polygon,
    ReplanSettings,
    ReplanStatus,
    UavTarget,
    UploadOutcome,
    follow,
    require_all,
    uav_targets,
    upload_all,
)
from gcs.flight.as_flown_check import check_as_flown, guidance_of, lacking_as_flown, room_to_fly
from gcs.flight.join import hold_for_plan, wait_for_start
from gcs.flight.progress import MISSION_STATE_NO_MISSION
from gcs.flight.radar_lines import RadarLines
from gcs.flight.replan_timings import ReplanTimings
from gcs.flight.replanners import MilpReplanner, rungs
from gcs.flight.vehicle_limits import LimitsError, bank_of, fit_to_vehicle, read_limits, read_param
from gcs.flight.vehicle_state import Prepared, VehicleState, read_state, with_vehicle_states
from gcs.link import LinePort, open_line_port, open_link
from gcs.mav_command import CommandError
from gcs.read_and_plan import plan_scenario, read_scenario, with_scenario_area
from gcs.transfer.base import TransferConfig
from gcs.transfer.native_backend import NativeBackend
from missions.as_flown import MODEL_ERROR_M
from missions.convert import ConversionError, ConvertOptions
from missions.items import MissionSet
from missions.vehicle_missions import FenceOptions, uav_missions
from planning.geodesy import LocalFrame
from planning.plan import Plan
from planning.problem import Obstacle, Problem
from planning.safety import check_plan
from planning.scenario_spec import ScenarioSpec
from planning.search.spec import SearchSpec


def plan_problem(problem: Problem, *, time_limit: float | None = None,
                 progress: Callable[[Any], None] | None = None, search: SearchSpec | None = None) -> Plan:
    """The a-priori plan, refused unless it has a usable status and passes the safety check.
    With a `search` spec (a [search] table) the search planner plans it, as in `gcs plan`."""
    plan = plan_scenario(ScenarioSpec(problem=problem, search=search), time_limit=time_limit,
                         progress=progress)
    if not plan.status.usable or not plan.uavs:
        why = plan.extra.get("infeasible_reason") or f"the solver ended with status {plan.status}"
        raise FlightError(f"No plan to fly: {why}.")
    if not plan.safe:
        why = plan.extra.get("safety")
        raise FlightError(f"The plan failed its safety check, so nothing was uploaded: {why}")
    return plan


def convert(plan: Plan, uav: str, *, autopilot: str, tolerance: float, takeoff: bool = True,
            takeoff_alt: float | None = None, end: str = "auto", fence: bool = True,
            fence_margin_m: float = FenceOptions().margin_m) -> tuple[MissionSet, dict[int, int]]:
    """Missions for one UAV, with the map from NAV item seq to plan sample: what `gcs export` writes
    for the same plan (missions.vehicle_missions builds both). `tolerance`: Δ when the plan does not
    carry the scenario's (a live re-plan)."""
    try:
        built = uav_missions(plan, uav, ConvertOptions(
            autopilot=autopilot if autopilot in ("ardupilot", "px4") else "ardupilot",
            takeoff=takeoff, takeoff_altitude_m=takeoff_alt, end=end, waypoint_tolerance_m=tolerance),
            fence=FenceOptions(enabled=fence, margin_m=fence_margin_m))
    except ConversionError as exc:
        raise FlightError(f"The plan cannot become a mission for {uav}: {exc}.") from None
    return built.mission_set, built.index_map


def select_targets(scenario: ScenarioSpec, connect: str | None, uav: str | None = None) -> list[UavTarget]:
    """Which vehicle flies which UAV. `uav`: only that one (to --connect, or its own connect).
    Several UAVs bound for one vehicle are refused: each upload would replace the one before."""
    names = [u.name for u in scenario.problem.uavs]
    if uav is not None:
        if uav not in names:
            raise FlightError(f"The scenario has no UAV {uav!r}; its UAVs are {', '.join(names)}.")
        return uav_targets(scenario.tables, connect, only=uav)
    targets = uav_targets(scenario.tables, connect)
    by_vehicle: dict[tuple[str, int | None], list[UavTarget]] = {}
    for t in targets:
        by_vehicle.setdefault((t.connect, t.sysid), []).append(t)
    for (url, _), shared in by_vehicle.items():
        if len(shared) > 1:
            raise FlightError(
                f"The scenario has {len(names)} UAVs ({', '.join(names)}) and "
                f"{', '.join(t.name for t in shared)} would all go to one vehicle ({url}), each upload "
                "replacing the one before. Pick the UAV this vehicle flies with --uav NAME, or give each "
                "[[uav]] its own connect (or sysid). Nothing was uploaded.")
    return targets


def plan_safety(plan: Plan, polygons: Sequence[Polygon]) -> str | None:
    report = check_plan(plan, list(polygons))
    return None if report.safe else report.summary()


def open_vehicle(target: UavTarget, *, timeout_s: float, state_dir: Path, signing_key: str | None = None,
                 say: Callable[[str], None] | None = None,
                 transfer: TransferConfig | None = None) -> LinkVehicle:
    link = open_link(target.connect, timeout_s=timeout_s, sysid=target.sysid, signing_key=signing_key)
    return LinkVehicle(link, name=target.name, state_dir=state_dir, say=say,
                       backend=NativeBackend(link, transfer) if transfer else None,
                       deadline_s=transfer.deadline_s if transfer else None)


@dataclass(kw_only=True)
class UploadRun:
    scenario: ScenarioSpec
    plan: Plan
    outcomes: list[UploadOutcome]
    ports: dict[str, LinkVehicle]
    converted: dict[str, tuple[MissionSet, dict[int, int]]] = field(default_factory=dict)
    airborne: frozenset[str] = frozenset()  # planned from their flight: AUTO waits for the start

    def close(self) -> None:
        for port in self.ports.values():
            port.close()


@dataclass(frozen=True, kw_only=True)
class UploadOptions:
    """How to reach the vehicles and what to send them, for plan-and-upload and fly."""

    connect: str | None  # one link for every UAV; None: each [[uav]]'s own connect
    timeout_s: float  # wall s to wait for a vehicle's heartbeat
    state_dir: Path  # where each vehicle's previous mission is backed up
    signing_key: str | None = None
    transfer: TransferConfig | None = None
    uav: str | None = None  # only this UAV of the scenario
    fence_margin_m: float = FenceOptions().margin_m
    takeoff_alt: float | None = None  # m: the take-off item's altitude (and the climb-out planned)


def plan_and_upload(path: str | Path, upload: UploadOptions, *, time_limit: float | None = None,
                    progress: Callable[[Any], None] | None = None, say: Callable[[str], None] | None = None,
                    plan: Plan | None = None, scenario: ScenarioSpec | None = None,
                    sighted: Callable[[tuple[float, float]], Sequence[Contact]] | None = None) -> UploadRun:
    """Plan (unless given), check, convert and upload to every UAV's vehicle (`upload.uav`: only
    that one); FlightError naming each UAV that failed. Each vehicle gets what `gcs export` writes
    for it: mission, fence (obstacles, the operating area) and rally points. The caller closes the
    returned run's vehicles. `scenario`: `path` already loaded. `sighted`: contacts a sensor
    reports from a position; those seen from each start are planned round as obstacles."""
    connect, timeout_s, state_dir, uav = upload.connect, upload.timeout_s, upload.state_dir, upload.uav
    signing_key, transfer, takeoff_alt = upload.signing_key, upload.transfer, upload.takeoff_alt
    fence_margin_m = upload.fence_margin_m
    scenario = scenario or read_scenario(path)
    targets = select_targets(scenario, connect, uav)
    ports_seen: dict[str, LinkVehicle] = {}

    def opener(target: UavTarget) -> LinkVehicle:
        if target.name not in ports_seen:
            ports_seen[target.name] = open_vehicle(target, timeout_s=timeout_s, state_dir=state_dir,
                                                   signing_key=signing_key, say=say, transfer=transfer)
        return ports_seen[target.name]

    airborne: frozenset[str] = frozenset()

    def uploaded(p: Plan, target: UavTarget, autopilot: str) -> tuple[MissionSet, dict[int, int]]:
        """What `target`'s vehicle is sent for plan `p` (`airborne` as known when called)."""
        return convert(p, p.uavs[target.index].name, autopilot=autopilot,
                       tolerance=scenario.problem.planner.waypoint_tolerance,
                       takeoff=target.name not in airborne, takeoff_alt=takeoff_alt,
                       fence_margin_m=fence_margin_m)

    if plan is None:
        # The vehicles first: which way each points on the ground, or where it already flies,
        # is part of the problem (planning/launch.py).
        problem = scenario.problem
        if takeoff_alt is not None:  # the climb-out the plan checks is the one the mission flies
            launch = dataclasses.replace(problem.launch, altitude=takeoff_alt)
            problem = dataclasses.replace(problem, launch=launch)
        lead = AIRBORNE_LEAD_S
        wind_given = "wind" in scenario.tables
        t0 = time.monotonic()
        prepared = _prepared(problem, targets, opener, say, wind_given=wind_given, lead_wall_s=lead)
        if sighted is not None:
            starts = [prepared.problem.uavs[t.index].start[:2] for t in targets]
            problem = with_sighted(problem, starts, sighted, say)
            # the first plan's problem too (a vehicle on the ground is planned from it as it is);
            # the vehicles' fit changes no obstacle, so the sensor is not asked twice
            seen = dataclasses.replace(prepared.problem, obstacles=problem.obstacles)
            prepared = dataclasses.replace(prepared, problem=seen)
        circles = _holds_for_plan(problem, targets, ports_seen, prepared, say) if prepared.airborne else {}

        def prepare_now(phase_deg: float = 0.0) -> Prepared:
            """The vehicles' state as it is now, from the loiter `phase_deg` on round it."""
            now = _prepared(problem, targets, opener, None, wind_given=wind_given, lead_wall_s=lead,
                            circles=circles, circle_phase_deg=phase_deg)
            if sighted is not None and circles:  # what the sensor sees from the loiter too
                starts = [now.problem.uavs[i].start[:2] for i in circles]
                now = dataclasses.replace(now, problem=with_sighted(now.problem, starts, sighted, say))
            return now

        def planned(p: Problem) -> Plan:
            return plan_problem(p, time_limit=time_limit, progress=progress, search=scenario.search)

        def plan_from(now: Prepared) -> tuple[Plan, float]:
            """The plan from `now` with room as flown (room_to_fly), and what it still lacks."""
            nonlocal airborne
            airborne = now.airborne
            opened = [ports_seen[t.name].link.vehicle if t.name in ports_seen else None for t in targets]
            flown_by_l1 = [t for t, v in zip(targets, opened, strict=True)
                           if v is not None and v.autopilot == "ardupilot"]
            as_sent = lambda p, t: uploaded(p, t, "ardupilot")[0]  # noqa: E731
            guidance = lambda t: guidance_of(ports_seen[t.name])  # noqa: E731
            roomy = room_to_fly(planned(now.problem), now.problem, flown_by_l1, as_sent, planned, say,
                                guidance)
            return roomy, lacking_as_flown(roomy, flown_by_l1, as_sent, guidance)

        for attempt in range(AIRBORNE_TRIES):
            if attempt > 0 or circles:  # from the loiter, or later: the state as it is now
                t0 = time.monotonic()
                prepared = prepare_now()
            if circles:
                plan, prepared = _round_the_loiter(prepared, plan_from, prepare_now, say)
                airborne = prepared.airborne
            else:
                plan, _ = plan_from(prepared)
            took = time.monotonic() - t0 + UPLOAD_LEAD_S
            # flying straight, a vehicle passed the start if planning took longer than allowed for
            off = max((max(0.0, took - lead) * pace for pace in prepared.pace.values()), default=0.0)
            if off <= AIRBORNE_START_TOLERANCE_M or attempt == AIRBORNE_TRIES - 1:
                break
            if say is not None:
                say(f"Planning took {took:.1f} s, not the {lead:.1f} s allowed for, so the vehicle will "
                    f"have flown {off:.0f} m past the plan's start; planning again from where it will be "
                    f"after {took:.1f} s.")
            lead = took
        if prepared.notes:
            plan = dataclasses.replace(plan, extra={**plan.extra, "vehicle_notes": list(prepared.notes)})
    elif plan.waypoint_tolerance is None:  # a plan made elsewhere: the scenario's fence and bases
        plan = with_scenario_area(plan, scenario.problem)
    converted: dict[str, tuple[MissionSet, dict[int, int]]] = {}

    def missions_for(target: UavTarget) -> MissionSet:
        port = ports_seen[target.name]
        autopilot = port.link.vehicle.autopilot if port.link.vehicle else "ardupilot"
        converted[target.name] = uploaded(plan, target, autopilot)
        if autopilot == "ardupilot":
            check_as_flown(plan, plan.uavs[target.index].name, converted[target.name][0], say,
                           plan.extra.get("clearance_m", scenario.problem.planner.clearance),
                           guidance_of(port))
        return converted[target.name][0]

    outcomes, _ = upload_all(targets, missions_for, opener)
    run = UploadRun(scenario=scenario, plan=plan, outcomes=outcomes, ports=ports_seen, converted=converted,
                    airborne=airborne)
    try:
        require_all(outcomes)
    except FlightError:
        run.close()
        raise
    return run


# A vehicle flying while it is planned for: the plan starts where it will be this long (wall s)
# after its state was read, first as guessed, then as the first plan took (with the upload).
AIRBORNE_LEAD_S = 2.0
UPLOAD_LEAD_S = 1.0  # wall s from the plan to the mission flown: upload, read-back, AUTO
AIRBORNE_TRIES = 2
AIRBORNE_START_TOLERANCE_M = 20.0
# Where round its loiter a flying vehicle's plan may start, degrees on from where it will be: it
# comes by every one of them each lap, and from some the turn onto the plan swings wide into an
# obstacle as flown where from others it does not.
LOITER_PHASES_DEG = (0.0, 90.0, 180.0, 270.0)


def _round_the_loiter(now: Prepared, plan_from: Callable[[Prepared], tuple[Plan, float]],
                      prepare_now: Callable[[float], Prepared],
                      say: Callable[[str], None] | None) -> tuple[Plan, Prepared]:
    """The plan from the point of the loiter whose track as flown lacks least of the model's
    error: from `now` first, then from each of LOITER_PHASES_DEG further round, until one lacks
    nothing. A point no plan starts from (a contact sighted from the loiter whose safety region
    takes it in) is passed over; FlightError, the first one's, when none has a plan."""
    best: tuple[float, Plan, Prepared] | None = None
    failed: FlightError | None = None
    why = ""  # what was wrong with the start tried last
    for phase in LOITER_PHASES_DEG:
        if phase > 0.0:
            if say is not None:
                say(f"From there {why}; planning from {phase:.0f} deg further round its loiter.")
            now = prepare_now(phase)
        try:
            plan, lacking = plan_from(now)
        except FlightError as exc:
            failed = failed or exc
            why = f"there is no plan ({exc})"
            continue
        why = f"its track as flown would lack {lacking:.1f} m of the {MODEL_ERROR_M:g} m clearance"
        if best is None or lacking < best[0]:
            best = (lacking, plan, now)
        if lacking == 0.0:
            break
    if best is None:
        raise FlightError(f"From none of {len(LOITER_PHASES_DEG)} starts round its loiter is there a plan; "
                          f"from the first: {failed}") from None
    return best[1], best[2]


def _prepared(problem: Problem, targets: Sequence[UavTarget], opener: Callable[[UavTarget], LinkVehicle],
              say: Callable[[str], None] | None, wind_given: bool = True, lead_wall_s: float = 0.0,
              circles: dict[int, tuple[float, float]] | None = None,
              circle_phase_deg: float = 0.0) -> Prepared:
    """The problem with what each vehicle reports (gcs.flight.vehicle_state); a vehicle that
    cannot be opened is left to the upload, which names the failure. A flying vehicle is planned
    from where it will be `lead_wall_s` after its state was read (the last thing read from it)."""
    frame = LocalFrame(problem.home.lat, problem.home.lon, problem.home.alt)
    states: dict[int, VehicleState | None] = {}
    notes: list[str] = []
    for t in targets:
        try:
            port = opener(t)
        except GcsError:
            continue
        vehicle = port.link.vehicle
        if vehicle is not None:
            link = port.link

            def read(name: str, link: Any = link, vehicle: Any = vehicle) -> float | None:
                return read_param(link.send, link.recv, link.clock, (vehicle.sysid, vehicle.compid), name)

            port.limits = read_limits(read, vehicle.autopilot)
            try:
                fitted = fit_to_vehicle(problem, port.limits, t.name)
            except LimitsError as exc:
                raise FlightError(f"{exc}.") from None
            problem = fitted.problem
            notes += fitted.notes
        states[t.index] = read_state(port.recv, port.link.clock)  # last: a flying vehicle moves on
    prepared = with_vehicle_states(problem, states, frame.point_to_local, wind_given=wind_given,
                                   lead_wall_s=lead_wall_s, circles=circles,
                                   circle_phase_deg=circle_phase_deg)
    prepared = dataclasses.replace(prepared, notes=(*notes, *prepared.notes))
    for note in prepared.notes:
        if say is not None:
            say(note)
    return prepared


@dataclass(kw_only=True)
class FlyOptions:
    replan: bool = True
    arm: bool = True
    arm_wait_s: float = 30.0  # keep asking while pre-arm checks fail (a vehicle that just booted)
    policy: Policy = Policy.REMEMBER
    settings: ReplanSettings = field(default_factory=ReplanSettings)
    move_threshold_m: float = 20.0
    replan_time_limit: float = 0.4  # wall s for the first MILP re-plan (its incumbent is taken)
    fallback: bool = True  # the ladder after a failed re-plan (full bank, detour, hold)
    radar_udp: str | None = None  # udpin:HOST:PORT for external JSON-line contacts
    radar_wait_s: float = 1.0  # s listening there before planning: contacts heard are planned round
    radar_port: LinePort | None = None  # such a port already open (taken over and closed); else radar_udp
    # In-process contacts, asked on every turn of the follow loop (the demo's simulated radar
    # aboard a real autopilot's SITL)
    contact_source: Callable[[LiveFlight], Sequence[Contact]] | None = None
    # What that sensor reports from a position before the flight: planned round from the start
    # (a vehicle already flying circles near obstacles its radar sees before the mission begins)
    sighted: Callable[[tuple[float, float]], Sequence[Contact]] | None = None
    timeout_s: float | None = None  # wall seconds for the whole flight; None: from the plan


@dataclass(kw_only=True)
class FlightResult:
    run: UploadRun
    flight: LiveFlight
    complete: bool
    wall_s: float


def fly(path: str | Path, upload: UploadOptions, options: FlyOptions, log: EventLog, *,
        time_limit: float | None = None, status: Callable[[LiveFlight], None] | None = None,
        say: Callable[[str], None] | None = None, plan: Plan | None = None,
        scenario: ScenarioSpec | None = None) -> FlightResult:
    """Plan and upload, arm and AUTO, then follow the flight and re-plan on conflicting contacts.
    `scenario`: `path` already loaded; `upload.uav`: the one UAV to fly when the scenario has several."""
    connect, uav = upload.connect, upload.uav
    t0 = time.monotonic()
    scenario = scenario or read_scenario(path)
    if options.replan and scenario.search is not None:
        raise FlightError("Live re-planning of search patterns is not built yet: a re-plan would fly "
                          "straight to the base and drop the rest of the search. Nothing was uploaded; "
                          "fly the search without --replan.")
    targets = select_targets(scenario, connect, uav)
    if len(targets) != 1:
        raise FlightError(f"gcs fly follows one UAV at a time; this scenario has {len(targets)} "
                          f"({', '.join(t.name for t in targets)}): pick one with --uav NAME "
                          "(plan-and-upload uploads several to their own vehicles). Nothing was uploaded.")
    with contextlib.ExitStack() as closing:  # the radar port and the vehicles, however it ends
        lines: RadarLines | None = None
        sighted = options.sighted
        if options.radar_udp or options.radar_port is not None:
            radar = options.radar_port or open_line_port(str(options.radar_udp))
            closing.callback(radar.close)
            log.write("radar_port", address=list(radar.address))
            home = scenario.problem.home
            lines = RadarLines(radar, LocalFrame(home.lat, home.lon, home.alt).point_to_local, log)
            lines.listen(options.radar_wait_s)
            sighted = _both(options.sighted, lines.heard)
        run = plan_and_upload(path, upload, time_limit=time_limit, say=say, plan=plan, scenario=scenario,
                              sighted=sighted)
        closing.callback(run.close)
        p = run.plan
        log.write("plan", status=p.status, objective=p.objective, mip_gap=p.mip_gap,
                  solve_time_s=p.solve_time_s, safe=p.safe)
        for o in run.outcomes:
            log.write("upload", uav=o.target.name, ok=o.ok, seconds=round(o.seconds, 4), counts=o.counts,
                      error=o.error)
        (name, vehicle), = run.ports.items()
        uav_index = next(i for i, u in enumerate(p.uavs) if u.name == name)
        missions, index_map = run.converted[name]
        problem = run.scenario.problem
        if sighted is not None:  # what was planned round before the flight stays avoided in it
            s0 = p.uavs[uav_index].samples[0]
            problem = with_sighted(problem, [(s0.x, s0.y)], sighted, None)
        frame = LocalFrame(p.home.lat, p.home.lon, p.home.alt)
        autopilot = vehicle.link.vehicle.autopilot if vehicle.link.vehicle else "ardupilot"

        def converter(new: Plan) -> tuple[MissionSet, dict[int, int]]:
            # No closing item: a straight RTL or a loiter at the goal may cross what the radar found;
            # at the end the autopilot does its own default (ArduPlane: RTL, PX4: hold).
            ms, imap = convert(new, new.uavs[0].name, autopilot=autopilot,
                               tolerance=problem.planner.waypoint_tolerance, takeoff=False, fence=False,
                               end="none")
            # Only the mission changes in flight; fence and rally stay as verified at the start.
            return MissionSet(mission=ms.mission), imap

        settings = dataclasses.replace(options.settings, enabled=options.replan)
        if settings.loiter_bank_deg is None and vehicle.limits is not None and vehicle.limits.bank_deg:
            settings = dataclasses.replace(settings, loiter_bank_deg=bank_of(vehicle.limits, 45.0))
        flight = LiveFlight(
            vehicle=vehicle, plan=p, index_map=index_map, missions=missions,
            replanner=MilpReplanner(problem, uav_index, time_limit=options.replan_time_limit),
            fallbacks=rungs(problem, uav_index, settings) if options.fallback else (),
            converter=converter, safety=plan_safety,
            tracker=ContactTracker(policy=options.policy, move_threshold_m=options.move_threshold_m),
            to_local=frame.point_to_local, to_global=frame.point_to_geodetic, settings=settings, log=log,
            say=say or (lambda _text: None),
            known_polygons=[o.polygon for o in problem.known_obstacles], uav_index=uav_index,
            in_place=autopilot == "ardupilot",
            guidance=guidance_of(vehicle) if autopilot == "ardupilot" else None,
            # The link's own measure of how long an upload takes, until re-plans measure theirs.
            timings=ReplanTimings(upload_s=next((o.seconds for o in run.outcomes if o.target.name == name),
                                                0.0)),
        )
        poll = lines.poll if lines is not None else None
        if options.contact_source is not None:
            poll = _with_source(poll, options.contact_source, flight)
        if options.arm:
            vehicle.arm(on_message=flight.handle, wait_s=options.arm_wait_s)
            log.write("arm", uav=name)
            if name in run.airborne:
                start = p.uavs[uav_index].samples[0]
                wait_for_start(vehicle.recv, flight.handle, lambda: _where(flight),
                               (start.x, start.y, start.vx, start.vy), clock=time.monotonic,
                               timeout_s=JOIN_TIMEOUT_S, name=name)
                log.write("join", uav=name, at=[start.x, start.y])
            vehicle.set_mode("AUTO", on_message=flight.handle)
            heard = len(flight.said)  # what it says while confirming goes into the error itself
            try:
                vehicle.confirm_mode("AUTO", on_message=flight.handle)
            except CommandError as exc:
                vehicle.disarm(on_message=flight.handle)  # armed on the ground a moment ago
                log.write("mode_refused", uav=name, mode="AUTO", message=str(exc))
                said = flight.said[:heard][-4:]
                why = f" Before that it said: {' / '.join(said)}." if said else ""
                if flight.mission_state == MISSION_STATE_NO_MISSION:
                    # PX4 reports its feasibility check's verdict only here (the reason goes out
                    # as a MAVLink EVENT, not a STATUSTEXT).
                    why += (" It reports the uploaded mission as no mission: its own mission check "
                            "refused it (PX4 fixed-wing: a mission without a landing, when "
                            "MIS_TKO_LAND_REQ asks for one; or a waypoint outside the geofence).")
                raise FlightError(f"{exc}{why} It was disarmed again and holds the verified mission; "
                                  "nothing was flown.") from None
            log.write("mode", uav=name, mode="AUTO")
        flight_timeout = options.timeout_s or _default_timeout(p)
        complete = follow(flight, timeout_s=flight_timeout, poll=poll, status=status)
        # the track as the vehicle reported it, local metres: what was flown against what was planned
        log.write("track", uav=name, points=[[round(x, 1), round(y, 1)] for x, y in flight.track])
        log.write("end", uav=name, complete=complete, replans=len(flight.replans),
                  verified=sum(r.status == ReplanStatus.VERIFIED for r in flight.replans))
        return FlightResult(run=run, flight=flight, complete=complete, wall_s=time.monotonic() - t0)


JOIN_TIMEOUT_S = 90.0  # wall s for a flying vehicle to come by its plan's start
HOLD_RADIUS_M = 80.0  # the loiter a flying vehicle is planned from


def with_sighted(problem: Problem, starts: Sequence[tuple[float, float]],
                 sighted: Callable[[tuple[float, float]], Sequence[Contact]],
                 say: Callable[[str], None] | None) -> Problem:
    """The problem with each contact seen from a start as a known square obstacle (thesis 3.9)."""
    seen: dict[str, Contact] = {}
    known = [o.shape for o in problem.known_obstacles]
    for start in starts:
        for c in sighted(start):
            if not any(k.contains(Point(c.position)) for k in known):  # one it knows already
                seen.setdefault(c.id, c)
    if not seen:
        return problem
    default = ReplanSettings().contact_half_size
    extra = tuple(Obstacle(polygon=square(c.position, c.half_size if c.half_size is not None else default),
                           name=f"contact {c.id}") for c in seen.values())
    if say is not None:
        say(f"{len(seen)} contact(s) seen before the flight ({', '.join(seen)}) are planned round as "
            "obstacles")
    return dataclasses.replace(problem, obstacles=(*problem.obstacles, *extra))


def _holds_for_plan(problem: Problem, targets: Sequence[UavTarget], ports: dict[str, LinkVehicle],
                    found: Prepared, say: Callable[[str], None] | None) -> dict[int, tuple[float, float]]:
    """Each flying vehicle put on a clear loiter (gcs.flight.join.hold_for_plan): its centre."""
    frame = LocalFrame(problem.home.lat, problem.home.lon, problem.home.alt)
    polygons = [o.polygon for o in problem.known_obstacles]
    circles: dict[int, tuple[float, float]] = {}
    for t in targets:
        if t.name not in found.airborne or t.name not in ports:
            continue
        u = found.problem.uavs[t.index]
        bank = bank_of(ports[t.name].limits, 45.0)
        hold = hold_for_plan(ports[t.name], u.start[:2], u.start[2:], polygons, radius=HOLD_RADIUS_M,
                             margin=max(problem.planner.clearance, 20.0), altitude=problem.vehicle.altitude,
                             frame=frame, clock=time.monotonic, name=t.name, bank_deg=bank,
                             wind=found.problem.wind.velocity)
        circles[t.index] = hold.centre
        if say is not None:
            say(f"{t.name}: flying; put on a {HOLD_RADIUS_M:.0f} m loiter at ({hold.centre[0]:.0f}, "
                f"{hold.centre[1]:.0f}) in GUIDED to be planned from ({hold.why})")
    return circles


def _where(f: LiveFlight) -> tuple[tuple[float, float], tuple[float, float], float, float] | None:
    if f.pose is None or len(f.track) < 2:
        return None
    return (f.pose.x, f.pose.y), f.velocity, f.clock_rate(), math.dist(f.track[-1], f.track[-2])


def _default_timeout(plan: Plan) -> float:
    duration = max((u.samples[-1].t for u in plan.uavs if u.samples), default=60.0)
    return 3.0 * duration + 60.0


def _with_source(poll: Callable[[], list] | None, source: Callable[[LiveFlight], Sequence[Contact]],
                 flight: LiveFlight) -> Callable[[], list]:
    def both() -> list:
        return [*(poll() if poll else ()), *source(flight)]
    return both


def _both(a: Callable[[tuple[float, float]], Sequence[Contact]] | None,
          b: Callable[[tuple[float, float]], Sequence[Contact]] | None,
          ) -> Callable[[tuple[float, float]], Sequence[Contact]] | None:
    """Contacts sighted by either sensor."""
    if a is None or b is None:
        return a or b
    return lambda start: [*a(start), *b(start)]


load = read_scenario  # the name gcs.demo and bench/replan_bench.py import

__all__ = ["FlyOptions", "FlightResult", "GcsError", "MilpReplanner", "ScenarioSpec", "UploadOptions",
           "UploadRun", "convert", "fly", "load", "plan_and_upload", "plan_problem", "plan_safety",
           "select_targets"]
