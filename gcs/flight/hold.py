"""The ladder's last rung: make the vehicle hold clear of every known obstacle, without a new
mission, and tell the operator. Re-plans from the hold (`gcs.flight.ladder.resume`) end it."""

from __future__ import annotations

import math

from gcs.contacts import Contact
from gcs.errors import GcsError
from gcs.flight.flight_view import FlightView
from gcs.flight.hold_circle import Hold, choose_hold
from gcs.flight.ports import KEPT, State
from gcs.flight.prediction import command_s, start_state
from planning.fixed_wing import turn_in_wind


def pick_hold(f: FlightView, at: State | None = None) -> Hold:
    """The hold the vehicle would fly from `at` (default: where it is once a hold command is
    through), clear of the known obstacles and the active contacts' true squares by the margin
    and by what the wind swells its loiter (planning.fixed_wing.turn_in_wind). Pure: nothing is sent."""
    assert f.pose is not None
    if at is None:
        # It flies on along its path while the command goes out: hold from that moment.
        at = start_state(f, lead_s=command_s(f) * f.clock_rate(), capped=False)
    polys = f.truth()
    wind = f.wind.plan_wind
    gust = max(0.0, math.hypot(*f.wind.estimate) - math.hypot(*wind)) if f.wind.estimate else 0.0
    velocity = (at[2], at[3]) if math.hypot(at[2], at[3]) > 0.5 else f.velocity
    bank = f.settings.loiter_bank_deg or f.settings.max_bank_deg
    turn_radius, widening = turn_in_wind(velocity, wind, bank_deg=bank, radius=f.settings.loiter_radius,
                                         gust=gust)
    return choose_hold((at[0], at[1]), velocity, polys, radius=f.settings.loiter_radius,
                       margin=f.settings.margin + f.settings.hold_extra_m + widening, turn_radius=turn_radius,
                       ccw=f.settings.loiter_ccw)


def command_hold(f: FlightView, c: Contact, why: str, hold: Hold | None = None) -> None:
    """Command the hold for contact `c` (in the way because `why`; `hold`: as picked, else picked
    now) and log and say it."""
    assert f.pose is not None
    hold = hold if hold is not None else pick_hold(f, None if f.holding is None else
                                                   (f.pose.x, f.pose.y, *f.velocity))
    lat, lon = f.to_global(*hold.centre) if f.to_global else (math.nan, math.nan)
    try:
        f.vehicle.hold(hold, lat, lon, f.plan.altitude, f.settings.loiter_radius)
    except GcsError as exc:
        msg = f"holding failed too ({exc}); {KEPT}, which may run into the contact"
        f.log.write("hold", uav=f.vehicle.name, id=c.id, status="failed", kind=hold.kind,
                    centre=list(hold.centre), reason=why, message=msg)
        f.say(f"{f.vehicle.name}: WARNING: {msg}. Take control.")
        return
    f.hold_for(hold, c)
    what = ("returning to launch" if hold.kind == "rtl"
            else f"loitering at ({hold.centre[0]:.0f}, {hold.centre[1]:.0f}) in GUIDED")
    msg = f"{what}: {hold.why}"
    f.log.write("hold", uav=f.vehicle.name, id=c.id, status="commanded", kind=hold.kind,
                centre=list(hold.centre), clear=hold.clear, clearance_m=round(hold.clearance_m, 1),
                reason=why, message=msg)
    f.log.write("mode", uav=f.vehicle.name, mode="RTL" if hold.kind == "rtl" else "GUIDED",
                source="ground station")
    f.say(f"{f.vehicle.name}: contact {c.id} at ({c.x:.0f}, {c.y:.0f}) is in the way and {why}; "
          f"the vehicle is {msg}.")


def hold_ring(hold: Hold, radius: float) -> list[tuple[float, float]]:
    """The loiter circle as a closed polyline, for the in-the-way test of a contact seen while holding."""
    cx, cy = hold.centre
    return [(cx + radius * math.cos(a / 16 * math.pi), cy + radius * math.sin(a / 16 * math.pi))
            for a in range(33)]
