"""A bank-limited fixed-wing flying towards points: the quick model the live ladder judges turns by.

Pure geometry, no I/O: where a vehicle at its present speed gets flying towards a list of points no
faster than its bank limit turns it (`fly_track`, `fly_towards`), whether that track enters an
obstacle (`flown_conflict`), where a vehicle circling a point will be (`predict_on_circle`), how
wide a bank-limited loiter swings in wind (`turn_in_wind`), and how long until a path enters a
region (`time_to_entry`). ArduPlane's L1 guidance itself, fitted to the real autopilot, is
planning/tracking.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from planning.problem import bank_turn_radius, bank_turn_rate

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
    rate = bank_turn_rate(speed, max_bank_deg)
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


def turn_onto(start: State, target: XY, max_bank_deg: float, step_s: float = 0.1) -> list[State]:
    """States every `step_s` of a hard turn from `start` until heading at `target` (within 3 deg)."""
    x, y, vx, vy = start
    speed = math.hypot(vx, vy)
    out = [start]
    if speed < 0.5:
        return out
    heading = math.atan2(vy, vx)
    rate = bank_turn_rate(speed, max_bank_deg)
    for _ in range(int(2 * math.pi / (rate * step_s)) + 2):
        err = (math.atan2(target[1] - y, target[0] - x) - heading + math.pi) % (2 * math.pi) - math.pi
        if abs(err) < math.radians(3.0) or math.hypot(target[0] - x, target[1] - y) < 1.0:
            break
        heading += max(-rate * step_s, min(rate * step_s, err))
        x += speed * math.cos(heading) * step_s
        y += speed * math.sin(heading) * step_s
        out.append((x, y, speed * math.cos(heading), speed * math.sin(heading)))
    return out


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
    turn = bank_turn_radius(fastest, bank_deg)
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
