"""The re-plan ladder for one contact in the way (thesis 4.2-4.3, fig. 4.8).

The MILP re-plan first, then each fallback rung while there is time before the vehicle reaches
the contact; every plan is checked (samples against the true obstacles, then its items flown by a
bank-limited model), uploaded and verified like the first. If none is verified in time the vehicle
holds (`gcs.flight.hold`) and re-plans from there (`resume`) until one is. Every step is logged
with its reason; nothing counts as done before the vehicle has verified it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from gcs.contacts import Contact
from gcs.errors import GcsError
from gcs.flight.contact_regions import avoid_square
from gcs.flight.flight_view import FlightView
from gcs.flight.hold import command_hold, pick_hold
from gcs.flight.inflight import keep_flown_prefix
from gcs.flight.ports import KEPT, Polygon, ReplanFailed, ReplanRecord, ReplanStatus, Rung, State
from gcs.flight.prediction import command_s, flown_entry, guided_entry, lead, start_state, time_to_conflict
from gcs.flight.progress import passed_waypoints
from missions.items import MissionSet
from planning.plan import Plan

UPLOAD_FAILURES = (ReplanStatus.UPLOAD_FAILED, ReplanStatus.UPLOAD_FAILED_UNKNOWN)
JOIN_WAIT_S = 60.0  # vehicle s a hold waits for the vehicle to join its circle before re-planning anyway


def replan(f: FlightView, c: Contact, where: tuple[float, float], *, resume: bool = False) -> ReplanRecord:
    """Climb the ladder for contact `c` (seen with the vehicle at `where`); hold if no rung's plan
    is verified before the vehicle would reach the contact."""
    t0 = f.clock() if resume else c.t
    if f.pose is None:
        return record(f, c, where, ReplanStatus.NO_POSITION, t0, 0.0,
                      "no vehicle position yet; not re-planned")
    if f.vehicle_clock.rate_measured is None and f.settings.clock_rate is None:
        # One fix gives no clock rate (a simulator may run faster than the wall), and the start
        # state predicted without it could be far off: wait for the next fix and sighting.
        return record(f, c, where, ReplanStatus.NO_POSITION, t0, 0.0,
                      "one vehicle position so far, not enough to predict its state; "
                      "re-planned at the next sighting")
    active = f.tracker.active(f.vehicle_now())
    truth = f.truth()
    rate = f.clock_rate()
    path = f.flown_path()
    f.passed(passed_waypoints(path, f.index_map, f.current_seq))
    if resume:
        deadline = f.clock() + f.settings.hold_budget_s
    else:
        ttc = time_to_conflict(f, active)
        # Plan while the vehicle can still be turned away in time, the upload that follows
        # included; never past the budget.
        deadline = min(c.t + f.settings.budget_s,
                       f.clock() + max(0.0, (ttc - f.settings.reserve_s) / rate - f.timings.upload_s - 0.05))
    cap = getattr(f.replanner, "time_limit", 0.5 * f.settings.budget_s)
    first = Rung(name="milp", planner=f.replanner, time_cap_s=min(cap, f.settings.budget_s))
    rungs = [first, *f.fallbacks]
    rec: ReplanRecord | None = None
    for i, rung in enumerate(rungs):
        if rung.from_hold and not resume:
            continue
        left = deadline - f.clock()
        if i > 0 and left <= 0.02 and not (rung.quick or rung.from_hold):
            f.log.write("fallback", uav=f.vehicle.name, id=c.id, rung=rung.name, status="skipped",
                        reason=f"no time left before the vehicle reaches the contact ({left:.2f} s)")
            continue
        limit = min(max(rung.time_cap_s, f.settings.hold_plan_s) if resume else rung.time_cap_s,
                    max(left, 0.05))
        # Predicted anew for every rung: the vehicle flew on while the rungs before it planned.
        # The plan is made current when the vehicle gets to its start, not before (a plan ready
        # early, from a vehicle still short of that point, would cut the corner onto it). Only
        # where an upload keeps the items being flown (ArduPilot): elsewhere it is flown at once.
        start, commit_at = start_state(f), (f.vehicle_now() + lead(f) if f.in_place else None)
        if f.climb_out_end() is not None and not resume:
            commit_at = None  # the new route follows the take-off being flown: nothing to wait for
        if resume:
            # From the hold: plan from where the circling vehicle will be once this rung has had its
            # whole time, the upload and the commands; a plan ready sooner waits there for it.
            ahead = (limit + f.timings.upload_s + command_s(f)) * rate
            start, commit_at = start_state(f, lead_s=ahead), f.vehicle_now() + ahead
        if not resume and f.holding is None and f.climb_out_end() is None:
            why = _late(f, active, limit)
            if why is not None:
                escape = pick_hold(f)
                if escape.clear:
                    command_hold(f, c, why, hold=escape)
                    return record(f, c, where, ReplanStatus.ESCAPED, t0, 0.0,
                                  f"turned away first: {why}; re-planned from the hold", rung="escape")
                f.log.write("fallback", uav=f.vehicle.name, id=c.id, rung="escape", status="unclear",
                            reason=f"{why}, but no clear hold is left now either ({escape.why}): planning on")
        avoid = [*f.known_polygons, *(avoid_square(k, start, f.settings, rung.margin) for k in active)]
        rec = try_rung(f, rung, c, where, t0, start, avoid, truth, limit, resume, commit_at)
        if rec.status == ReplanStatus.VERIFIED:
            return rec
        if i + 1 < len(rungs):
            f.log.write("fallback", uav=f.vehicle.name, id=c.id, rung=rung.name, status=rec.status,
                        reason=rec.message)
        if rec.status in UPLOAD_FAILURES or rec.status == ReplanStatus.SET_CURRENT_FAILED:
            break  # the link or the vehicle refuses missions: another plan would fare no better
        if rec.status == ReplanStatus.STALE:
            break  # the vehicle already holds: re-plans go on from there
    assert rec is not None
    if resume or rec.status in (ReplanStatus.UPLOAD_FAILED_UNKNOWN, ReplanStatus.STALE):
        return rec
    if time_to_conflict(f, active) > _another_try_s(f):
        # Time enough for another try on a later sighting before a hold is needed.
        return rec
    command_hold(f, c, f"no re-plan was verified ({rec.status}: {rec.message})")
    return rec


def _another_try_s(f: FlightView) -> float:
    """Vehicle seconds from a contact beyond which a failed ladder needs no hold yet: a later
    sighting's retry, the whole ladder again and the hold's reserve still fit."""
    return f.settings.retry_after_s + f.settings.reserve_s + lead(f) + f.settings.budget_s * f.clock_rate()


def _late(f: FlightView, active: Sequence[Contact], limit: float) -> str | None:
    """Why a rung given `limit` wall seconds could leave the vehicle with no way out, or None: the
    vehicle flies on for the rung, its upload and commands (thesis 4.2); if it could then be close
    enough to the contact to need a hold, that hold must still be clear from where it will be.
    Otherwise it turns away now, and plans from the hold while it circles (never late)."""
    rate = f.clock_rate()
    spend = (limit + f.settings.overrun_s + f.timings.upload_s + command_s(f)) * rate
    ttc = time_to_conflict(f, active)
    if ttc - spend > _another_try_s(f):
        return None  # time for this rung and another try before any hold is needed
    later = pick_hold(f, start_state(f, lead_s=spend, capped=False))
    if later.clear:
        return None
    return (f"it is {max(ttc, 0.0):.1f} s ahead, and after the {spend:.1f} s a re-plan may take (vehicle "
            "time) no clear hold would be left")


def try_rung(f: FlightView, rung: Rung, c: Contact, where: tuple[float, float], t0: float, start: State,
             avoid: Sequence[Polygon], truth: Sequence[Polygon], limit: float, resume: bool,
             commit_at: float | None = None) -> ReplanRecord:
    """Plan with one rung, check, upload, verify and make the new mission current (not before the
    vehicle time `commit_at`, when the vehicle reaches the predicted start, if given)."""
    flown_from: list[State] = []  # the state the new mission is judged flown from, once uploaded

    def done(status: ReplanStatus, plan_time: float, message: str,
             plan: Plan | None = None) -> ReplanRecord:
        return record(f, c, where, status, t0, plan_time, message, plan, rung=rung.name, resume=resume,
                      start=start, flown_from=flown_from[0] if flown_from else None)

    p0 = f.clock()
    try:
        # A waypoint already flown past is not flown to again.
        plan = rung.planner(start, avoid, limit, visited=frozenset(f.visited_waypoints))
    except ReplanFailed as exc:
        return done(exc.status, f.clock() - p0, f"re-plan failed ({exc.reason}); {KEPT}")
    plan_time = f.clock() - p0
    unsafe = f.safety(plan, truth)
    if unsafe:
        return done(ReplanStatus.UNSAFE, plan_time, f"re-plan is unsafe ({unsafe}); {KEPT}")
    try:
        missions, index_map = f.converter(plan)
    except GcsError as exc:
        return done(ReplanStatus.CONVERT_FAILED, plan_time, f"{exc}; {KEPT}")
    hit = flown_entry(f, plan, index_map, start, truth)
    if hit is not None:
        speed = math.hypot(*start[2:])
        return done(ReplanStatus.UNFLYABLE, plan_time,
                    f"flying its items from ({start[0]:.0f}, {start[1]:.0f}) at {speed:.0f} m/s with a "
                    f"{f.settings.max_bank_deg:.0f}-degree bank limit would enter an obstacle at "
                    f"({hit[0]:.0f}, {hit[1]:.0f}); {KEPT}")
    entry = guided_entry(f, plan, missions.mission, index_map, start, truth)
    if entry is not None:
        return done(ReplanStatus.UNFLYABLE, plan_time,
                    f"as the autopilot's guidance flies its items (turning early at each), it would "
                    f"enter an obstacle by {entry[1]:.0f} m; {KEPT}")
    climbing = f.climb_out_end()
    if f.in_place or climbing is not None:
        # (on PX4 only the take-off being flown is kept: the route after it is the new plan's)
        # (a take-off not begun yet is kept too: the new route starts where its climb-out ends)
        kept = max(f.current_seq, climbing[0]) if climbing is not None else f.current_seq
        missions, index_map = keep_flown_prefix(f.missions, kept, missions, index_map, home=f.in_place)
    try:
        upload_s = f.vehicle.upload(missions, backup=f.missions)
    except GcsError as exc:
        report = getattr(exc, "report", None)
        if report is not None and report.attempts > 0 and not report.restored:
            # The session could not put the previous mission back: say so, claim nothing.
            return done(ReplanStatus.UPLOAD_FAILED_UNKNOWN, plan_time,
                        f"upload failed and the vehicle's mission is not known to be either the "
                        f"old or the new one ({exc})")
        return done(ReplanStatus.UPLOAD_FAILED, plan_time, f"upload failed ({exc}); {KEPT}")
    f.timings.uploaded(upload_s)
    # What the vehicle said while the upload ran is about the mission it flew then: taken under the
    # new mission's numbering, an old item reached reads as the new plan's last (seen on ArduPlane:
    # "reached item 5, the plan's last" from 300 m short of its goal, mid-upload).
    f.drain(limit=100_000)
    f.adopt(plan, index_map, missions)
    ready_s = f.clock() - t0  # planned and uploaded: what the next re-plan's lead is judged by
    if commit_at is not None:
        _wait_until(f, commit_at - command_s(f) * f.clock_rate())
    # Judged against what is known now: contacts that arrived while it planned, uploaded and waited
    # were remembered but not planned round, and once seen they cause no re-plan of their own.
    late = _entered_from_now(f, plan, missions, index_map, start, f.truth(), flown_from)
    if late is not None:
        # Planning and upload took longer than predicted: from where the vehicle really is now its
        # turn onto the new route would cut into an obstacle. It holds instead (the new mission
        # stays stored but is not flown from here); re-plans from the hold start from the truth.
        # A vehicle already holding was not sent back to AUTO: it circles on.
        if f.holding is None:
            command_hold(f, c, f"the vehicle is not where the re-plan starts ({late})")
        return done(ReplanStatus.STALE, plan_time, f"new mission verified but {late}; the vehicle holds",
                    plan)
    # A take-off being flown stays current: the new route begins where its climb-out ends.
    seq = climbing[0] if climbing is not None else f.first_item_ahead()
    c0 = f.clock()
    try:
        f.vehicle.set_current(seq)
        if f.holding is not None:
            f.vehicle.set_mode("AUTO")
    except GcsError as exc:
        return done(ReplanStatus.SET_CURRENT_FAILED, plan_time,
                    f"new mission verified but setting item {seq} (and AUTO) failed ({exc})", plan)
    took = f.clock() - c0
    f.timings.commanded(took)
    resumed = " and AUTO resumed from the hold" if f.holding is not None else ""
    f.now_flying(seq)
    what = f"new mission verified ({upload_s:.2f} s upload, {rung.name}), current item {seq}{resumed}"
    rec = done(ReplanStatus.VERIFIED, plan_time, what, plan)
    if not resume:
        # What this re-plan took (without waiting for the vehicle to reach its start), in vehicle
        # seconds, is the best guess for the next one.
        f.timings.replanned((ready_s + took) * f.clock_rate())
    return rec


def _wait_until(f: FlightView, vehicle_s: float) -> None:
    """Take the vehicle's messages (fixes, contacts to remember) until its clock reaches `vehicle_s`."""
    wall_end = f.clock() + max(0.0, vehicle_s - f.vehicle_now()) / f.clock_rate() + 1.0
    while f.vehicle_now() < vehicle_s and f.clock() < wall_end:
        msg = f.vehicle.recv(0.05)
        if msg is not None:
            f.take(msg)


