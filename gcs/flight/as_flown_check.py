"""Missions checked as the autopilot's own guidance will fly them, before anything is sent.

The plan's safety check certifies its samples; ArduPlane's L1 guidance swings wide of the corners
of the thinned waypoints (missions/as_flown.py predicts how far). A first plan whose predicted
track comes closer to a true obstacle than that model's error is planned again with more room
(`room_to_fly`), and one that still lacks it is refused with a sentence (`check_as_flown`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

from gcs.flight.fleet import UavTarget
from gcs.flight.link_vehicle import LinkVehicle
from gcs.flight.ports import FlightError
from gcs.flight.vehicle_limits import bank_of
from missions.as_flown import MODEL_ERROR_M, as_flown
from missions.items import MissionSet
from planning.plan import Plan
from planning.problem import Problem
from planning.tracking import Guidance

ROOM_REPLANS = 3  # re-plans with more clearance when the mission as flown enters an obstacle
ROOM_STEP_M = 5.0  # beyond the depth of the entry, each time


def guidance_of(port: LinkVehicle) -> Guidance:
    """ArduPlane's L1 tuning as its vehicle reported it (defaults where it did not)."""
    limits = port.limits
    period = limits.l1_period if limits is not None and limits.l1_period else 15.0
    # (unknown: ArduPlane SITL's plane.parm, which the L1 model was fitted on)
    return Guidance.arduplane(navl1_period=period, roll_limit_deg=bank_of(limits, 65.0))


def room_to_fly(plan: Plan, problem: Problem, targets: Sequence[UavTarget],
                as_uploaded: Callable[[Plan, UavTarget], MissionSet], replan: Callable[[Problem], Plan],
                say: Callable[[str], None] | None,
                guidance: Callable[[UavTarget], Guidance] = lambda _t: Guidance.arduplane()) -> Plan:
    """The plan again with more clearance while the mission, as ArduPlane's L1 guidance flies it
    (missions/as_flown.py), comes closer to a true obstacle than the model's error (or enters
    one): each time by what it lacks and ROOM_STEP_M, up to ROOM_REPLANS times. More clearance can
    send the route another way with sharper turns (seen: 5.6 m as flown, then 0.4 m with 17 m more),
    so the plan that lacks least is kept; what still lacks room is refused by check_as_flown
    before anything is sent."""
    best: tuple[float, Plan] | None = None
    for attempt in range(ROOM_REPLANS + 1):
        lacking = lacking_as_flown(plan, targets, as_uploaded, guidance, say)
        if best is None or lacking < best[0]:
            best = (lacking, plan)
        if lacking == 0.0 or attempt == ROOM_REPLANS:
            break
        was = problem.planner.clearance
        clearance = was + lacking + ROOM_STEP_M
        if say is not None:
            say(f"Planning again with {clearance:.1f} m of clearance round the obstacles, so that the "
                f"track as flown keeps {MODEL_ERROR_M:g} m (was {was:g} m).")
        wider = None
        while wider is None:
            try:
                wider = replan(_with_clearance(problem, clearance))
            except FlightError as exc:
                if clearance - was <= 2 * ROOM_STEP_M:  # no plan with even a little more room
                    if say is not None:
                        say(f"With {clearance:.1f} m of clearance there is no plan ({exc}); keeping the best "
                            "so far.")
                    break
                # That much room closes the way: half as much may not (a gap narrower than asked).
                clearance = (was + clearance) / 2
                if say is not None:
                    say(f"With that much there is no plan; trying {clearance:.1f} m.")
        if wider is None:
            break
        problem = _with_clearance(problem, clearance)
        plan = dataclasses.replace(wider, extra={**wider.extra, "clearance_m": clearance})
    assert best is not None
    if best[1] is not plan and say is not None:
        say(f"Keeping the plan that comes nearest the {MODEL_ERROR_M:g} m as flown "
            f"({best[0]:.1f} m short of it)." if best[0] > 0 else
            f"Keeping the plan that keeps {MODEL_ERROR_M:g} m as flown.")
    return best[1]


def lacking_as_flown(plan: Plan, targets: Sequence[UavTarget],
                     as_uploaded: Callable[[Plan, UavTarget], MissionSet],
                     guidance: Callable[[UavTarget], Guidance] = lambda _t: Guidance.arduplane(),
                     say: Callable[[str], None] | None = None) -> float:
    """Metres the worst of `targets`' missions, as ArduPlane's L1 guidance flies them, lacks of
    the model's error from the true obstacles (0: every one keeps it); each short one is said."""
    lacking = 0.0
    for target in targets:
        flown = as_flown(plan, plan.uavs[target.index].name, as_uploaded(plan, target).mission,
                         guidance(target))
        if flown.shortfall() > 0.0:
            lacking = max(lacking, flown.shortfall())
            if say is not None:
                say(f"{flown.sentence()}.")
    return lacking


def _with_clearance(problem: Problem, clearance: float) -> Problem:
    return dataclasses.replace(problem, planner=dataclasses.replace(problem.planner, clearance=clearance))


def check_as_flown(plan: Plan, uav: str, missions: MissionSet, say: Callable[[str], None] | None,
                   clearance: float, guidance: Guidance | None = None) -> None:
    """Say how close the mission comes to the true obstacles as ArduPlane's L1 guidance flies it;
    FlightError, before anything is sent, where that track enters one or comes closer than the
    model's error (the plan's straight lines clear it, but the plane swings wide of the corners)."""
    flown = as_flown(plan, uav, missions.mission, guidance or Guidance.arduplane())
    lacking = flown.shortfall()
    if lacking == 0.0:
        if say is not None:
            say(f"{flown.sentence()}.")
        return
    room = math.ceil(clearance + lacking + ROOM_STEP_M)
    why = "" if flown.entry is not None else (
        f", closer than the {MODEL_ERROR_M:g} m the prediction may be off by, so the real track may "
        "enter one")
    raise FlightError(f"{flown.sentence()}{why}. Nothing was uploaded to {uav}. Plan with more room around "
                      f"the obstacles, e.g. [planner] clearance = {room} (now {clearance:g}).")
