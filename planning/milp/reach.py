"""Reachable sets per UAV and step: the basis of pruning binaries and of tight big-M values.

Every set here is an over-approximation (discs are replaced by circumscribed polygons), so a binary
dropped because its region is out of reach can never have been needed, and a big-M computed from
these sets is valid for every feasible trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from planning.problem import Problem, Uav

_QUAD = 8  # shapely quad_segs; 32 vertices per circle
_OUTER = 1.0 / math.cos(math.pi / (4 * _QUAD))  # inscribed -> circumscribed polygon


def travel_bound(t: float, s0: float, a: float, v_max: float) -> float:
    """Largest distance covered in time t from speed s0 with acceleration <= a and speed <= v_max."""
    s0 = min(s0, v_max)
    t_acc = (v_max - s0) / a
    if t <= t_acc:
        return s0 * t + 0.5 * a * t * t
    return s0 * t_acc + 0.5 * a * t_acc * t_acc + v_max * (t - t_acc)


def disc(center: tuple[float, float] | np.ndarray, radius: float) -> Polygon:
    return Point(float(center[0]), float(center[1])).buffer(max(radius, 1e-6) * _OUTER, quad_segs=_QUAD)


def area_box(problem: Problem, pad: float | None = None) -> Polygon:
    """The area bounds, or (without bounds) a box far beyond anything reachable."""
    if problem.bounds is not None:
        b = problem.bounds
        return box(b.x_min, b.y_min, b.x_max, b.y_max)
    pts = [u.start[:2] for u in problem.uavs] + [w.at for w in problem.waypoints]
    pts += [u.target for u in problem.uavs if u.target is not None]
    for o in problem.obstacles:
        pts += list(o.polygon)
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    horizon = pad if pad is not None else 1e4
    return box(min(xs) - horizon, min(ys) - horizon, max(xs) + horizon, max(ys) + horizon)


@dataclass
class UavReach:
    forward: list[Polygon]  # valid for every step of every feasible trajectory
    full: list[Polygon]  # also uses the target: valid for steps before arrival
    _vertices: dict = field(default_factory=dict, repr=False)

    def span(self, which: str, k: int, n: np.ndarray) -> tuple[float, float]:
        """min and max of n·p over set `which` ("forward" or "full") at step k. A model build asks
        for the same set along many normals (every side of every obstacle), so its vertices are
        read once."""
        key = (which, k)
        if key not in self._vertices:
            self._vertices[key] = shapely.get_coordinates(getattr(self, which)[k])
        return _span(self._vertices[key], n)


def uav_reach(problem: Problem, uav: Uav, n_steps: int, *, target_at_end: bool,
              dv_max: float | None = None) -> UavReach:
    """Reachable sets for steps 0..n_steps.

    target_at_end: the target must be reached by the last step (fuel cost with goal/final, or any
    arrival-type target), so a backward disc from it bounds every step before arrival.
    dv_max: a cap on the total velocity change (a fuel budget F gives dt * F / mass, since
    |dv| <= dt/m |f|_2 <= dt/m |f|_1 at each step): speeds stay within dv_max of the start (and of
    the final velocity) and positions within dv_max * t of the coasting line.
    """
    v = problem.vehicle
    dt = problem.planner.dt
    a, vmax = v.a_max_outer, v.v_max_outer
    p0 = np.array(uav.start[:2])
    v0 = np.array(uav.start[2:])
    # In wind the position is p0 + w t plus how far the airspeed carries it: the travel discs are
    # centred on the drifting p0 + w t and sized from the airspeed v - w. The coasting disc is the
    # ground dynamics' own and needs no wind.
    wind = np.array(problem.wind.velocity)
    s0 = float(np.hypot(*(v0 - wind)))
    dv = math.inf if dv_max is None else max(0.0, dv_max)
    vmax = min(vmax, s0 + dv)
    if uav.final is not None and uav.base is None and uav.goal is None:
        vmax = min(vmax, float(np.hypot(*(np.array(uav.final[2:]) - wind))) + dv)
    area = area_box(problem, pad=(vmax + problem.wind.speed) * dt * n_steps + 10.0)
    target = uav.target
    tol = problem.planner.waypoint_tolerance
    forward, full = [], []
    for k in range(n_steps + 1):
        t = k * dt
        if k == 0:
            fwd = Point(p0).buffer(1e-3, quad_segs=2)
        else:
            fwd = disc(p0 + wind * t, travel_bound(t, s0, a, vmax)).intersection(
                disc(p0 + v0 * t, min(0.5 * a * t * t, dv * t)))
            fwd = fwd.intersection(area)
        forward.append(fwd)
        if target_at_end and target is not None and k > 0:
            tau = (n_steps - k) * dt
            back = disc(np.array(target) - wind * tau, vmax * tau + tol * math.sqrt(2) + 1e-6)
            if uav.final is not None and uav.base is None and uav.goal is None:
                vf = np.array(uav.final[2:])
                dev = min(0.5 * a * tau * tau, dv * tau)
                back = back.intersection(disc(np.array(uav.final[:2]) - vf * tau, dev + 1e-3))
            full.append(fwd.intersection(back))
        else:
            full.append(fwd)
    return UavReach(forward=forward, full=full)


def _span(vertices: np.ndarray, n: np.ndarray) -> tuple[float, float]:
    if not len(vertices):
        return math.inf, -math.inf
    vals = vertices @ n
    return float(vals.min()), float(vals.max())


def axis_range(poly: Polygon) -> tuple[float, float, float, float]:
    if poly.is_empty:
        return math.inf, math.inf, -math.inf, -math.inf
    x0, y0, x1, y1 = poly.bounds
    return x0, y0, x1, y1