def _entered_from_now(f: FlightView, plan: Plan, missions: MissionSet, index_map: Any, start: State,
                      truth: Sequence[Polygon], out: list[State]) -> str | None:
    """Why flying `plan`'s items from the vehicle's state once the commands are through (fresh
    telemetry taken; a holding vehicle circles on meanwhile) would enter an obstacle, or None:
    flown bank-limited, and by the autopilot's own guidance where it is modelled. That state is
    appended to `out`, for the log."""
    f.drain()
    now = start_state(f, lead_s=command_s(f) * f.clock_rate())
    out.append(now)
    where = (f"from ({now[0]:.0f}, {now[1]:.0f}), where it is now (the plan starts at ({start[0]:.0f}, "
             f"{start[1]:.0f}))")
    hit = flown_entry(f, plan, index_map, now, truth)
    if hit is not None:
        return f"{where}, its items would enter an obstacle at ({hit[0]:.0f}, {hit[1]:.0f})"
    entry = guided_entry(f, plan, missions.mission, index_map, now, truth)
    if entry is not None:
        return f"{where}, its guidance would fly its items {entry[1]:.0f} m into an obstacle"
    return None


def resume(f: FlightView) -> ReplanRecord | None:
    """From the hold, try the ladder's plans again every retry interval (vehicle time)."""
    held = f.holding
    assert held is not None
    if f.vehicle_now() - held.last_try_s < f.settings.retry_after_s or f.pose is None:
        return None
    if (held.hold.kind == "loiter" and f.vehicle_now() - held.last_try_s < JOIN_WAIT_S
            and math.dist((f.pose.x, f.pose.y), held.hold.centre) > 1.5 * f.settings.loiter_radius):
        # Not on its circle yet: where it joins it is a guess; once circling, its way is known and
        # a re-plan can start from a point on it however long the planner takes.
        return None
    tries = f.try_from_hold()
    rec = replan(f, held.contact, (f.pose.x, f.pose.y), resume=True)
    if rec.status != ReplanStatus.VERIFIED and tries >= f.settings.max_resumes:
        assert f.holding is not None
        doing = "returning to launch" if f.holding.hold.kind == "rtl" else "loitering"
        cx, cy = f.holding.hold.centre
        f.give_up(f"no safe route from the hold was found in {tries} tries (last: {rec.message}); the "
                  f"vehicle is left {doing} at ({cx:.0f}, {cy:.0f}) for the operator")
    return rec


