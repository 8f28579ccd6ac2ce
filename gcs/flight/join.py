"""Starting a mission on a vehicle that is already flying: switch to AUTO as it passes the plan's
start, not whenever the upload happens to end.

The plan of a flying vehicle starts where it was predicted to be; planning and upload take a
while, and at a SITL's speed-up a tenth of a second of wall time is tens of metres. A vehicle
circling (ArduPlane's TAKEOFF or LOITER) comes by the start again each lap, so the switch waits
for it: when the vehicle, flown on by the command's latency, is at the start and heading its
way, AUTO begins with the plan's first waypoint just ahead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon

from gcs.flight.hold_circle import Hold, choose_hold
from gcs.flight.ports import FlightError
from gcs.flight.vehicle_events import PositionFix, event_of
from planning.fixed_wing import turn_in_wind

JOIN_TOLERANCE_M = 25.0  # from the plan's start, at the least
JOIN_HEADING_DEG = 45.0
COMMAND_LATENCY_S = 0.1  # wall s from the mode command to the vehicle flying it


def at_start(pose: tuple[float, float], velocity: tuple[float, float],
             start: tuple[float, float, float, float], *, lead_s: float, fix_spacing_m: float = 0.0) -> bool:
    """The vehicle, flown on straight for `lead_s` vehicle seconds, is within the tolerance of the
    start (half a fix's spacing, at the least JOIN_TOLERANCE_M) and heading within
    JOIN_HEADING_DEG of the plan's first velocity."""
    x = pose[0] + velocity[0] * lead_s
    y = pose[1] + velocity[1] * lead_s
    if math.dist((x, y), start[:2]) > max(JOIN_TOLERANCE_M, 0.6 * fix_spacing_m):
        return False
    if math.hypot(*velocity) < 1.0 or math.hypot(start[2], start[3]) < 1.0:
        return True
    return _heading_off(velocity, start) <= JOIN_HEADING_DEG


def _heading_off(velocity: tuple[float, float], start: tuple[float, float, float, float]) -> float:
    """Degrees between the vehicle's track and the plan's first velocity, 0 to 180."""
    turn = math.degrees(math.atan2(velocity[1], velocity[0]) - math.atan2(start[3], start[2]))
    return abs((turn + 180.0) % 360.0 - 180.0)


def wait_for_start(recv: Callable[[float], Any | None], on_message: Callable[[Any], None],
                   where: Callable[[], tuple[tuple[float, float], tuple[float, float], float, float] | None],
                   start: tuple[float, float, float, float], *, clock: Callable[[], float],
                   timeout_s: float, name: str) -> None:
    """Pass the vehicle's messages on until `where()` -- (position, velocity, clock rate, spacing
    of the last two fixes) -- says it is at the start; FlightError when it does not come by in
    `timeout_s` wall seconds (its mission is uploaded, but it keeps flying as it was)."""
    end = clock() + timeout_s
    closest = (math.inf, 0.0)  # (m, heading off deg) of its nearest pass, for the error
    while clock() < end:
        msg = recv(0.05)
        if msg is None:
            continue
        on_message(msg)
        if not isinstance(event_of(msg), PositionFix):
            continue
        now = where()
        if now is None:
            continue
        pose, velocity, rate, spacing = now
        if at_start(pose, velocity, start, lead_s=COMMAND_LATENCY_S * rate, fix_spacing_m=spacing):
            return
        d = math.dist(pose, start[:2])
        if d < closest[0]:
            closest = (d, _heading_off(velocity, start))
    raise FlightError(f"{name} did not come by the plan's start ({start[0]:.0f}, {start[1]:.0f}) m within "
                      f"{timeout_s:.0f} s (nearest pass {closest[0]:.0f} m, heading {closest[1]:.0f} deg "
                      "off), so AUTO was not switched on: it holds the new mission and flies on as it was. "
                      "Fly it into a loiter and try again.")


HOLD_SETTLE_M = 15.0  # off the loiter circle: on it
HOLD_SETTLE_ARC_DEG = 90.0  # of circle flown on it, one way round: settled (not crossing it on the way in)
HOLD_TIMEOUT_S = 90.0  # wall s


def hold_for_plan(port: Any, here: tuple[float, float], velocity: tuple[float, float],
                  polygons: Sequence[Sequence[tuple[float, float]]], *, radius: float, margin: float,
                  altitude: float, frame: Any, clock: Callable[[], float], name: str,
                  timeout_s: float = HOLD_TIMEOUT_S, bank_deg: float = 45.0,
                  wind: tuple[float, float] = (0.0, 0.0)) -> Hold:
    """Put a flying vehicle on a loiter circle clear of `polygons` (gcs.flight.hold_circle.choose_hold; its
    turns at `bank_deg` in `wind`, the air's velocity) and wait until it flies it: from a known
    circle the plan's start is one it comes by every lap. FlightError, before any mission is sent,
    when no clear circle is near or it does not settle."""
    inside = [i for i, p in enumerate(polygons) if ShapelyPolygon(p).contains(Point(here))]
    if inside:
        at = f"({here[0]:.0f}, {here[1]:.0f}) m"
        raise FlightError(f"{name} is flying inside obstacle {inside[0]} at {at}, so no plan can start "
                          "from it; nothing was uploaded. Fly it clear and try again.")
    turn_radius, widening = turn_in_wind(velocity, wind, bank_deg=bank_deg, radius=radius)
    hold = choose_hold(here, velocity, polygons, radius=radius, margin=margin + widening,
                       turn_radius=turn_radius)
    if hold.kind != "loiter" or not hold.clear:
        raise FlightError(f"{name} is flying, and no loiter near it is clear of the obstacles to start the "
                          f"plan from ({hold.why}); nothing was uploaded. Fly it clear of them and try "
                          "again.")
    lat, lon = frame.point_to_geodetic(*hold.centre)
    port.hold(hold, lat, lon, altitude, radius)
    end = clock() + timeout_s
    arc = 0.0  # radians flown round the centre while on the circle
    last: float | None = None
    while clock() < end:
        msg = port.recv(0.1)
        fix = None if msg is None else event_of(msg)
        if not isinstance(fix, PositionFix):
            continue
        x, y = frame.point_to_local(fix.lat, fix.lon)
        if abs(math.dist((x, y), hold.centre) - radius) > HOLD_SETTLE_M:
            arc, last = 0.0, None
            continue
        angle = math.atan2(y - hold.centre[1], x - hold.centre[0])
        if last is not None:
            step = (angle - last + math.pi) % (2 * math.pi) - math.pi
            arc = arc + step if arc == 0.0 or math.copysign(1.0, step) == math.copysign(1.0, arc) else step
        last = angle
        if abs(arc) >= math.radians(HOLD_SETTLE_ARC_DEG):
            return hold
    raise FlightError(f"{name} did not settle on its {radius:.0f} m loiter at ({hold.centre[0]:.0f}, "
                      f"{hold.centre[1]:.0f}) within {timeout_s:.0f} s; nothing was uploaded, and it keeps "
                      "loitering there.")
