"""Valid inequalities that lift the LP bound where big-M leaves it flat.

In the LP relaxation a waypoint's visit binaries spread over all steps and the visit costs nothing,
so the bound of a min-fuel tour never leaves the cost of the final state alone. Two cuts tie the
cost to the visits:

* fuel: for waypoint c visited at step k, the fuel is at least V_c(k), the least fuel of the
  obstacle-free LP "start -> waypoint c at step k -> target" (dynamics and force limits only).
  Since exactly one visit binary is 1: fuel >= sum_k b_ck * V_c(k).
* time: arrival >= sum_k b_ck * (k + steps from waypoint c to the target at top speed).
"""

from __future__ import annotations

import math

import highspy
import numpy as np

from planning.milp.budget import Budget
from planning.milp.builder import ModelBuilder
from planning.milp.model import Model
from planning.milp.motion import directions
from planning.milp.run import QuietHighs


def _free_lp(m: Model, p: int) -> tuple[QuietHighs, np.ndarray, ModelBuilder]:
    """The obstacle-free min-fuel LP of UAV p (dynamics, force and speed polygons, target; no minimum
    speed): HiGHS, state columns, builder."""
    pr, n = m.problem, m.n_steps
    veh, dt = pr.vehicle, pr.planner.dt
    u = pr.uavs[p]
    b = ModelBuilder()
    vmax, fmax = veh.v_max_outer, veh.f_max / math.cos(math.pi / veh.polygon_sides)
    wind = pr.wind.velocity
    s = np.zeros((n + 1, 4), dtype=np.int64)
    for k in range(n + 1):
        for i in range(4):
            if k == 0:
                s[k, i] = b.var(u.start[i], u.start[i])
            else:
                lo, hi = (-math.inf, math.inf) if i < 2 else (wind[i - 2] - vmax, wind[i - 2] + vmax)
                s[k, i] = b.var(lo, hi)
    d = directions(veh.polygon_sides)
    shift = d @ np.array(wind)  # the speed polygon bounds the airspeed (motion.add_motion_limits)
    c1, c2 = dt * dt / (2 * veh.mass), dt / veh.mass
    for k in range(n):
        f = [b.var(-fmax, fmax), b.var(-fmax, fmax)]
        for a in range(2):
            w = b.var(0.0, fmax, 1.0)
            b.ge([w, f[a]], [1.0, -1.0], 0.0, "fuel")
            b.ge([w, f[a]], [1.0, 1.0], 0.0, "fuel")
            b.eq([int(s[k + 1, a]), int(s[k, a]), int(s[k, 2 + a]), f[a]], [1.0, -1.0, -dt, -c1], 0.0, "dyn")
            b.eq([int(s[k + 1, 2 + a]), int(s[k, 2 + a]), f[a]], [1.0, -1.0, -c2], 0.0, "dyn")
        for (dx, dy), dw in zip(d, shift, strict=True):
            b.le(f, [dx, dy], veh.f_max, "force")
            b.le([int(s[k + 1, 2]), int(s[k + 1, 3])], [dx, dy], veh.v_max + dw, "speed")
    if m.arrival_kind(p) == "end":
        if u.final is not None:
            for i in range(4):
                b.lb[int(s[n, i])] = b.ub[int(s[n, i])] = u.final[i]
        else:
            tol = pr.planner.waypoint_tolerance
            for i in range(2):
                b.lb[int(s[n, i])], b.ub[int(s[n, i])] = u.goal[i] - tol, u.goal[i] + tol
    h = QuietHighs()
    h.setOptionValue("presolve", "off")  # re-solved after bound changes: the last basis is the start
    b.to_highs(h)
    return h, s, b


def _lp_value(h: QuietHighs) -> float:
    h.run()
    if h.getModelStatus() == highspy.HighsModelStatus.kOptimal:
        return float(h.getInfo().objective_function_value)
    return math.inf


def _visit_fuel(m: Model, p: int, at: tuple[float, float], tol: float, steps: list[int],
                budget: Budget | None = None) -> dict[int, float]:
    """V(k) for the given steps: least fuel to pass within tol of `at` at step k, then meet the target.
    Steps left when the budget runs out get 0, which is still a valid (if useless) bound."""
    h, s, b = _free_lp(m, p)
    out = {}
    for k in steps:
        if budget is not None and budget.expired():
            out[k] = 0.0
            continue
        xs, ys = int(s[k, 0]), int(s[k, 1])
        keep = [(b.lb[j], b.ub[j]) for j in (xs, ys)]
        h.changeColsBounds(2, np.array([xs, ys], dtype=np.int32), np.array([at[0] - tol, at[1] - tol]),
                           np.array([at[0] + tol, at[1] + tol]))
        h.run()
        if h.getModelStatus() == highspy.HighsModelStatus.kOptimal:
            out[k] = float(h.getInfo().objective_function_value)
        else:
            out[k] = math.inf  # the visit is impossible at this step: the binary could be fixed to 0
        h.changeColsBounds(2, np.array([xs, ys], dtype=np.int32), np.array([keep[0][0], keep[1][0]]),
                           np.array([keep[0][1], keep[1][1]]))
    return out


