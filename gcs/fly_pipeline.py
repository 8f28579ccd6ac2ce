"""`gcs fly`: plan and upload, arm and AUTO, then follow the flight and re-plan on contacts.

The upload is gcs.pipeline's; the live flight is gcs.flight's LiveFlight, driven by `follow`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gcs.contacts import Contact, ContactTracker, Policy
from gcs.flight import (
    EventLog,
    FlightError,
    LiveFlight,
    ReplanSettings,
    ReplanStatus,
    follow,
)
from gcs.flight.as_flown_check import guidance_of
from gcs.flight.join import wait_for_start
from gcs.flight.progress import MISSION_STATE_NO_MISSION
from gcs.flight.radar_lines import RadarLines
from gcs.flight.replan_timings import ReplanTimings
from gcs.flight.replanners import MilpReplanner, rungs
from gcs.flight.vehicle_limits import bank_of
from gcs.link import LinePort, open_line_port
from gcs.mav_command import CommandError
from gcs.pipeline import UploadOptions, UploadRun, convert, plan_and_upload, plan_safety, select_targets
from gcs.read_and_plan import read_scenario
from gcs.vehicle_starts import with_sighted
from missions.items import MissionSet
from planning.geodesy import LocalFrame
from planning.plan import Plan
from planning.scenario_spec import ScenarioSpec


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
