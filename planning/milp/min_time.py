"""Min-time plans by their horizon: the earliest arrival is the shortest horizon that has a plan.

In the min-time model the LP relaxation spreads the arrival binaries over every step, and its bound
stays near the straight-line time whatever the search does (thesis fig. 4.6: 69 s against a true
117 s). "Can every target be met within N steps?" is a much easier question: the model at horizon N
is smaller, its two-sided reachable sets prune most binaries, and HiGHS answers it as a feasibility
problem. So the horizon is bisected between a lower bound and the incumbent's arrival step.

What a probe at N asks, per kind of target:
* a base (return and stay, 6.19-6.20): home by step N and still there STAY steps later, with
  STAY enough to brake from top speed. Any plan of a longer horizon that is home by N, cut after
  N + STAY, is such a plan; so a probe proven infeasible proves that no plan arrives by N, exactly.
* a goal or final state: at the target by step N (the model's reachable sets hold the UAV at the
  target at its last step; minimum speed and avoidance end at arrival). This bound assumes that a
  vehicle able to arrive at step N could also arrive one step later (fly a little slower or wider),
  which fails only in corridors too tight to stretch a path by one step.
A horizon proven infeasible raises the bound to the next step; one with a plan lowers the incumbent
to that plan's last arrival. The plan returned ends at the horizon it was found with.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from planning.geometry import out_and_back
from planning.milp.budget import Budget
from planning.milp.build import build
from planning.milp.model import Model
from planning.milp.options import Formulation
from planning.milp.references import earliest_reference_step
from planning.milp.run import ProbeCap, RunResult, SolveProgress, run
from planning.milp.warmstart import mip_start
from planning.problem import Problem

PROBE_SHARE = 0.5  # of the time left, per horizon tried: later (harder, closer) ones get less
POLISH_SHARE, POLISH_CAP_S = 0.05, 0.3  # kept back for the LP that settles the kept plan
WARM_CAP_S = 0.3  # a probe's warm start: its first-stage LPs answer in milliseconds when they fit


def applies(m: Model) -> bool:
    """Pure min-time with a target for every UAV: the objective is the last arrival."""
    return (m.problem.planner.cost == "time" and m.formulation.horizon_search
            and bool(m.arrival) and all(m.arrival))


def last_arrival(m: Model, x: np.ndarray) -> int:
    """The step at which the last UAV arrives in the solution x of m."""
    steps = []
    for a in m.arrival:
        hit = [k for k, col in a.items() if x[col] > 0.5]
        steps.append(min(hit) if hit else m.n_steps)
    return max(steps)


def _lower_bound(m: Model) -> int:
    """Steps no plan can beat, at top speed in straight lines (obstacles only add to them), at least
    one: each UAV's to its target, and for each waypoint the cheapest UAV's start -> waypoint ->
    target, since some UAV must visit it before it arrives. Without the waypoints, a search whose
    UAVs start on their bases had a bound of one step (3 s against a 1064 s tour) and the horizon
    search began its bisection there."""
    pr = m.problem
    step = pr.ground_speed_max * pr.planner.dt
    slack = pr.planner.waypoint_tolerance * math.sqrt(2)  # box tolerances: the corner is that far
    lb = 1
    for u in pr.uavs:
        d = max(0.0, math.dist(u.start[:2], u.target) - slack)
        lb = max(lb, math.ceil(d / step - 1e-9))
    for w in pr.waypoints:
        near = pr.tolerance(w) * math.sqrt(2) + slack
        d = out_and_back([(u.start[:2], u.target) for u in pr.uavs], w.at)
        lb = max(lb, math.ceil(max(0.0, d - near) / step - 1e-9))
    return lb


def stay_steps(pr: Problem) -> int:
    """Steps a UAV home at its base must stay there in a probe: enough to brake from top speed."""
    veh = pr.vehicle
    return math.ceil(pr.ground_speed_max / (veh.a_max_outer * pr.planner.dt) - 1e-9) + 1


def _probe(pr: Problem, f: Formulation, n: int, stay: int, like: Model) -> Model:
    """The model "every UAV home by step n" (and, with bases, still there `stay` steps later), with
    the warm-start hints of `like`."""
    m = build(pr, n + stay, f)
    m.orders, m.tracks = like.orders, like.tracks
    if stay:
        for p, a in enumerate(m.arrival):
            late = [col for k, col in a.items() if k > n]
            for col in late:
                m.b.ub[col] = 0.0
            if a and len(late) == len(a):
                m.blocked.append((f"target[{pr.uavs[p].name}]", f"cannot be reached by step {n}"))
    return m


def _answer(m: Model, f: Formulation, budget: Budget, share: float, warm: bool = True,
            cap: ProbeCap | None = None) -> RunResult:
    """Has the probe model a plan? Its warm start first (milliseconds when the route fits; not
    tried when `warm` is False), then HiGHS on the feasibility problem with a share of the time left."""
    if m.blocked:
        return RunResult("infeasible", None, None, None, None, 0.0, None, "pruned")
    if f.warm_start and warm:
        x = mip_start(m, budget.sub(budget.slice(WARM_CAP_S, share)), polish=0.0)
        if x is not None:
            return RunResult("feasible", x, None, None, None, 0.0, None, "warm start")
    # Without the sub-MIP heuristics and the restart after the root: on the lawnmower's hardest
    # probes (one step either side of the optimum, thesis 6.10) 2.1-8.9 s instead of 5.8-11 s, the
    # heuristics spending most LP iterations on probes that are infeasible anyway.
    return run(m.b, time_limit=budget.slice(share=share), mip_gap=1.0, feasibility_only=True,
               clock=budget.clock, sub_mip_heuristics=False, restart=False, cap=cap)


def _polished(m: Model, x: np.ndarray, budget: Budget) -> np.ndarray:
    """x with its binaries kept and the continuous part re-solved for the model's own cost: a
    feasibility answer leaves slack in the time of the last UAV home and in the others' times."""
    b = m.b.with_own_bounds()
    for c in m.b.integer:
        b.lb[c] = b.ub[c] = float(round(x[c]))
    r = run(b, time_limit=budget.slice(1.0), mip_gap=1e-6, clock=budget.clock)
    return r.x if r.x is not None else x


