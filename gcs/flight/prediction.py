"""Where the vehicle will be: it keeps flying while we plan and upload (thesis 4.2), so a re-plan
starts from a predicted state and is judged by how a fixed-wing would fly its items."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from gcs.contacts import Contact
from gcs.flight.contact_regions import way_region
from gcs.flight.flight_view import FlightView
from gcs.flight.ports import Polygon, State
from gcs.flight.progress import MAV_CMD_NAV_TAKEOFF
from missions.as_flown import clearance_of, mission_legs
from missions.items import RawItem
from planning.fixed_wing import flown_conflict, fly_towards, predict_on_circle, time_to_entry
from planning.plan import Plan
from planning.tracking import fly


def lead(f: FlightView) -> float:
    """Vehicle seconds a re-plan is expected to take (ReplanTimings.lead)."""
    return f.timings.lead(f.settings, f.clock_rate())


def command_s(f: FlightView) -> float:
    """Wall seconds the commands that change what the vehicle flies are expected to take."""
    return f.timings.command(f.settings)


def start_state(f: FlightView, lead_s: float | None = None, *, capped: bool = True) -> State:
    """Where the vehicle will be after the expected latency (vehicle seconds): flying its path
    (or its hold circle) from its present position, heading and speed, as a fixed-wing does --
    turning towards its next item no faster than its bank limit allows. So a vehicle heading
    away from the path (just after take-off, or swinging wide of a corner) is predicted where it
    really goes, not on the path. `capped`: no further ahead than the settings' max_lead_s (a
    start to plan from); uncapped, where a way out must be judged however late it comes."""
    assert f.pose is not None
    climbing = f.climb_out_end()
    if climbing is not None and f.holding is None:
        return climbing[1]  # the take-off is flown to its end before any turn: the plan starts there
    ahead = lead(f) if lead_s is None else lead_s
    # The last fix is older than now when messages queued behind a re-plan: fly that too.
    stale = f.stale_s()
    if f.holding is not None:
        centre = f.holding.hold.centre
        if math.dist((f.pose.x, f.pose.y), centre) > 1.5 * f.settings.loiter_radius:
            # Still on its way to the hold: it flies towards the centre, not round a circle that
            # wide (predicted so, a start could land inside an obstacle the vehicle flies past).
            seconds = min(ahead + stale, f.settings.max_lead_s)
            return fly_towards((f.pose.x, f.pose.y), f.velocity, [centre], seconds,
                               max_bank_deg=f.settings.max_bank_deg, wind=f.wind.plan_wind)
        # On its circle the vehicle's way is known however far ahead: no cap.
        return predict_on_circle((f.pose.x, f.pose.y), f.velocity, centre, ahead + stale)
    ahead = min(ahead + stale, f.settings.max_lead_s) if capped else ahead + stale
    samples = f.flown_path().samples
    seq = f.first_item_ahead()
    k = f.index_map.get(seq, len(samples) - 1)
    targets = [(q.x, q.y) for q in samples[k:]]
    item = next((i for i in f.missions.mission if i.seq == f.current_seq), None)
    if item is not None and item.command == MAV_CMD_NAV_TAKEOFF:
        targets = []  # a take-off climbs straight ahead until its altitude, turning for nothing
    return fly_towards((f.pose.x, f.pose.y), f.velocity, targets, ahead, max_bank_deg=f.settings.max_bank_deg,
                       wind=f.wind.plan_wind)


def time_to_conflict(f: FlightView, active: Sequence[Contact]) -> float:
    """Vehicle seconds from now until the path flown enters any active contact's in-the-way
    region (the vehicle flew on since its last fix, while we planned)."""
    speed = max(math.hypot(*f.velocity), 1.0)
    path = f.remaining_path()
    ttc = min((time_to_entry(path, way_region(k, f.settings), speed) for k in active), default=math.inf)
    return ttc - f.stale_s()


def flown_entry(f: FlightView, plan: Plan, index_map: Mapping[int, int], start: State,
                truth: Sequence[Polygon]) -> tuple[float, float] | None:
    """Where the vehicle would enter an obstacle flying the new mission's items as a
    fixed-wing does (`planning.fixed_wing.fly_track`: bank-limited, drifting in the plan's wind) from the
    predicted start at its real speed; the plan's own samples are checked by `safety`, this checks
    the turns between its items."""
    samples = plan.uavs[0].samples
    seq0 = f.first_item_ahead(plan, index_map, (start[0], start[1]))
    targets = [(samples[index_map[q]].x, samples[index_map[q]].y) for q in sorted(index_map) if q >= seq0]
    speed = max(math.hypot(*f.velocity), math.hypot(start[2], start[3]))
    scale = speed / max(math.hypot(start[2], start[3]), 0.1)
    fly_from = (start[0], start[1], start[2] * scale, start[3] * scale)
    seconds = 1.5 * (samples[-1].t - samples[0].t) + 10.0
    return flown_conflict(fly_from, targets, truth, seconds=seconds, max_bank_deg=f.settings.max_bank_deg,
                          wind=f.wind.plan_wind)


def guided_entry(f: FlightView, plan: Plan, mission: Sequence[RawItem], index_map: Mapping[int, int],
                 now: State, truth: Sequence[Polygon]) -> tuple[int, float] | None:
    """(obstacle index, metres inside) where the autopilot's own guidance (`f.guidance`, ArduPlane's
    L1) would take the vehicle into an obstacle flying the new mission's items from its state
    `now`; None where it would not, or where there is no such model. Making an item current (and
    AUTO) clears ArduPlane's cross-track, so the first leg runs from where the vehicle is: the
    plan's own start may be metres away, and L1 swings wider than the bank-limited pursuit of
    `flown_entry` at a sharp first turn."""
    if f.guidance is None:
        return None
    seq0 = f.first_item_ahead(plan, index_map, (now[0], now[1]))
    legs = mission_legs(plan, mission, from_seq=seq0)
    wind = f.wind.plan_wind
    air = (now[2] - wind[0], now[3] - wind[1])
    heading = math.degrees(math.atan2(air[1], air[0]))
    track = fly(legs, (now[0], now[1]), heading, math.hypot(*air), f.guidance, origin=(now[0], now[1]),
                wind=wind).points
    return clearance_of(track, truth)[1]
