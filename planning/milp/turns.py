"""Turns at the stops of the warm start's route, so that its reference can be flown.

A visibility route turns sharply at each waypoint: it arrives along one line and leaves along
another. A fixed-wing within Δ of the waypoint cannot round that corner before it (it would miss
the waypoint), so it passes the waypoint still heading along the arrival line and turns after it
on a circle of its turn radius until it faces the next route point: a Dubins "turn, then straight"
path to a point. Without that turn the reference asks for a U-turn on the spot, and no fixing of
the binaries taken from it is feasible (thesis figure 4.3: the waypoint sits 10 m beside an
obstacle and the tour leaves it back the way it came). The same holds where the route starts with
a velocity pointing elsewhere, and where it must end with a given velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

Vec = tuple[float, float]
_STEP_RAD = math.radians(10.0)  # arc sampling: a 10 degree chord stays within 0.4 % of R of the arc


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def turn_to_face(at: Vec, heading: Sequence[float], towards: Vec, radius: float, side: int) -> list[Vec]:
    """Points after `at` of a turn of `radius` that ends facing `towards` (within 10 degrees).

    side +1 turns counter-clockwise in the x-y plane (with x north and y east: clockwise on a map),
    -1 the other way. Empty if the heading already faces `towards`, or if `towards` lies inside
    the turn circle (then no such turn exists and the caller keeps the corner).
    """
    h = np.asarray(heading, dtype=float)
    norm = float(np.hypot(*h))
    if norm < 1e-9 or radius <= 0:
        return []
    h = h / norm
    p0, goal = np.asarray(at, dtype=float), np.asarray(towards, dtype=float)
    to0 = goal - p0
    if float(h @ to0) > math.cos(_STEP_RAD) * float(np.hypot(*to0)):
        return []
    centre = p0 + side * radius * np.array([-h[1], h[0]])
    if math.dist(centre, goal) <= radius * 1.001:
        return []
    out: list[Vec] = []
    angle0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    # Turning away from the goal (the long way round) it starts on the outer side, and is only
    # faced after it has come round to the inner side: a crossing from inner to outer, ahead.
    inner = side * _cross(h, to0) > 0
    for i in range(1, 37):
        rad = np.array([math.cos(angle0 + side * i * _STEP_RAD), math.sin(angle0 + side * i * _STEP_RAD)])
        q = centre + radius * rad
        tangent = side * np.array([-rad[1], rad[0]])
        to = goal - q
        out.append((float(q[0]), float(q[1])))
        now_inner = side * _cross(tangent, to) > 0
        if inner and not now_inner and float(tangent @ to) > 0:
            break  # the goal has crossed over to the outer side: facing it (within 10 degrees)
        inner = now_inner
    return out


def _grown(obstacles: Sequence[Polygon], clearance: float):
    return shapely.union_all([o.buffer(clearance) for o in obstacles]) if obstacles else None


def _keeps_clear(line: Sequence[Vec], grown, inside: Callable[[Vec], bool]) -> bool:
    """The polyline keeps clear of the grown obstacles and its points are inside the area."""
    return (grown is None or not LineString(line).intersects(grown)) and all(inside(q) for q in line[1:])


def clear_turn(at: Vec, heading: Sequence[float], towards: Vec, radius: float,
               obstacles: Sequence[Polygon], clearance: float, inside: Callable[[Vec], bool],
               leads: Sequence[float] = (0.0, 1.0, 2.0)) -> list[Vec]:
    """The turn toward `towards` on the side it lies to, else the other way round, whichever first
    keeps `clearance` from every obstacle and stays inside the area; [] if neither does.

    Where `towards` lies inside both turn circles, or both turns meet an obstacle (a final state
    beside an obstacle, pointing at it, with the route arriving from the other side), the turn is
    tried again after flying straight on for one and then two radii: farther out the point is
    outside the circle and the turn has room. `leads`: those straight runs, in radii, in the order
    tried.
    """
    h = np.asarray(heading, dtype=float)
    norm = float(np.hypot(*h))
    if norm < 1e-9 or radius <= 0:
        return []
    to = np.asarray(towards, dtype=float) - np.asarray(at, dtype=float)
    if float(h @ to) > math.cos(_STEP_RAD) * norm * float(np.hypot(*to)):
        return []  # facing it already
    first = 1 if _cross(h, to) > 0 else -1
    grown = _grown(obstacles, clearance)
    for lead in (f * radius for f in leads):
        s = tuple(float(v) for v in np.asarray(at, dtype=float) + lead * h / norm)
        if lead and not inside(s):
            break
        for side in (first, -first):
            pts = turn_to_face(s, h, towards, radius, side)
            if not pts:
                continue
            if _keeps_clear([at, s, *pts] if lead else [at, *pts], grown, inside):
                return ([s] if lead else []) + pts
    return []


def loiter_circle(at: Vec, heading: Sequence[float], radius: float, obstacles: Sequence[Polygon],
                  clearance: float, inside: Callable[[Vec], bool]) -> list[Vec]:
    """One circle of `radius` from `at` back to `at`, tangent to `heading` there, on whichever side
    keeps `clearance` from every obstacle and stays inside the area; [] if neither does.

    A min-fuel plan must be at its goal at the last step; a UAV that gets there early even at its
    slowest flies circles like these (the MILP's reference has to loiter too, or nothing fits).
    """
    h = np.asarray(heading, dtype=float)
    norm = float(np.hypot(*h))
    if norm < 1e-9 or radius <= 0:
        return []
    h = h / norm
    p0 = np.asarray(at, dtype=float)
    grown = _grown(obstacles, clearance)
    for side in (1, -1):
        centre = p0 + side * radius * np.array([-h[1], h[0]])
        angle0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
        pts = [(float(centre[0] + radius * math.cos(angle0 + side * i * _STEP_RAD)),
                float(centre[1] + radius * math.sin(angle0 + side * i * _STEP_RAD))) for i in range(1, 36)]
        pts.append((float(p0[0]), float(p0[1])))
        if _keeps_clear([(float(p0[0]), float(p0[1])), *pts], grown, inside):
            return pts
    return []
