"""Receding-horizon planning (thesis ch. 8; Bellingham/Kuwata): short MILPs chained to the goal.

Each step solves a short-horizon MILP from the current state whose terminal cost is the
visibility-graph cost-to-go: the distance from the terminal point to the node the shortest route
aims at (an M-sided polygonal norm, linear) plus that node's route length to the current aim (the
next waypoint of the tour, then the goal), plus the tour length still left after the aim. The
first `execute_steps` samples are kept, and the next MILP starts from the state reached. When the
goal is within reach of one horizon, a last MILP with the real goal (or final state, or base)
finishes the path. This is also the live re-plan on a radar contact: `replan_from_state`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from planning.milp import solve
from planning.milp.build import build
from planning.milp.geometry import planned_polygon
from planning.milp.motion import directions
from planning.milp.options import Formulation
from planning.milp.run import SolveProgress, run
from planning.milp.solve import verify
from planning.plan import Plan, Sample, UavPath, Visit
from planning.problem import Obstacle, Problem, Uav
from planning.visibility import NoPathError, cost_to_go

Vec = tuple[float, float]


@dataclasses.dataclass
class _Leg:
    samples: list[Sample]
    time_s: float
    aim: Vec  # the cost-to-go node the horizon's end was priced through (and sees)


def _tour(problem: Problem) -> list[int]:
    """Waypoint visiting order for the chain: given order, or nearest-neighbour from the start."""
    ws = list(range(len(problem.waypoints)))
    if problem.planner.order == "fixed":
        return ws
    cur, out = problem.uavs[0].start[:2], []
    while ws:
        nxt = min(ws, key=lambda c: math.dist(cur, problem.waypoints[c].at))
        out.append(nxt)
        ws.remove(nxt)
        cur = problem.waypoints[nxt].at
    return out


def _polys(problem: Problem) -> list[tuple[Vec, ...]]:
    return [tuple(planned_polygon(problem, o).exterior.coords)[:-1] for o in problem.known_obstacles]


def _bounds4(problem: Problem):
    b = problem.bounds
    return None if b is None else (b.x_min, b.y_min, b.x_max, b.y_max)


def _short_problem(problem: Problem, state: Sequence[float], n: int, *, final_leg: bool) -> Problem:
    u = problem.uavs[0]
    if final_leg:
        uav = dataclasses.replace(u, start=tuple(state))
    else:
        uav = Uav(name=u.name, start=tuple(state))
    planner = dataclasses.replace(problem.planner, horizon=n * problem.planner.dt,
                                  cost="fuel" if not final_leg else problem.planner.cost, order="free")
    return dataclasses.replace(problem, uavs=(uav,), waypoints=(), planner=planner)


def _solve_leg(short: Problem, ctg, rest: float, n: int, time_limit: float) -> tuple[_Leg | None, str]:
    """Short MILP with terminal cost: min eps*fuel + (|p_N - node| + cost(node) + rest) / v_max,
    where the picked node must be visible from p_N (Bellingham's "the terminal point sees its
    cost-to-go node"): otherwise the cost is an underestimate and a chain can end a horizon behind
    an obstacle, with no way on that the next horizon can fly."""
    m = build(short, n, Formulation(warm_start=False))
    if m.blocked:
        return None, m.blocked[0][1]
    b = m.b
    vmax = short.vehicle.v_max
    for j in range(len(b.cost)):
        b.cost[j] *= 1e-3  # fuel only breaks ties; progress towards the aim dominates
    xs, ys = int(m.state[0][n, 0]), int(m.state[0][n, 1])
    d = directions(16)
    nodes = ctg.nodes
    costs = ctg.cost
    # candidate nodes: finite cost-to-go, the few best by straight-line estimate from the aim side
    p0 = np.array(short.uavs[0].start[:2])
    finite = np.nonzero(np.isfinite(costs))[0]
    est = np.hypot(*(nodes[finite] - p0).T) + costs[finite]
    cand = finite[np.argsort(est)[:6]]
    pick = [b.binary("terminal") for _ in cand]
    b.eq(pick, [1.0] * len(pick), 1.0, "terminal")
    r = b.var(0.0, 1e7, 1.0 / vmax)
    big = 4 * (np.max(np.abs(nodes)) + np.max(np.abs(p0)) + vmax * n * short.planner.dt + 1.0)
    for z, j in zip(pick, cand, strict=True):
        node = nodes[j]
        for dx, dy in d:
            # r >= d·(p_N - node) + cost(node), when node j is picked
            b.ge([r, xs, ys, z], [1.0, -dx, -dy, -big],
                 -dx * node[0] - dy * node[1] + costs[j] + rest - big, "terminal")
    reach = vmax * n * short.planner.dt
    for z, j in zip(pick, cand, strict=True):
        _sees_node(b, z, xs, ys, nodes[j], p0, reach, _polys(short), big)
    res = run(b, time_limit=time_limit, mip_gap=0.02)
    if res.x is None:
        return None, res.status
    x = res.x
    samples = []
    for k in range(n + 1):
        s = x[m.state[0][k]]
        f = x[m.force[0][k]] if k < n else (0.0, 0.0)
        samples.append(Sample(t=k * short.planner.dt, x=float(s[0]), y=float(s[1]), vx=float(s[2]),
                              vy=float(s[3]), fx=float(f[0]), fy=float(f[1])))
    chosen = cand[int(np.argmax([x[z] for z in pick]))]
    aim = (float(nodes[chosen][0]), float(nodes[chosen][1]))
    return _Leg(samples=samples, time_s=res.time_s, aim=aim), "ok"


def _sees_node(b, z: int, xs: int, ys: int, node: np.ndarray, p0: np.ndarray, reach: float,
               polys: Sequence[Sequence[Vec]], big: float) -> None:
    """If node pick `z` is on, the segment p_N -> node stays out of every obstacle: for each
    obstacle that segment could meet, p_N is on the outer side of one of the faces the node is
    outside of (both ends beyond one face line, so the segment is too). Sufficient, not necessary:
    a segment passing a corner diagonally is refused, which only costs optimality."""
    from shapely.geometry import Point as ShapelyPoint
    from shapely.geometry import Polygon as ShapelyPolygon

    region = ShapelyPoint(p0).buffer(reach).union(ShapelyPoint(node)).convex_hull
    for poly in polys:
        shape = ShapelyPolygon(poly)
        if not shape.intersects(region):
            continue
        pts = list(shape.exterior.coords)[:-1]
        if not shape.exterior.is_ccw:
            pts.reverse()
        faces = []
        for a, c in zip(pts, pts[1:] + pts[:1], strict=True):
            ex, ey = c[0] - a[0], c[1] - a[1]
            norm = math.hypot(ex, ey)
            if norm < 1e-9:
                continue
            nx, ny = ey / norm, -ex / norm  # outward for a counter-clockwise ring
            off = nx * a[0] + ny * a[1]
            if nx * node[0] + ny * node[1] >= off - 1e-6:
                faces.append((nx, ny, off))
        if not faces:
            b.eq([z], [1.0], 0.0, "terminal")  # the node is inside this obstacle: never pick it
            continue
        ws = [b.binary("terminal") for _ in faces]
        b.ge([*ws, z], [1.0] * len(ws) + [-1.0], 0.0, "terminal")
        for w, (nx, ny, off) in zip(ws, faces, strict=True):
            # n · p_N >= off when w is on
            b.ge([xs, ys, w], [nx, ny, -big], off - big, "terminal")


def plan_receding(problem: Problem, *, horizon_steps: int = 15, execute_steps: int = 5,
                  time_limit_per_solve: float = 5.0, max_iterations: int = 60,
                  progress: Callable[[SolveProgress], None] | None = None,
                  clock: Callable[[], float] = time.monotonic) -> Plan:
    """Chain short MILPs from the start to the goal through the waypoints (one UAV). `clock` only
    times the work (solve_time_s, progress); each MILP keeps its own time limit."""
    if len(problem.uavs) != 1:
        raise ValueError("receding-horizon planning handles one UAV; plan several with planning.milp.solve")
    if not 1 <= execute_steps <= horizon_steps:
        raise ValueError("execute_steps must be between 1 and horizon_steps")
    t0 = clock()
    u = problem.uavs[0]
    dt = problem.planner.dt
    polys, bounds = _polys(problem), _bounds4(problem)
    tour = _tour(problem)
    stops = [problem.waypoints[c].at for c in tour] + ([u.target] if u.target is not None else [])
    if not stops:
        raise ValueError("receding-horizon planning needs a goal, final state, base or waypoints to aim at")
    ctgs = []
    for s in stops:
        try:
            ctgs.append(cost_to_go(s, polys, bounds=bounds))
        except NoPathError as exc:
            return _failed(problem, t0, f"waypoint unreachable: {exc}", clock=clock)
    legs = [math.dist(stops[i], stops[i + 1]) for i in range(len(stops) - 1)]
    rest_after = [sum(legs[j:]) for j in range(len(stops))]
    state = list(u.start)
    samples: list[Sample] = [Sample(t=0.0, x=state[0], y=state[1], vx=state[2], vy=state[3])]
    visits: list[Visit] = []
    aim = 0
    solves = []
    reach_one = problem.vehicle.v_max * dt * horizon_steps
    for _ in range(max_iterations):
        while aim < len(tour) and _visited(samples, problem, tour[aim], visits):
            aim += 1
        remaining = ctgs[aim].cost_at(state[:2]) + rest_after[aim]
        if aim >= len(tour) and (u.target is None or remaining <= 0.6 * reach_one):
            if u.target is None:
                break
            last = _last_leg(problem, state, horizon_steps, time_limit_per_solve)
            if last is None:
                return _failed(problem, t0, "final state unreachable from the receding-horizon chain",
                               samples, solves, clock=clock)
            solves.append(last.solve_time_s)
            _append(samples, list(last.uavs[0].samples), len(last.uavs[0].samples) - 1, dt)
            arrival = len(samples) - 1
            return _finish(problem, samples, visits, arrival, t0, solves, clock)
        short = _short_problem(problem, state, horizon_steps, final_leg=False)
        leg, why = _solve_leg(short, ctgs[aim], rest_after[aim], horizon_steps, time_limit_per_solve)
        if leg is None:
            return _failed(problem, t0, f"a short-horizon MILP failed ({why})", samples, solves,
                           clock=clock)
        solves.append(leg.time_s)
        if progress:
            progress(SolveProgress(clock() - t0, remaining, None, None, "progress"))
        _append(samples, leg.samples, execute_steps, dt)
        last = samples[-1]
        state = [last.x, last.y, last.vx, last.vy]
    while aim < len(tour) and _visited(samples, problem, tour[aim], visits):
        aim += 1
    if aim < len(tour) or u.target is not None:
        return _failed(problem, t0, "receding horizon did not reach the goal within max_iterations",
                       samples, solves, clock=clock)
    return _finish(problem, samples, visits, None, t0, solves, clock)


def _last_leg(problem: Problem, state, horizon_steps: int, time_limit: float) -> Plan | None:
    short = _short_problem(problem, state, horizon_steps, final_leg=True)
    for n in (horizon_steps, int(horizon_steps * 1.5), horizon_steps * 2):
        plan = solve(short, time_limit=time_limit, horizon_steps_override=n)
        if plan.uavs:
            return plan
    return None


def _visited(samples: list[Sample], problem: Problem, c: int, visits: list[Visit]) -> bool:
    if any(v.waypoint == c for v in visits):
        return True
    w = problem.waypoints[c]
    tol = problem.tolerance(w)
    for k, s in enumerate(samples):
        if abs(s.x - w.at[0]) <= tol + 1e-6 and abs(s.y - w.at[1]) <= tol + 1e-6:
            visits.append(Visit(waypoint=c, index=k))
            return True
    return False


def _append(samples: list[Sample], leg: list[Sample], upto: int, dt: float) -> None:
    """Append leg[1..upto] (leg[0] is the current last sample), re-timing them."""
    t_last = samples[-1].t
    samples[-1] = dataclasses.replace(leg[0], t=t_last)  # carries the force applied from here
    for k in range(1, upto + 1):
        samples.append(dataclasses.replace(leg[k], t=round(t_last + k * dt, 9)))


def _finish(problem: Problem, samples, visits, arrival, t0, solves,
            clock: Callable[[], float] = time.monotonic) -> Plan:
    u = problem.uavs[0]
    path = UavPath(name=u.name, samples=tuple(samples), visits=tuple(sorted(visits, key=lambda v: v.index)),
                   arrival_index=arrival)
    fuel = float(sum(abs(s.fx) + abs(s.fy) for s in samples))
    plan = Plan(status="feasible", objective=fuel, bound=None, mip_gap=None,
                solve_time_s=round(clock() - t0, 4), dt=problem.planner.dt, home=problem.home,
                altitude=problem.vehicle.altitude, uavs=(path,), obstacles=_planned(problem),
                wind=problem.wind.velocity, extra={"planner": "receding", "solves": len(solves),
                       "solve_times_s": [round(s, 3) for s in solves]})
    return verify(problem, plan)


def _planned(problem: Problem):
    from planning.plan import PlannedObstacle

    return tuple(PlannedObstacle(polygon=tuple(o.polygon),
                                 planned_polygon=tuple(planned_polygon(problem, o).exterior.coords)[:-1])
                 for o in problem.known_obstacles)


def _failed(problem: Problem, t0: float, reason: str, samples: Sequence[Sample] = (),
            solves: Sequence[float] = (), clock: Callable[[], float] = time.monotonic) -> Plan:
    return Plan(status="infeasible", objective=None, bound=None, mip_gap=None,
                solve_time_s=round(clock() - t0, 4), dt=problem.planner.dt, home=problem.home,
                altitude=problem.vehicle.altitude, uavs=(), obstacles=_planned(problem), safe=False,
                extra={"planner": "receding", "infeasible_reason": reason, "infeasible_family": "receding",
                       "executed_samples": len(samples), "solves": len(solves)})


def replan_from_state(problem: Problem, uav_state: Sequence[float], extra_obstacles: Sequence[Obstacle], *,
                      visited: Sequence[int] = (), horizon_steps: int = 15, execute_steps: int = 5,
                      time_limit_per_solve: float = 3.0, clock: Callable[[], float] = time.monotonic) -> Plan:
    """Re-plan the rest of the mission from the vehicle's current state with newly seen obstacles.

    `visited` waypoints are dropped; the new obstacles count as known. Times in the returned plan
    start at 0 at `uav_state`.
    """
    if len(problem.uavs) != 1:
        raise ValueError("replan_from_state re-plans one UAV")
    u = dataclasses.replace(problem.uavs[0], start=tuple(float(v) for v in uav_state))
    obstacles = tuple(problem.obstacles) + tuple(dataclasses.replace(o, known=True) for o in extra_obstacles)
    keep = [w for i, w in enumerate(problem.waypoints) if i not in set(visited)]
    updated = dataclasses.replace(problem, uavs=(u,), obstacles=obstacles, waypoints=tuple(keep))
    hit = updated.obstacle_containing(u.start[:2])
    if hit is not None:
        why = f"start inside obstacle: the vehicle is inside obstacle[{hit}]"
        return _failed(updated, clock(), why, clock=clock)
    return plan_receding(updated, horizon_steps=horizon_steps, execute_steps=execute_steps,
                         time_limit_per_solve=time_limit_per_solve, clock=clock)

