"""Which constraint family makes a problem infeasible: geometric checks first, then relax in turn.

Relaxing a family means freeing its rows (bounds -inf..inf) and asking HiGHS for any feasible
point; the first family whose removal makes the model feasible is named. A longer horizon is tried
first, since "horizon too short" is the commonest cause and the cheapest to fix.
"""

from __future__ import annotations

import copy

from shapely.geometry import Point, box

from planning.milp.budget import Budget
from planning.milp.build import build
from planning.milp.builder import INF, ModelBuilder
from planning.milp.model import Model
from planning.milp.run import run


def geometric_reason(m: Model) -> tuple[str, str] | None:
    pr = m.problem
    for u in pr.uavs:
        pt = Point(u.start[:2])
        for piece in m.pieces:
            if piece.polygon.contains(pt):
                extra = " grown by the corner-cutting margin" if pr.planner.corner_cutting == "margin" else ""
                j = piece.obstacle
                why = f"start inside obstacle: uav '{u.name}' starts inside obstacle[{j}]{extra}"
                return f"obstacle[{j}]", why
        if pr.bounds is not None and u.target is not None and not pr.bounds.contains(u.target):
            why = f"final state unreachable: the target of uav '{u.name}' lies outside the area bounds"
            return f"target[{u.name}]", why
    for c, w in enumerate(pr.waypoints):
        tol = pr.tolerance(w)
        region = box(w.at[0] - tol, w.at[1] - tol, w.at[0] + tol, w.at[1] + tol)
        for piece in m.pieces:
            if piece.polygon.contains(region):
                return (f"waypoint[{c}]", f"waypoint unreachable: waypoint[{c}] at {w.at} lies inside "
                        f"obstacle[{piece.obstacle}] (as planned)")
    for u in pr.uavs:
        if u.target is None:
            continue
        tol = pr.planner.waypoint_tolerance
        region = box(u.target[0] - tol, u.target[1] - tol, u.target[0] + tol, u.target[1] + tol)
        for piece in m.pieces:
            if piece.polygon.contains(region):
                return (f"target[{u.name}]", f"final state unreachable: the target of uav '{u.name}' lies "
                        f"inside obstacle[{piece.obstacle}]")
    return None


def relaxed(b: ModelBuilder, families: list[str]) -> ModelBuilder:
    out = copy.copy(b)
    out.row_lo = list(b.row_lo)
    out.row_hi = list(b.row_hi)
    for f in families:
        for r in b.row_family.get(f, []):
            out.row_lo[r] = -INF
            out.row_hi[r] = INF
    return out


def _sentence(m: Model, family: str) -> str:
    pr = m.problem
    if family.startswith("waypoint["):
        c = int(family[9:-1])
        return (f"waypoint unreachable: waypoint[{c}] at {pr.waypoints[c].at} cannot be visited together "
                "with the other constraints")
    if family.startswith("target["):
        name = family[7:-1]
        return f"final state unreachable: uav '{name}' cannot reach its goal/final state/base in time"
    if family.startswith("area["):
        name = family[5:-1]
        return (f"start leaves the area: uav '{name}' is carried out of the area bounds by its start "
                "velocity before its force limit can turn it")
    if family.startswith("obstacle["):
        return f"obstacle blocks the way: {family} leaves no feasible route"
    return {
        "order": "fixed waypoint order infeasible: the waypoints cannot be visited in the given order",
        "min_speed": f"min speed {pr.vehicle.v_min} m/s cannot be held (needs a tighter turn or a stop)",
        "separation": f"UAV separation {pr.planner.separation} m cannot be kept",
        "speed": f"speed limit {pr.vehicle.v_max} m/s too low",
        "force": f"force limit {pr.vehicle.f_max} N too low (turn radius too large)",
    }.get(family, family)


UNEXPLAINED = "unexplained"