def _set_box(h: QuietHighs, s: np.ndarray, k: int, lo: tuple[float, float], hi: tuple[float, float]) -> None:
    cols = np.array([int(s[k, 0]), int(s[k, 1])], dtype=np.int32)
    h.changeColsBounds(2, cols, np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64))


def tour_bound(m: Model, visit_fuel: list[dict[int, float]], budget: Budget | None = None) -> float:
    """Least fuel of the obstacle-free tour through both waypoints of a one-UAV min-fuel problem.

    V(k, l) (waypoint 0 at step k, waypoint 1 at step l) is at least max(V_0(k), V_1(l)), so pairs are
    solved in that order and the search stops once the next pair's lower bound reaches the best pair
    found. Stopped early (budget spent), min(best, next lower bound) is still a valid bound.
    """
    pr = m.problem
    h, s, b = _free_lp(m, 0)
    boxes = []
    for w in pr.waypoints:
        tol = pr.tolerance(w)
        boxes.append(((w.at[0] - tol, w.at[1] - tol), (w.at[0] + tol, w.at[1] + tol)))
    free = ((-math.inf, -math.inf), (math.inf, math.inf))
    v0, v1 = visit_fuel
    pairs = sorted((max(a, c), k, j) for k, a in v0.items() for j, c in v1.items()
                   if k != j and math.isfinite(a) and math.isfinite(c))
    best = math.inf
    for lb, k, j in pairs:
        if lb >= best:
            return best
        if budget is not None and budget.expired():
            return min(best, lb)
        _set_box(h, s, k, *boxes[0])
        _set_box(h, s, j, *boxes[1])
        best = min(best, _lp_value(h))
        _set_box(h, s, k, *free)
        _set_box(h, s, j, *free)
    return best if pairs else 0.0


def add_cuts(m: Model, budget: Budget | None = None) -> None:
    """All cuts; `budget` limits the tour bound's LPs (the bound stays valid when cut short)."""
    pr = m.problem
    fuel_term = pr.planner.cost in ("fuel", "mixed")
    w_fuel = 1.0 if pr.planner.cost == "fuel" else pr.planner.fuel_weight
    if fuel_term and w_fuel > 0:
        fuel_cols = [int(c) for w in m.fuel for c in w.ravel()]
        single: list[dict[int, float]] = []
        for c, cand in enumerate(m.visits):
            if not cand:
                continue
            w = pr.waypoints[c]
            idx, val = list(fuel_cols), [1.0] * len(fuel_cols)
            for p in range(len(pr.uavs)):
                steps = [k for q, k, _ in cand if q == p]
                if not steps:
                    continue
                v = _visit_fuel(m, p, w.at, pr.tolerance(w), steps, budget)
                if len(pr.uavs) == 1:
                    single.append(v)
                for q, k, col in cand:
                    if q != p:
                        continue
                    if math.isinf(v[k]):
                        m.b.ub[col] = 0.0
                        continue
                    idx.append(col)
                    val.append(-v[k])
            m.b.ge(idx, val, 0.0, "cuts")
        if m.formulation.tour_bound and len(single) == 2 and len(pr.waypoints) == 2:
            m.fuel_bound = tour_bound(m, single, budget)
            if math.isfinite(m.fuel_bound) and m.fuel_bound > 0:
                m.b.ge(fuel_cols, [1.0] * len(fuel_cols), m.fuel_bound, "cuts")
    step_len = pr.ground_speed_max * pr.planner.dt
    for p, u in enumerate(pr.uavs):
        if not m.arrival[p] or u.target is None:
            continue
        a = m.arrival[p]
        for c, cand in enumerate(m.visits):
            w = pr.waypoints[c]
            slack = (pr.tolerance(w) + pr.planner.waypoint_tolerance) * 2**0.5
            gap = max(0.0, math.dist(w.at, u.target) - slack)
            s = math.ceil(gap / step_len - 1e-9)
            mine = [(k, col) for q, k, col in cand if q == p]
            if not mine:
                continue
            m.b.ge(list(a.values()) + [col for _, col in mine],
                   [float(k) for k in a] + [-float(k + s) for k, _ in mine], 0.0, "cuts")
