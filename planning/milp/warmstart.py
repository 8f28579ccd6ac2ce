"""A first feasible plan fast: a reference (planning/milp/references.py) turned into a MIP start.

The reference (each UAV's route flown through the vehicle model) fixes most binaries: each
segment's free obstacle side, the UAVs' separation sides, each waypoint's visit to a few steps
around its route time, the arrival step, the min-speed direction. What is left is an LP (or a
tiny MIP) that HiGHS solves in well under a second; its solution is feasible for the full model
and is passed with setSolution. If the fixings are too tight, they are loosened in stages.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning.milp.budget import Budget
from planning.milp.builder import ModelBuilder
from planning.milp.model import Model
from planning.milp.motion import directions
from planning.milp.references import (
    assign_orders,
    cruise_speeds,
    matched,
    timed,
    turn_acceleration,
    uniform,
)
from planning.milp.run import run
from planning.milp.track_reference import from_track, stretches

LP_SHARE = 0.25  # of the time left, for each LP of a dive: they take milliseconds, but on a slow or
# loaded machine one must not take the whole budget


def _fix(b: ModelBuilder, col: int, value: float) -> None:
    b.lb[col] = value
    b.ub[col] = value


class _SideTable:
    """Every option of the obstacle (or separation) disjunctions as arrays, so that the side the
    references are furthest outside of is found for all of them at once (tens of thousands of
    disjunctions on a two-UAV model; one at a time this was most of the warm start's time)."""

    def __init__(self, p, q, k0, k1, normals, offsets, cols, group):
        self.p, self.q, self.k0, self.k1 = p, q, k0, k1
        self.normals, self.offsets, self.cols, self.group = normals, offsets, cols, group
        self.starts = np.nonzero(np.diff(group, prepend=-1))[0] if len(group) else group

    def fixings(self, refs: np.ndarray, least: float) -> tuple[np.ndarray, np.ndarray]:
        """(columns to fix, of those the ones to fix at 1): each disjunction's best side where its
        score (least distance outside the side over the steps) is at least `least`."""
        if len(self.cols) == 0:
            return self.cols, self.cols

        def at(k: np.ndarray) -> np.ndarray:
            pos = refs[self.p, k]
            return pos - refs[self.q, k] if self.q is not None else pos

        score = np.minimum(np.einsum("ij,ij->i", at(self.k0), self.normals),
                           np.einsum("ij,ij->i", at(self.k1), self.normals)) - self.offsets
        best = np.maximum.reduceat(score, self.starts)  # groups are numbered 0.. in row order
        order = np.lexsort((-score, self.group))  # by group, the best side first
        first = order[np.searchsorted(self.group[order], np.arange(len(self.starts)))]
        ones = first[best >= least]
        return self.cols[best[self.group] >= least], self.cols[ones]


def _side_table(m: Model, kind: str) -> _SideTable:
    if kind in m.side_tables:
        return m.side_tables[kind]
    p, q, k0, k1, normals, offsets, cols, group = [], [], [], [], [], [], [], []
    if kind == "obstacle":
        entries = [(a, None, steps, [(nrm, off, col) for (nrm, off), col in options])
                   for a, steps, options in m.side_binaries]
    else:
        sep = m.problem.planner.separation
        entries = [(a, b, steps, [(axis, sep, col) for axis, col in options])
                   for a, b, steps, options in m.separation_binaries]
    for g, (a, b, steps, options) in enumerate(entries):
        for normal, off, col in options:
            p.append(a)
            q.append(0 if b is None else b)
            k0.append(steps[0])
            k1.append(steps[-1])
            normals.append(normal)
            offsets.append(off)
            cols.append(col)
            group.append(g)
    as_int = lambda v: np.array(v, dtype=np.int64)  # noqa: E731
    table = _SideTable(as_int(p), as_int(q) if kind == "separation" else None, as_int(k0), as_int(k1),
                       np.array(normals, dtype=float).reshape(-1, 2), np.array(offsets, dtype=float),
                       as_int(cols), as_int(group))
    m.side_tables[kind] = table
    return table


def _restricted(m: Model, refs, visits, arrivals, *, window: int, fix_speed: bool, fix_sides: bool,
                clear: float = -np.inf):
    b = m.b.with_own_bounds()
    for c, cand in enumerate(m.visits):
        for p, k, col in cand:
            target = visits[p].get(c)
            if target is None or abs(k - target) > window:
                b.ub[col] = 0.0
    for p, a in enumerate(m.arrival):
        if arrivals[p] is None:
            continue
        for k, col in a.items():
            if abs(k - arrivals[p]) > window:
                b.ub[col] = 0.0
    if fix_sides:
        # where the reference is near an obstacle, or the references near each other, the side
        # is left to the solver
        lb, ub = np.array(b.lb), np.array(b.ub)
        for table, least in ((_side_table(m, "obstacle"), clear), (_side_table(m, "separation"), 0.0)):
            cols, ones = table.fixings(np.stack(refs), least)
            lb[cols] = ub[cols] = 0.0
            lb[ones] = ub[ones] = 1.0
        b.lb, b.ub = lb.tolist(), ub.tolist()
    if fix_speed:
        sides = m.problem.vehicle.polygon_sides
        d = directions(sides)
        for (p, k), cols in m.speed_binaries.items():
            ref = refs[p]
            v = ref[min(k + 1, m.n_steps)] - ref[max(k - 1, 0)]
            code = int(np.argmax(d @ v))
            if m.formulation.min_speed_encoding == "direction":
                for i, col in enumerate(cols):
                    b.lb[col] = 1.0 if i == code else 0.0
                    b.ub[col] = b.lb[col]
            else:
                for j, col in enumerate(cols):
                    _fix(b, col, float((code >> j) & 1))
    return b


def _dive(m: Model, b: ModelBuilder, budget: Budget) -> np.ndarray | None | bool:
    """The restricted model's LP relaxation, rounded and solved again: a solution, False if the LP
    relaxation is infeasible (so is the MIP), None if the rounding fails (the caller runs the MIP).

    With sides and speeds fixed only the visit and arrival binaries near the reference are left,
    and HiGHS's MIP machinery spends ten times the LP's time on them (0.7 s against 0.06 s on a
    100-step model); picking each group's largest LP value is usually feasible.
    """
    free = [c for c in b.integer if b.lb[c] != b.ub[c]]
    lp = b.with_own_bounds()
    lp.integer = []
    r = run(lp, time_limit=budget.slice(1.0, LP_SHARE), mip_gap=1.0, clock=budget.clock)
    if r.status == "infeasible":
        return False
    if r.x is None:
        return None
    x = r.x
    groups = [[col for _, _, col in cand] for cand in m.visits] + [list(a.values()) for a in m.arrival]
    left = set(free)
    for group in groups:
        g = [c for c in group if c in left]
        if not g:
            continue
        taken = any(b.lb[c] >= 0.5 for c in group if c not in left)
        pick = None if taken else max(g, key=lambda c: x[c])
        for c in g:
            lp.lb[c] = lp.ub[c] = 1.0 if c == pick else 0.0
            left.discard(c)
    for c in left:
        lp.lb[c] = lp.ub[c] = float(round(x[c]))
    r = run(lp, time_limit=budget.slice(1.0, LP_SHARE), mip_gap=1.0, clock=budget.clock)
    if r.x is None:
        return None
    x = r.x.copy()
    for c in m.b.integer:
        x[c] = float(round(x[c]))
    return x


def binary_steps(m: Model) -> dict[int, int]:
    """The step each binary decides about (for relax-and-fix over time)."""
    step: dict[int, int] = {}
    for cand in m.visits:
        for _, k, col in cand:
            step[col] = k
    for a in m.arrival:
        for k, col in a.items():
            step[col] = k
    for _, ends, options in m.side_binaries:
        for _, col in options:
            step[col] = max(ends)
    for (_, k), cols in m.speed_binaries.items():
        for col in cols:
            step[col] = k
    return step


def relax_and_fix(m: Model, budget: Budget, *, window: int = 10,
                  stage_time: float = 2.0) -> np.ndarray | None:
    """Integer binaries in one time window at a time, later ones relaxed, earlier ones fixed."""
    step = binary_steps(m)
    n = m.n_steps
    fixed: dict[int, float] = {}
    x = None
    stages = len(range(0, n + 1, window))
    for i, lo in enumerate(range(0, n + 1, window)):
        hi = lo + window
        b = m.b.with_own_bounds()
        for col, v in fixed.items():
            b.lb[col] = b.ub[col] = v
        b.integer = [c for c in m.b.integer if c in fixed or step.get(c, n) < hi]
        r = run(b, time_limit=budget.slice(stage_time, 1.0 / (stages - i)), mip_gap=0.2, clock=budget.clock)
        if r.x is None:
            return None
        x = r.x
        for c in m.b.integer:
            if step.get(c, n) < hi and c not in fixed:
                fixed[c] = float(round(x[c]))
    return x


TRACK_MIP_CAP_S = 0.5  # a tour's restricted MIP, fixed to within a step of its visits: 0.06-0.1 s


def _from_tracks(m: Model, fixings: dict, budget: Budget) -> np.ndarray | None:
    """A start that flies the caller's tracks, at the least stretch of their timing that fits: at
    each, the dive and then (its rounding failing where a fly-by tour passes a waypoint off its
    tolerance) the restricted MIP, which the general stages below would only reach after slower
    references had already been taken."""
    tracks = m.tracks or []
    for stretch in stretches(m):
        if budget.expired():
            return None
        refs, visits, arrivals = zip(*(from_track(m, p, tracks[p], stretch)
                                       for p in range(len(m.problem.uavs))), strict=True)
        restricted = _restricted(m, refs, visits, arrivals, **fixings)
        x = _dive(m, restricted, budget)
        if x is False:
            continue
        if x is None:
            x = run(restricted, time_limit=budget.slice(TRACK_MIP_CAP_S, LP_SHARE), mip_gap=0.05,
                    clock=budget.clock).x
        if x is not None:
            return x
    return None


def mip_start(m: Model, budget: Budget, *, time_limit: float = 1.0, polish: float = 1.5,
              on_found: Callable[[np.ndarray], None] | None = None) -> np.ndarray | None:
    """A full solution vector feasible for `m`, or None if the staged fixings all fail in `budget`.

    After the first feasible start (reported through `on_found`), the other references are tried
    for `polish` more seconds (within the budget) and the cheapest start is returned.
    """
    cost = np.array(m.b.cost)
    options = assign_orders(m)
    variants = [[opts[min(i, len(opts) - 1)] for opts in options] for i in range(max(map(len, options)))]
    stages = [
        dict(window=1, fix_speed=True, fix_sides=True),
        dict(window=3, fix_speed=False, fix_sides=True),
        dict(window=5, fix_speed=False, fix_sides=True, clear=m.problem.vehicle.v_max * m.dt),
    ]
    best = None
    # Every reference through the tightest fixings first: those restricted models are LPs or tiny
    # MIPs that answer in milliseconds, while a looser stage that finds nothing burns its whole
    # time limit (a tight scenario used to spend the budget on the first cruise speed's stages).
    # Routes that turn like the vehicle come after the plain ones: where the plain ones work they
    # are as good, and where a waypoint needs a U-turn only the turning ones do (turns.py).
    # Within a stage, the cheap references first (uniform flies nothing, matched flies the route
    # up to ten times), and every reference's dive (two LPs, milliseconds) before any restricted
    # MIP (up to a second each, and where the dive's rounding failed it often proves nothing).
    # A final state (position and velocity at the last step) is often met only by a matched
    # reference turning into it: there those come straight after the (free) uniform ones.
    acc = turn_acceleration(m)
    kinds = [m.arrival_kind(p) for p in range(len(m.problem.uavs))]
    finals = any(k == "end" and u.final is not None for k, u in zip(kinds, m.problem.uavs, strict=True))
    cruises = cruise_speeds(m)
    spread = [(o, uniform, c, r) for c in cruises for r in (0.0, 1.0) for o in variants]
    flown = [(o, timed, c, r) for c in cruises for r in (0.0, 1.0) for o in variants]
    # (matched finds its own cruise)
    on_time = [(o, matched, cruises[0], r) for r in (1.0, 0.0) for o in variants] if "end" in kinds else []
    if finals:
        refs_all = spread + on_time + flown
    else:
        refs_all = spread + flown + on_time
    refs_all = [(o, f, c, r * c * c / acc) for o, f, c, r in refs_all]
    made: dict[int, tuple] = {}
    done: set[int] = set()

    def found(i: int, x: np.ndarray) -> None:
        nonlocal best, budget
        done.add(i)
        if best is None:
            budget = budget.sub(polish)
            if on_found:
                on_found(x)
        if best is None or cost @ x < cost @ best:
            best = x

    if m.tracks is not None:
        x = _from_tracks(m, stages[0], budget)
        if x is not None:
            found(-1, x)
    for st in stages:
        pending = []
        for i, (orders, make, cruise, radius) in enumerate(refs_all):
            if budget.expired():
                break
            if i in done:
                continue
            if i not in made:
                made[i] = tuple(make(m, p, orders[p], cruise, radius) for p in range(len(m.problem.uavs)))
            refs, visits, arrivals = zip(*made[i], strict=True)
            restricted = _restricted(m, refs, visits, arrivals, **st)
            x = _dive(m, restricted, budget)
            if x is None:
                pending.append((i, restricted))
            elif x is not False:  # False: its LP relaxation is infeasible, so is the restricted MIP
                found(i, x)
        for i, restricted in pending:
            if budget.expired():
                break
            r = run(restricted, time_limit=budget.slice(time_limit), mip_gap=0.05, clock=budget.clock)
            if r.x is not None:
                found(i, r.x)
        if best is not None:
            break
    if best is not None or budget.expired():
        return best
    x = relax_and_fix(m, budget)
    if x is not None and on_found:
        on_found(x)
    return x