def record(f: FlightView, c: Contact, where: tuple[float, float], status: ReplanStatus, t0: float,
           plan_time: float, message: str, plan: Plan | None = None, *, rung: str = "milp",
           resume: bool = False, start: State | None = None, flown_from: State | None = None) -> ReplanRecord:
    """Keep and log one attempt; latency runs from `t0` (the contact's arrival, or the attempt).
    `flown_from`: the state a verified plan was judged from when it was made current."""
    rec = ReplanRecord(contact=c, vehicle_at=where, status=status, latency_s=f.clock() - t0,
                       plan_time_s=plan_time, message=message, plan=plan, rung=rung, resume=resume)
    f.keep(rec)
    extra: dict[str, Any] = {"start": [round(v, 2) for v in start]} if start is not None else {}
    if flown_from is not None:
        extra["flown_from"] = [round(v, 2) for v in flown_from]
    if c.id in f.first_conflict:
        # From the first sighting that was in the way: retries and rungs included.
        extra["since_first_s"] = round(f.clock() - f.first_conflict[c.id], 4)
    f.log.write("replan", uav=f.vehicle.name, latency_s=round(rec.latency_s, 4),
                contact=[c.x, c.y], id=c.id, status=status, plan_time_s=round(plan_time, 4),
                rung=rung, resume=resume, message=message, **extra)
    return rec
