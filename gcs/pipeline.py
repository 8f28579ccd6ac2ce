"""Scenario -> Plan -> MissionSet -> vehicles: the work behind `gcs plan-and-upload`, and the
upload that `gcs fly` (gcs.fly_pipeline) and the demo begin with.

Each step is a function of the previous step's value; the planners stay pure (no clocks, no I/O)
and everything that talks to a vehicle goes through gcs.flight's LinkVehicle over gcs.link. Where
each vehicle begins (on the ground, or from a loiter) is gcs.vehicle_starts'.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcs.contacts import Contact
from gcs.errors import GcsError
from gcs.flight import (
    FlightError,
    LinkVehicle,
    Polygon,
    UavTarget,
    UploadOutcome,
    require_all,
    uav_targets,
    upload_all,
)
from gcs.flight.as_flown_check import check_as_flown, guidance_of, lacking_as_flown, room_to_fly
from gcs.flight.vehicle_state import Prepared
from gcs.link import open_link
from gcs.read_and_plan import plan_scenario, read_scenario, with_scenario_area
from gcs.transfer.base import TransferConfig
from gcs.transfer.native_backend import NativeBackend
from gcs.vehicle_starts import (
    AIRBORNE_LEAD_S,
    AIRBORNE_START_TOLERANCE_M,
    AIRBORNE_TRIES,
    UPLOAD_LEAD_S,
    holds_for_plan,
    prepared_problem,
    round_the_loiter,
    with_sighted,
)
from missions.convert import ConversionError, ConvertOptions
from missions.items import MissionSet
from missions.vehicle_missions import FenceOptions, uav_missions
from planning.plan import Plan
from planning.problem import Problem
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
        prepared = prepared_problem(problem, targets, opener, say, wind_given=wind_given, lead_wall_s=lead)
        if sighted is not None:
            starts = [prepared.problem.uavs[t.index].start[:2] for t in targets]
            problem = with_sighted(problem, starts, sighted, say)
            # the first plan's problem too (a vehicle on the ground is planned from it as it is);
            # the vehicles' fit changes no obstacle, so the sensor is not asked twice
            seen = dataclasses.replace(prepared.problem, obstacles=problem.obstacles)
            prepared = dataclasses.replace(prepared, problem=seen)
        circles = holds_for_plan(problem, targets, ports_seen, prepared, say) if prepared.airborne else {}

        def prepare_now(phase_deg: float = 0.0) -> Prepared:
            """The vehicles' state as it is now, from the loiter `phase_deg` on round it."""
            now = prepared_problem(problem, targets, opener, None, wind_given=wind_given, lead_wall_s=lead,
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
                plan, prepared = round_the_loiter(prepared, plan_from, prepare_now, say)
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

load = read_scenario  # the name gcs.demo and bench/replan_bench.py import

__all__ = ["GcsError", "ScenarioSpec", "UploadOptions", "UploadRun", "convert", "load", "plan_and_upload",
           "plan_problem", "plan_safety", "select_targets"]
