"""Where each vehicle begins its plan: on the ground as it points, or flying, from a loiter.

What every vehicle reports (its limits, state and wind) goes into the problem before planning
(gcs.flight.vehicle_state). A flying vehicle is put on a clear loiter first, and its plan may
start from any point round it: the one whose track as flown keeps the model's clearance. Contacts
a sensor reports before the flight are planned round as known obstacles.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any

from shapely.geometry import Point

from gcs.contacts import Contact, square
from gcs.errors import GcsError
from gcs.flight import (
    FlightError,
    LinkVehicle,
    ReplanSettings,
    UavTarget,
)
from gcs.flight.join import hold_for_plan
from gcs.flight.vehicle_limits import LimitsError, bank_of, fit_to_vehicle, read_limits, read_param
from gcs.flight.vehicle_state import Prepared, VehicleState, read_state, with_vehicle_states
from missions.as_flown import MODEL_ERROR_M
from planning.geodesy import LocalFrame
from planning.plan import Plan
from planning.problem import Obstacle, Problem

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


def round_the_loiter(now: Prepared, plan_from: Callable[[Prepared], tuple[Plan, float]],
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


def prepared_problem(problem: Problem, targets: Sequence[UavTarget],
                     opener: Callable[[UavTarget], LinkVehicle], say: Callable[[str], None] | None,
                     wind_given: bool = True, lead_wall_s: float = 0.0,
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


def holds_for_plan(problem: Problem, targets: Sequence[UavTarget], ports: dict[str, LinkVehicle],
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