def quick_reason(m: Model, budget: Budget | None = None) -> tuple[str, str] | None:
    """A reason found without solving: geometry, or a target that reachability rules out.

    Whether a longer horizon brings it into reach is checked by building one (4x), which takes a
    while for a large model: with the budget spent, the blocked family is named without it."""
    geo = geometric_reason(m)
    if geo or not m.blocked:
        return geo
    blocked = [f for f, _ in m.blocked]
    longer_may_help = any(f.startswith(("target[", "waypoint[")) for f in blocked)
    has_time = budget is None or not budget.expired()
    if longer_may_help and has_time and not build(m.problem, m.n_steps * 4, m.formulation,
                                                  with_cuts=False).blocked:
        return "horizon", _horizon_sentence(m, blocked, None, budget)  # out of reach comes into reach
    return blocked[0], _sentence(m, blocked[0])


def diagnose(m: Model, budget: Budget) -> tuple[str, str]:
    """(family, sentence) for an infeasible model; family "unexplained" if the budget ran out first."""
    geo = geometric_reason(m)
    if geo:
        return geo

    def left() -> float:
        return budget.slice(10.0)

    blocked_here = [f for f, _ in m.blocked]
    for factor in (2, 4):
        if budget.expired():
            break
        longer = build(m.problem, m.n_steps * factor, m.formulation, with_cuts=False)
        if longer.blocked:
            continue
        r = run(longer.b, time_limit=left(), mip_gap=1.0, feasibility_only=True, clock=budget.clock)
        if r.status.usable:
            return "horizon", _horizon_sentence(m, blocked_here, m.n_steps * factor, budget)
    if blocked_here:
        return blocked_here[0], _sentence(m, blocked_here[0])
    families = [f for f in m.b.row_family if f not in ("dynamics", "fuel", "cost", "cuts")]
    rank = ["target", "waypoint", "order", "min_speed", "separation", "obstacle", "speed", "force"]
    order = sorted(families, key=lambda f: rank.index(f.split("[")[0]) if f.split("[")[0] in rank else 99)
    undecided = False
    for fam in order:
        if budget.expired():
            undecided = True
            break
        r = run(relaxed(m.b, [fam]), time_limit=left(), mip_gap=1.0, feasibility_only=True,
                clock=budget.clock)
        if r.status.usable:
            return fam, _sentence(m, fam)
        undecided |= r.status != "infeasible"
    if undecided:
        return UNEXPLAINED, (f"proven infeasible, but the time limit ran out before the constraint family "
                             f"that makes it so was found (a horizon of {m.n_steps * m.dt:.0f} s); "
                             "diagnose it with a longer time limit")
    return "combination", ("no single constraint family explains it: several together make the problem "
                           "infeasible")


def _unblocked_steps(m: Model, hi: int, budget: Budget | None) -> int:
    """Fewest steps (up to hi, which reachability does not rule out) whose model reachability does
    not rule out: no plan can be shorter. Reachability only loosens with more steps, so bisect; with
    the budget spent, the fewest not yet ruled out (still a true lower bound)."""
    lo = m.n_steps + 1
    while lo < hi:
        if budget is not None and budget.expired():
            return lo
        mid = (lo + hi) // 2
        if build(m.problem, mid, m.formulation, with_cuts=False).blocked:
            lo = mid + 1
        else:
            hi = mid
    return hi


def _horizon_sentence(m: Model, blocked: list[str], found: int | None, budget: Budget | None = None) -> str:
    """found: a horizon (steps) known to have a plan, or None (then reachability allows 4x)."""
    t, dt = m.n_steps * m.dt, m.dt
    what = f" ({', '.join(blocked)} out of reach)" if blocked else ""
    at_least = _unblocked_steps(m, found or m.n_steps * 4, budget) if blocked else None
    parts = [f"horizon too short: no plan fits in {m.n_steps} steps ({t:.0f} s){what}"]
    if at_least is not None and (found is None or at_least < found):
        parts.append(f"no plan can take less than {at_least * dt:.0f} s (reachability)")
    if found is not None:
        parts.append(f"one exists with {found * dt:.0f} s")
    parts.append("give a longer horizon")
    return "; ".join(parts)
