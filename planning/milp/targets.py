"""Where the UAVs must go: goals, final states, bases (6.19-6.20), waypoints (3.57, 6.17-6.18, 6.24), cost.

Min-time uses arrival binaries a_k with sum 1 at the target; the arrival time is sum k*a_k. Rows
that matter only while flying are switched off by "arrived by step k" (a running sum of a_k), and
a base keeps the UAV within tolerance for every step after arrival, so the formulation is right on
its own (unlike (3.67) without (6.20)).
"""

from __future__ import annotations

import math

from shapely.geometry import box

from planning.milp.model import Model, VisitBinary


def _tol_box(at: tuple[float, float], tol: float):
    return box(at[0] - tol, at[1] - tol, at[0] + tol, at[1] + tol)


def _box_rows(m: Model, p: int, k: int, at: tuple[float, float], tol: float, switch: int | None,
              family: str) -> None:
    """|x_k - at_x| <= tol and |y_k - at_y| <= tol, enforced when column `switch` is 1."""
    for axis in range(2):
        q = int(m.state[p][k, axis])
        for sign in (1, -1):
            rhs = sign * at[axis] + tol
            if switch is None:
                m.b.le([q], [float(sign)], rhs, family)
                continue
            big = m.big_m_axis(p, k, axis, at[axis] + sign * tol, sign)
            if big <= 0:
                continue
            # sign*q <= rhs + big*(1 - s)
            m.b.le([q, switch], [float(sign), big], rhs + big, family)


def add_targets(m: Model) -> None:
    pr, n = m.problem, m.n_steps
    tol = pr.planner.waypoint_tolerance
    vmax = pr.ground_speed_max  # |v - final| <= 2 vmax for any two ground velocities
    for p, u in enumerate(pr.uavs):
        fam = f"target[{u.name}]"
        kind = m.arrival_kind(p)
        m.arrival.append({})
        m.arrived.append({})
        m.stays.append(u.base is not None)
        m.arrival_time.append(([], []))
        if kind is None:
            continue
        if kind == "end":
            if u.final is not None:
                for i in range(4):
                    m.b.eq([int(m.state[p][n, i])], [1.0], u.final[i], fam)
            else:
                _box_rows(m, p, n, u.goal, tol, None, fam)
            continue
        target = u.target
        region = _tol_box(target, tol)
        steps = [k for k in range(1, n + 1)
                 if not m.formulation.prune or m.reach[p].full[k].intersects(region)]
        if u.final is not None and u.base is None and u.goal is None and m.formulation.prune:
            s_f = math.hypot(u.final[2], u.final[3])
            steps = [k for k in steps if k * pr.vehicle.a_max_outer * pr.planner.dt
                     >= abs(s_f - math.hypot(u.start[2], u.start[3])) - 1e-9]
        if not steps:
            m.blocked.append((fam, "cannot be reached within the horizon"))
            continue
        a = {k: m.b.binary("arrival") for k in steps}
        m.arrival[p] = a
        m.b.eq(list(a.values()), [1.0] * len(a), 1.0, fam)
        # arrived_k = arrived_{k-1} + a_k (continuous; integral because the a_k are)
        prev = None
        for k in range(steps[0], n + 1):
            c = m.b.var(0.0, 1.0)
            idx, val = [c], [1.0]
            if prev is not None:
                idx.append(prev)
                val.append(-1.0)
            if k in a:
                idx.append(a[k])
                val.append(-1.0)
            m.b.eq(idx, val, 0.0, fam)
            m.arrived[p][k] = c
            prev = c
        m.arrival_time[p] = (list(a.values()), [pr.planner.dt * k for k in a])
        for k in range(steps[0], n + 1):
            if u.base is not None:
                _box_rows(m, p, k, target, tol, m.arrived[p][k], fam)  # stay (6.20)
            elif k in a:
                _box_rows(m, p, k, target, tol, a[k], fam)
                if u.final is not None:
                    for axis in (2, 3):
                        v = int(m.state[p][k, axis])
                        big = 2 * vmax
                        m.b.le([v, a[k]], [1.0, big], u.final[axis] + big, fam)
                        m.b.le([v, a[k]], [-1.0, big], -u.final[axis] + big, fam)


