"""What a flight does when a re-plan around a contact fails: pure geometry for the fallback ladder.

The ladder itself lives in gcs/flight/ladder.py (`replan`); this module answers its questions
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

from planning.plan import Plan, Sample, UavPath
from planning.site import Home
from planning.visibility import NoPathError, shortest_path

XY = tuple[float, float]
State = tuple[float, float, float, float]
Polygon = tuple[XY, ...]
G = 9.81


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


def detour_plan(start: State, goal: XY, polygons: Sequence[Polygon], *, dt: float, home: Home,
                altitude: float, name: str, max_bank_deg: float = 45.0) -> Plan:
    """The shortest route to the goal around `polygons` (already enlarged), entered by the turn
    the vehicle can really fly: from its state it turns at its bank limit until heading at the
    route's first corner, and the route is taken from where that turn ends. Sampled every `dt` at
    the present speed with a sample on every corner, so the converter keeps the corners. Raises
    NoPathError when the obstacles close the way, the start or goal is inside one, or the turn
    itself would cross one."""
    speed = max(math.hypot(start[2], start[3]), 1.0)
    route = shortest_path(start[:2], goal, list(polygons))
    shapes = [ShapelyPolygon(p) for p in polygons]

    def turn_onto(target: XY) -> list[State]:
        turn = _turn_onto(start, target, max_bank_deg)
        if len(turn) > 1:
            line = LineString([(s[0], s[1]) for s in turn])
            if any(g.intersects(line) and not g.touches(line) for g in shapes):
                raise NoPathError("the turn onto the detour would cross an obstacle")
        return turn

    turn = turn_onto(route[1])
    for _ in range(3):  # the turn moves the start: aim again from where it ends
        again = shortest_path(turn[-1][:2], goal, list(polygons))
        if math.dist(again[1], route[1]) < 1.0:
            break
        route = again
        turn = turn_onto(route[1])
    arc = [(s[0], s[1]) for s in turn]
    route = shortest_path(arc[-1], goal, list(polygons))
    samples: list[Sample] = []
    t = 0.0
    step = max(1, round(dt / 0.1))
    for k in range(0, len(turn) - 1, step):  # the turn, one sample per dt
        x, y, vx, vy = turn[k]
        samples.append(Sample(t=round(k * 0.1, 6), x=x, y=y, vx=vx, vy=vy))
    t = (len(turn) - 1) * 0.1
    for a, b in zip(route, route[1:], strict=False):
        seg = math.dist(a, b)
        if seg < 1e-6:
            continue
        ux, uy = (b[0] - a[0]) / seg, (b[1] - a[1]) / seg
        steps = max(1, math.ceil(seg / (speed * dt)))
        first = 0 if a == route[0] else 1
        for k in range(first, steps + 1):
            f = k / steps
            samples.append(Sample(t=round(t + f * seg / speed, 6), x=a[0] + f * (b[0] - a[0]),
                                  y=a[1] + f * (b[1] - a[1]), vx=ux * speed, vy=uy * speed))
        t += seg / speed
    if len(samples) < 2:
        raise NoPathError("the start is already at the goal")
    path = UavPath(name=name, samples=tuple(samples), arrival_index=len(samples) - 1)
    return Plan(status="feasible", objective=None, bound=None, mip_gap=None, solve_time_s=0.0, dt=dt,
                home=home, altitude=altitude, uavs=(path,), safe=True,
                extra={"planner": "visibility detour", "route": [list(p) for p in route],
                       "turn_s": round((len(turn) - 1) * 0.1, 2)})


def fly_track(pos: XY, velocity: XY, targets: Sequence[XY], seconds: float, *, max_bank_deg: float = 45.0,
              accept_m: float = 10.0, step_s: float = 0.1, stop_at_last: bool = False,
              wind: XY = (0.0, 0.0)) -> list[State]:
    """A fixed-wing's states every `step_s` for `seconds`, steering its course over the ground
    towards each target in turn (the next once within `accept_m` or past the line through it across
    the leg), turning at most at the rate its bank limit gives at its airspeed, and drifting with
    the `wind` (the air's velocity); straight on after the last (or stopping there). A stand-in for
    an autopilot's waypoint guidance, to predict where it really flies."""
    x, y = pos
    wx, wy = wind
    speed = math.hypot(velocity[0] - wx, velocity[1] - wy)  # airspeed: the turn rate's
    out: list[State] = [(x, y, velocity[0], velocity[1])]
    if math.hypot(*velocity) < 0.5 or speed < 0.5:
        return out
    heading = math.atan2(velocity[1] - wy, velocity[0] - wx)
    rate = G * math.tan(math.radians(max_bank_deg)) / speed
    i, t = 0, 0.0
    prev = pos
    while t < seconds - 1e-9:
        h = min(step_s, seconds - t)
        while i < len(targets):
            tx, ty = targets[i]
            lx, ly = tx - prev[0], ty - prev[1]
            past = (x - tx) * lx + (y - ty) * ly > 0
            if math.hypot(tx - x, ty - y) > accept_m and not past:
                break
            prev = targets[i]
            i += 1
        if i >= len(targets) and stop_at_last:
            break
        if i < len(targets):
            course = math.atan2(speed * math.sin(heading) + wy, speed * math.cos(heading) + wx)
            want = math.atan2(targets[i][1] - y, targets[i][0] - x)
            err = (want - course + math.pi) % (2 * math.pi) - math.pi
            heading += max(-rate * h, min(rate * h, err))
        vx, vy = speed * math.cos(heading) + wx, speed * math.sin(heading) + wy
        x += vx * h
        y += vy * h
        t += h
        out.append((x, y, vx, vy))
    return out


def fly_towards(pos: XY, velocity: XY, targets: Sequence[XY], seconds: float, *, max_bank_deg: float = 45.0,
                accept_m: float = 10.0, step_s: float = 0.1, wind: XY = (0.0, 0.0)) -> State:
    """The last state of `fly_track`."""
    return fly_track(pos, velocity, targets, seconds, max_bank_deg=max_bank_deg, accept_m=accept_m,
                     step_s=step_s, wind=wind)[-1]


def flown_conflict(start: State, targets: Sequence[XY], polygons: Sequence[Polygon], *, seconds: float,
                   max_bank_deg: float = 45.0, accept_m: float = 10.0, wind: XY = (0.0, 0.0)) -> XY | None:
    """Where a fixed-wing flying the items `targets` from `start` would first enter one of
    `polygons`, or None: the plan's samples may be clear while the turns the autopilot really
    flies between its items are not."""
    track = fly_track(start[:2], start[2:], targets, seconds, max_bank_deg=max_bank_deg, accept_m=accept_m,
                      stop_at_last=True, wind=wind)
    if len(track) < 2:
        return None
    line = LineString([(s[0], s[1]) for s in track])
    for p in polygons:
        poly = ShapelyPolygon(p)
        hit = line.intersection(poly)
        if not hit.is_empty and hit.length > 1e-6:
            coords = [c for g in getattr(hit, "geoms", [hit]) for c in g.coords]
            first = min(coords, key=lambda c: line.project(Point(c)))
            return (float(first[0]), float(first[1]))
    return None


def _turn_onto(start: State, target: XY, max_bank_deg: float, step_s: float = 0.1) -> list[State]:
    """States every `step_s` of a hard turn from `start` until heading at `target` (within 3 deg)."""
    x, y, vx, vy = start
    speed = math.hypot(vx, vy)
    out = [start]
    if speed < 0.5:
        return out
    heading = math.atan2(vy, vx)
    rate = G * math.tan(math.radians(max_bank_deg)) / speed
    for _ in range(int(2 * math.pi / (rate * step_s)) + 2):
        err = (math.atan2(target[1] - y, target[0] - x) - heading + math.pi) % (2 * math.pi) - math.pi
        if abs(err) < math.radians(3.0) or math.hypot(target[0] - x, target[1] - y) < 1.0:
            break
        heading += max(-rate * step_s, min(rate * step_s, err))
        x += speed * math.cos(heading) * step_s
        y += speed * math.sin(heading) * step_s
        out.append((x, y, speed * math.cos(heading), speed * math.sin(heading)))
    return out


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

    def after_turn(deg: int, k: float, what: str) -> None:
        """The circle `k` radii on from a hard turn of `deg` (+: right; 0: none), with the way there."""
        side, a = math.copysign(1.0, deg or 1), math.radians(abs(deg))
        arc = _arc(pos, (hx, hy), side, turn_radius, a) if deg else [pos]
        dx, dy = hx * math.cos(a) - side * hy * math.sin(a), hy * math.cos(a) + side * hx * math.sin(a)
        end = arc[-1]
        c = (end[0] + dx * k * radius, end[1] + dy * k * radius)
        way = LineString([*arc, (c[0] - dx * radius, c[1] - dy * radius)])
        cands.append((what, c, False, Point(c).buffer(radius).exterior.union(way)))

    for deg in (90, -90, 135, -135, 180, -180):
        for k in (2.5, 4.0):
            after_turn(deg, k, f"turn {deg:+d} deg")
    # Farther out, for a crowded field: straight on or after a turn, a longer run.
    for deg in (0, 45, -45, 90, -90, 135, -135, 180):
        for k in (6.0, 10.0):
            after_turn(deg, k, f"{'straight on' if not deg else f'turn {deg:+d} deg'}, {k:.0f} radii out")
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


def turn_in_wind(velocity: XY, wind: XY, *, bank_deg: float, radius: float,
                 gust: float = 0.0) -> tuple[float, float]:
    """(turn radius, loiter widening), over the ground, of a bank-limited fixed-wing flying at
    `velocity` (ground) in the steady `wind` (the air's velocity; `gust`: m/s more it may blow).
    Round a turn its ground speed swings from airspeed - wind to airspeed + wind, and the ground
    track is widest downwind: (airspeed + wind)^2 / (g tan bank). A loiter of `radius` asks for
    more bank than the limit there when that radius is the larger, and the circle swells by the
    difference; in calm air both are the present speed's turn and nothing."""
    air = math.hypot(velocity[0] - wind[0], velocity[1] - wind[1])
    fastest = max(air, 1.0) + math.hypot(*wind) + gust
    turn = fastest ** 2 / (G * math.tan(math.radians(bank_deg)))
    return turn, max(0.0, turn - radius)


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


__all__ = ["Hold", "NoPathError", "choose_hold", "detour_plan", "flown_conflict", "fly_track", "fly_towards",
           "predict_on_circle", "time_to_entry", "turn_in_wind"]
