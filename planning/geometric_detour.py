"""The geometric detour: the visibility-graph shortest route to a goal around enlarged obstacles,
entered by the hard turn a fixed-wing can fly now, as a Plan (the live ladder's quick rung).

Not the search patterns' bypasses of known obstacles (planning/search/track_bypass.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely.geometry import LineString
from shapely.geometry import Polygon as ShapelyPolygon

from planning.fixed_wing import XY, Polygon, State, turn_onto
from planning.plan import Plan, Sample, UavPath
from planning.site import Home
from planning.visibility import NoPathError, shortest_path

__all__ = ["NoPathError", "detour_plan"]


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

    def checked_turn(target: XY) -> list[State]:
        turn = turn_onto(start, target, max_bank_deg)
        if len(turn) > 1:
            line = LineString([(s[0], s[1]) for s in turn])
            if any(g.intersects(line) and not g.touches(line) for g in shapes):
                raise NoPathError("the turn onto the detour would cross an obstacle")
        return turn

    turn = checked_turn(route[1])
    for _ in range(3):  # the turn moves the start: aim again from where it ends
        again = shortest_path(turn[-1][:2], goal, list(polygons))
        if math.dist(again[1], route[1]) < 1.0:
            break
        route = again
        turn = checked_turn(route[1])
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
