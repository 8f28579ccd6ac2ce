"""Solution vector -> Plan (samples, visits, arrival), cut at the arrival of UAVs with a target."""

from __future__ import annotations

import numpy as np

from planning.milp.geometry import planned_polygon
from planning.milp.model import Model
from planning.plan import Plan, PlannedObstacle, Sample, UavPath, Visit


def uav_paths(m: Model, x: np.ndarray) -> tuple[UavPath, ...]:
    dt = m.dt
    paths = []
    for p, u in enumerate(m.problem.uavs):
        arrival = None
        if m.arrival[p]:
            arrival = max(m.arrival[p], key=lambda k: x[m.arrival[p][k]])
        elif m.arrival_kind(p) == "end":
            arrival = m.n_steps
        last = arrival if arrival is not None and m.arrival[p] else m.n_steps
        samples = []
        for k in range(last + 1):
            s = x[m.state[p][k]]
            f = x[m.force[p][k]] if k < m.n_steps and k < last else (0.0, 0.0)
            samples.append(Sample(t=round(k * dt, 9), x=float(s[0]), y=float(s[1]), vx=float(s[2]),
                                  vy=float(s[3]), fx=float(f[0]), fy=float(f[1])))
        visits = []
        for c, cand in enumerate(m.visits):
            for q, k, col in cand:
                if q == p and x[col] > 0.5:
                    visits.append(Visit(waypoint=c, index=k))
        visits.sort(key=lambda v: v.index)
        paths.append(UavPath(name=u.name, samples=tuple(samples), visits=tuple(visits),
                             arrival_index=arrival))
    return tuple(paths)


def planned_obstacles(m: Model) -> tuple[PlannedObstacle, ...]:
    out = []
    for o in m.problem.obstacles:
        if not o.known:
            continue
        planned = planned_polygon(m.problem, o)
        corners = tuple(tuple(map(float, c)) for c in planned.exterior.coords[:-1])
        out.append(PlannedObstacle(polygon=tuple(o.polygon), planned_polygon=corners))
    return tuple(out)


def fuel_used(path: UavPath) -> float:
    return float(sum(abs(s.fx) + abs(s.fy) for s in path.samples))


def make_plan(m: Model, *, status: str, x: np.ndarray | None, objective: float | None, bound: float | None,
              gap: float | None, solve_time_s: float, extra: dict) -> Plan:
    pr = m.problem
    uavs = uav_paths(m, x) if x is not None else ()
    return Plan(status=status, objective=objective, bound=bound, mip_gap=gap, solve_time_s=solve_time_s,
                dt=pr.planner.dt, home=pr.home, altitude=pr.vehicle.altitude, uavs=uavs,
                obstacles=planned_obstacles(m), safe=False, wind=pr.wind.velocity, extra=extra)
