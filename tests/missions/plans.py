"""Hand-made plans for the conversion tests (the MILP is not needed to test conversion)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString

from planning.plan import Plan, PlannedObstacle, Sample, UavPath, Visit
from planning.site import Home

HOME = Home(lat=63.4305, lon=10.3951, alt=40.0)  # Trondheim


def path_along(corners: Sequence[tuple[float, float]], *, speed: float | Sequence[float] = 17.0,
               dt: float = 3.0, name: str = "uav1", visits: Sequence[int] = (),
               arrival: bool = False) -> UavPath:
    """Samples every speed*dt metres along a polyline, with velocity along the track.

    arrival=True: the path ends landed at a base (arrival_index set, last sample at rest).
    """
    line = LineString(corners)
    s, k, samples = 0.0, 0, []
    while True:
        v = speed if isinstance(speed, int | float) else speed[min(k, len(speed) - 1)]
        p = line.interpolate(min(s, line.length))
        ahead = line.interpolate(min(s + 0.5, line.length))
        back = line.interpolate(max(min(s, line.length) - 0.5, 0.0))
        direction = np.array([ahead.x - back.x, ahead.y - back.y])
        direction /= np.linalg.norm(direction) or 1.0
        samples.append(Sample(t=k * dt, x=p.x, y=p.y, vx=float(v * direction[0]), vy=float(v * direction[1])))
        if s >= line.length:
            break
        s += v * dt
        k += 1
    if arrival:  # landed at a base: the last sample is at rest
        last = samples[-1]
        samples[-1] = Sample(t=last.t, x=last.x, y=last.y, vx=0.0, vy=0.0)
    return UavPath(name=name, samples=tuple(samples), visits=tuple(Visit(waypoint=i, index=idx)
                                                                     for i, idx in enumerate(visits)),
                   arrival_index=len(samples) - 1 if arrival else None)


def plan_of(*paths: UavPath, obstacles: Sequence[Sequence[tuple[float, float]]] = (), dt: float = 3.0,
            altitude: float = 100.0) -> Plan:
    return Plan(status="optimal", objective=0.0, bound=0.0, mip_gap=0.0, solve_time_s=0.0, dt=dt, home=HOME,
                altitude=altitude, uavs=tuple(paths),
                obstacles=tuple(PlannedObstacle(polygon=tuple(o), planned_polygon=tuple(o))
                                for o in obstacles),
                safe=True)


def square(cx: float, cy: float, h: float) -> tuple[tuple[float, float], ...]:
    return ((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h))


def arc(radius: float, start_deg: float, end_deg: float, n: int) -> list[tuple[float, float]]:
    return [(radius * math.cos(math.radians(a)), radius * math.sin(math.radians(a)))
            for a in np.linspace(start_deg, end_deg, n)]