def earliest_arrival(m0: Model, start: np.ndarray | None, budget: Budget, mip_gap: float,
                     progress: Callable[[SolveProgress], None] | None = None,
                     enough: Callable[[SolveProgress], str | None] | None = None,
                     probe_cap: ProbeCap | None = None,
                     useful_below_s: float | None = None) -> tuple[RunResult, Model]:
    """Best plan found and its model (whose horizon is that plan's), with the proven bound; `enough`
    may end the search after any probe with a sentence saying why, and no probe's HiGHS run goes
    beyond `probe_cap` (one that runs out moves the search up without proving anything), and
    no horizon of `useful_below_s` or more is tried."""
    pr, f, dt = m0.problem, m0.formulation, m0.problem.planner.dt
    best_m, best_x = m0, start
    ub = last_arrival(m0, start) if start is not None else None
    proven = lo = _lower_bound(m0)  # proven: no plan arrives earlier; lo: the lowest step to try
    hi = (ub - 1) if ub is not None else m0.n_steps
    if useful_below_s is not None:
        hi = min(hi, math.ceil(useful_below_s / dt - 1e-9) - 1)
    nodes, first = 0, (budget.elapsed() if start is not None else None)
    stopped: str | None = None
    out_of_time = False  # a probe left unanswered by its share of the time, not by the node cap
    stay = stay_steps(pr) if any(u.base is not None for u in pr.uavs) else 0
    probes = budget.sub(budget.left() - min(POLISH_CAP_S, POLISH_SHARE * budget.left()))  # rest: polish
    # Largest horizon whose warm start found nothing: a reference that does not fit in n steps fits
    # in fewer even less, so probes at or below it go straight to HiGHS (each failed warm start
    # costs its WARM_CAP_S; on the thesis's lawnmower cases none of them ever fit). Nor does any
    # below the step its route at top speed needs.
    no_warm = earliest_reference_step(m0) - 1 if f.warm_start else 0
    while lo <= hi and not probes.expired():
        mid = (lo + hi) // 2
        m = _probe(pr, f, mid, stay, m0)
        warm = mid > no_warm
        r = _answer(m, f, probes, 1.0 if lo == hi else PROBE_SHARE, warm, probe_cap)  # the last: all of it
        if warm and not m.blocked and r.model_status != "warm start":
            no_warm = mid
        nodes += r.nodes
        if r.status == "infeasible":
            lo = mid + 1
            proven = max(proven, lo)  # no plan arrives by mid, so none by any earlier step either
        elif r.x is not None:
            best_m, best_x, ub = m, r.x, last_arrival(m, r.x)
            hi = ub - 1
            first = first if first is not None else budget.elapsed()
        elif r.root_capped and probe_cap is not None:
            # the next probes are models of about its size, nearer the optimum: no easier
            stopped = (f"its probe of {mid * dt:.0f} s spent {probe_cap.root_s:g} s at the root "
                       f"without a first node: the model is too large for the wait")
            break
        else:
            lo = mid + 1  # no answer in its time: look for a better plan above it, bound unchanged
            out_of_time = out_of_time or probe_cap is None or r.nodes < probe_cap.nodes
        if ub is not None:
            now = SolveProgress(budget.elapsed(), ub * dt, proven * dt, (ub - proven) / ub, "incumbent")
            if progress:
                progress(now)
        else:  # no plan yet: the bound alone may already say there is none worth waiting for
            now = SolveProgress(budget.elapsed(), None, proven * dt, None, "progress")
        why = enough(now) if enough and lo <= hi else None
        if why:
            stopped = why
            break
    top = ub if ub is not None else hi + 1
    if stopped is None and proven < top and (lo > hi or probes.expired()) and probe_cap is not None:
        spent = "the time limit" if out_of_time or lo <= hi else f"their {probe_cap.describe()}"
        stopped = (f"its probes between {proven * dt:.0f} and {top * dt:.0f} s ran out of {spent} "
                   "without an answer")
    if best_x is None and useful_below_s is not None and stopped is None and proven > hi:
        stopped = f"it proved that no plan of its model flies under {useful_below_s:.0f} s"
    if best_x is None:
        status = "infeasible" if proven > m0.n_steps else "no_solution"
        return RunResult(status, None, None, None, None, budget.elapsed(), None,
                         f"horizon search: {status}", nodes, stopped), best_m
    best_x = _polished(best_m, best_x, budget)
    obj = float(np.dot(best_m.b.cost, best_x))
    bound = min(obj, proven * dt)  # the last UAV home takes at least `proven` steps; the rest is >= 0
    gap = (obj - bound) / max(abs(obj), 1e-9)
    status = "optimal" if gap <= max(mip_gap, 1e-9) or ub == proven else "feasible"
    return RunResult(status, best_x, obj, bound, gap, budget.elapsed(), first,
                     f"horizon search: arrival step {ub}, none before step {proven}", nodes, stopped), best_m