def _box_distance(a: tuple[float, float], ta: float, b: tuple[float, float], tb: float) -> float:
    dx = max(0.0, abs(a[0] - b[0]) - ta - tb)
    dy = max(0.0, abs(a[1] - b[1]) - ta - tb)
    return math.hypot(dx, dy)


def _fixed_order_windows(m: Model) -> list[tuple[int, int]]:
    """Earliest/latest visit step per waypoint when one UAV visits them in the given order."""
    pr, n = m.problem, m.n_steps
    step_len = pr.ground_speed_max * pr.planner.dt  # a sample-to-sample chord is at most this
    ws = pr.waypoints
    tols = [pr.tolerance(w) for w in ws]
    lo = [1] * len(ws)
    hi = [n] * len(ws)
    for c in range(1, len(ws)):
        gap = math.ceil(_box_distance(ws[c - 1].at, tols[c - 1], ws[c].at, tols[c]) / step_len - 1e-9)
        lo[c] = max(lo[c], lo[c - 1] + max(1, gap))
    for c in range(len(ws) - 2, -1, -1):
        gap = math.ceil(_box_distance(ws[c].at, tols[c], ws[c + 1].at, tols[c + 1]) / step_len - 1e-9)
        hi[c] = min(hi[c], hi[c + 1] - max(1, gap))
    return list(zip(lo, hi, strict=True))


def add_waypoints(m: Model) -> None:
    pr, n = m.problem, m.n_steps
    fixed = pr.planner.order == "fixed"
    windows = _fixed_order_windows(m) if fixed and len(pr.uavs) == 1 and m.formulation.prune else None
    for c, w in enumerate(pr.waypoints):
        fam = f"waypoint[{c}]"
        tol = pr.tolerance(w)
        region = _tol_box(w.at, tol)
        cand: list[VisitBinary] = []
        for p in range(len(pr.uavs)):
            for k in range(1, n + 1):
                if windows and not windows[c][0] <= k <= windows[c][1]:
                    continue
                if m.formulation.prune and not m.reach[p].full[k].intersects(region):
                    continue
                col = m.b.binary("waypoint")
                cand.append(VisitBinary(p, k, col))
                _box_rows(m, p, k, w.at, tol, col, fam)
                before = m.arrived_col(p, k - 1)
                if before is not None:
                    m.b.le([col, before], [1.0, 1.0], 1.0, fam)  # visits happen before arrival
        m.visits.append(cand)
        if not cand:
            m.blocked.append((fam, "cannot be reached within the horizon"))
            continue
        m.b.eq([col for _, _, col in cand], [1.0] * len(cand), 1.0, fam)  # (6.18)
    if fixed:
        for c in range(1, len(pr.waypoints)):
            prev, cur = m.visits[c - 1], m.visits[c]
            if not prev or not cur:
                continue
            # theta_c - theta_{c-1} >= 1  (6.24), theta = sum k * b
            m.b.ge([col for _, _, col in cur] + [col for _, _, col in prev],
                   [float(k) for _, k, _ in cur] + [-float(k) for _, k, _ in prev], 1.0, "order")


def add_cost(m: Model) -> None:
    """Fuel slacks already carry their cost; add the time term (last UAV home, 6.12-6.16)."""
    pr = m.problem
    if pr.planner.cost == "fuel":
        return
    weight = 1.0 if pr.planner.cost == "time" else pr.planner.time_weight
    timed = [t for t in m.arrival_time if t[0]]
    if not timed:
        return
    if len(timed) == 1:
        cols, coefs = timed[0]
        for c, v in zip(cols, coefs, strict=True):
            m.b.cost[c] += weight * v
        return
    eta = m.b.var(0.0, pr.planner.dt * m.n_steps, weight)
    for cols, coefs in timed:
        m.b.ge([eta, *cols], [1.0, *[-v for v in coefs]], 0.0, "cost")
        for c, v in zip(cols, coefs, strict=True):
            m.b.cost[c] += 1e-3 * weight * v  # the others home early too, without hurting the last
