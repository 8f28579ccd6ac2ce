"""What a flight does when a re-plan around a contact fails: pure geometry for the fallback ladder.

The ladder itself lives in gcs/flight.py (`LiveFlight._replan`); this module answers its questions
without any I/O:
  - how long until the path still to be flown enters a region (`time_to_entry`), which sets how
    much wall time the planners may take before the vehicle must be made to do something else;
  - a geometric detour to the goal (`detour_plan`): the visibility-graph shortest route around the
    enlarged obstacles, as a Plan the normal converter turns into a mission;
  - a hold point (`choose_hold`): the centre of a loiter circle the vehicle can fly into at once
    (tangent to its track, to the side away from the obstacles), clear of every obstacle by the
    margin, for MAV_CMD_DO_REPOSITION in GUIDED; or RTL when the straight way home is clear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from planning.plan import Home, Plan, Sample, UavPath
from planning.visibility import NoPathError, shortest_path

XY = tuple[float, float]
State = tuple[float, float, float, float]
Polygon = tuple[XY, ...]


def time_to_entry(path: Sequence[XY], region: Sequence[XY], speed: float) -> float:
    """Seconds at `speed` along the polyline `path` until it first touches `region`; inf if never,
    0 if it starts inside."""
    poly = ShapelyPolygon(region)
    if not path:
        return math.inf
    if poly.intersects(Point(path[0])):
        return 0.0
    along = 0.0
    for a, b in zip(path, path[1:], strict=False):
        seg = LineString([a, b])
        hit = seg.intersection(poly)
        if not hit.is_empty:
            coords = [c for g in getattr(hit, "geoms", [hit]) for c in g.coords]
            return (along + min(seg.project(Point(c)) for c in coords)) / max(speed, 0.1)
        along += seg.length
    return math.inf


def detour_plan(start: State, goal: XY, polygons: Sequence[Polygon], *, speed: float, dt: float,
                home: Home, altitude: float, name: str) -> Plan:
    """The shortest route from the start to the goal around `polygons` (already enlarged), sampled
    every `dt` at `speed` with a sample on every corner, so the converter keeps the corners.
    Raises NoPathError when the obstacles close the way or the start or goal is inside one."""
    route = shortest_path(start[:2], goal, list(polygons))
    speed = max(speed, 1.0)
    samples: list[Sample] = []
    t = 0.0
    for a, b in zip(route, route[1:], strict=False):
        seg = math.dist(a, b)
        if seg < 1e-6:
            continue
        ux, uy = (b[0] - a[0]) / seg, (b[1] - a[1]) / seg
        steps = max(1, math.ceil(seg / (speed * dt)))
        first = 0 if not samples else 1
        for k in range(first, steps + 1):
            f = k / steps
            samples.append(Sample(t=round(t + f * seg / speed, 6), x=a[0] + f * (b[0] - a[0]),
                                  y=a[1] + f * (b[1] - a[1]), vx=ux * speed, vy=uy * speed))
        t += seg / speed
    if not samples:
        raise NoPathError("the start is already at the goal")
    path = UavPath(name=name, samples=tuple(samples), arrival_index=len(samples) - 1)
    return Plan(status="feasible", objective=None, bound=None, mip_gap=None, solve_time_s=0.0, dt=dt,
                home=home, altitude=altitude, uavs=(path,), safe=True,
                extra={"planner": "visibility detour", "route": [list(p) for p in route]})


@dataclass(frozen=True, kw_only=True)
class Hold:
    kind: str  # "loiter" (DO_REPOSITION to `centre`) | "rtl"
    centre: XY
    ccw: bool  # loiter direction (counter-clockwise seen from above)
    clearance_m: float  # of the circle (or the way home) from the nearest obstacle
    clear: bool  # clearance at least the margin
    why: str


def _arc(pos: XY, heading: XY, side: float, turn_radius: float, angle: float) -> list[XY]:
    """Points of a turn from `pos` on `heading` by `angle` radians to the right (side 1) or left."""
    hx, hy = heading
    cx, cy = pos[0] - side * hy * turn_radius, pos[1] + side * hx * turn_radius
    a0 = math.atan2(pos[1] - cy, pos[0] - cx)
    n = max(2, math.ceil(angle / 0.2))
    # x north, y east: a right turn (heading growing clockwise) sweeps atan2(y, x) upwards.
    return [(cx + turn_radius * math.cos(a0 + side * angle * i / n),
             cy + turn_radius * math.sin(a0 + side * angle * i / n)) for i in range(n + 1)]


def choose_hold(pos: XY, velocity: XY, polygons: Sequence[Polygon], *, radius: float, margin: float,
                turn_radius: float, ccw: bool = False, home: XY = (0.0, 0.0)) -> Hold:
    """Where to hold. First the circle tangent to the track at `pos` on the side the autopilot
    circles (the vehicle is on it at once and only turns), then circles reached by a hard turn
    (`turn_radius`) and a straight run, behind the vehicle and to its sides, then RTL if the way
    home and the circle there are clear; failing all, the candidate with the most clearance, marked
    not clear. `ccw`: the autopilot can be told to circle counter-clockwise (ArduPlane's
    DO_REPOSITION yaw param), so the tangent circle on the left counts too."""
    polys = [ShapelyPolygon(p) for p in polygons]

    def clearance(geom: object) -> float:
        return min((g.distance(geom) if not g.intersects(geom) else -g.exterior.distance(geom)
                    for g in polys), default=math.inf)

    speed = math.hypot(*velocity)
    hx, hy = (velocity[0] / speed, velocity[1] / speed) if speed > 0.5 else (1.0, 0.0)
    cands: list[tuple[str, XY, bool, object]] = []
    for side in (1.0, -1.0) if ccw else (1.0,):  # right of the track: a clockwise circle
        c = (pos[0] - side * hy * radius, pos[1] + side * hx * radius)
        cands.append(("tangent " + ("right" if side > 0 else "left"), c, side < 0,
                      Point(c).buffer(radius).exterior))
    for deg in (90, -90, 135, -135, 180, -180):
        side, a = math.copysign(1.0, deg), math.radians(abs(deg))
        arc = _arc(pos, (hx, hy), side, turn_radius, a)
        dx, dy = hx * math.cos(a) - side * hy * math.sin(a), hy * math.cos(a) + side * hx * math.sin(a)
        for k in (2.5, 4.0):
            end = arc[-1]
            c = (end[0] + dx * k * radius, end[1] + dy * k * radius)
            way = LineString([*arc, (c[0] - dx * radius, c[1] - dy * radius)])
            cands.append((f"turn {deg:+d} deg", c, False, Point(c).buffer(radius).exterior.union(way)))
    scored = [(clearance(g), what, c, turn) for what, c, turn, g in cands]
    good = [s for s in scored if s[0] >= margin]
    if good:
        pick = good[0]
        return Hold(kind="loiter", centre=pick[2], ccw=pick[3], clearance_m=pick[0], clear=True,
                    why=f"a {radius:.0f}-m loiter ({pick[1]}) clear of every obstacle by {pick[0]:.0f} m")
    bx, by = home[0] - pos[0], home[1] - pos[1]
    turn = math.atan2(hx * by - hy * bx, hx * bx + hy * by)  # heading change towards home, + right
    arc = _arc(pos, (hx, hy), math.copysign(1.0, turn), turn_radius, abs(turn))
    way_home = Point(home).buffer(radius).exterior.union(LineString([*arc, home]))
    home_clear = clearance(way_home)
    if home_clear >= margin:
        return Hold(kind="rtl", centre=home, ccw=False, clearance_m=home_clear, clear=True,
                    why=f"no loiter nearby is clear; the straight way home is clear by {home_clear:.0f} m")
    best = max(scored, key=lambda s: s[0])
    return Hold(kind="loiter", centre=best[2], ccw=best[3], clearance_m=best[0], clear=False,
                why=f"no clear hold exists nearby; the best loiter ({best[1]}) comes within "
                    f"{max(best[0], 0.0):.0f} m of an obstacle")


def predict_on_circle(pos: XY, velocity: XY, centre: XY, seconds: float) -> State:
    """Where a vehicle circling `centre` at its present speed will be after `seconds`."""
    rx, ry = pos[0] - centre[0], pos[1] - centre[1]
    r = math.hypot(rx, ry)
    speed = math.hypot(*velocity)
    if r < 1.0 or speed < 0.5:
        return (pos[0] + velocity[0] * seconds, pos[1] + velocity[1] * seconds, *velocity)
    turn = 1.0 if rx * velocity[1] - ry * velocity[0] >= 0 else -1.0  # + : counter-clockwise in x-y
    a = math.atan2(ry, rx) + turn * speed * seconds / r
    x, y = centre[0] + r * math.cos(a), centre[1] + r * math.sin(a)
    return (x, y, -turn * speed * math.sin(a), turn * speed * math.cos(a))


__all__ = ["Hold", "NoPathError", "choose_hold", "detour_plan", "predict_on_circle", "time_to_entry"]
