"""The whole MILP of one problem at one horizon, its constraint families added in order.

Kept apart from model.py (the variable layout every family module builds on), so that the family
modules import the model and this module imports them, one way.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from planning.milp.avoidance import add_obstacles, add_separation
from planning.milp.cuts import add_cuts
from planning.milp.geometry import pieces
from planning.milp.model import Model
from planning.milp.motion import add_min_speed, add_motion_limits, add_states
from planning.milp.options import Formulation
from planning.milp.reach import uav_reach
from planning.milp.targets import add_cost, add_targets, add_waypoints
from planning.problem import Problem


def build(problem: Problem, n_steps: int, formulation: Formulation, *, with_cuts: bool = True,
          fuel_cap: float | None = None, deadline: float | None = None,
          clock: Callable[[], float] = time.monotonic) -> Model:
    """The whole model; with_cuts=False leaves the cuts to a later `add_cuts` (after a warm start).

    fuel_cap (min-fuel only): only plans using at most this much fuel are wanted (an incumbent's
    fuel). Total velocity change is then at most dt * cap / mass, which shrinks the reachable sets,
    the big-M values and the velocity bounds; a row keeps the fuel under the cap.
    deadline (on `clock`): BuildTimeout once it passes.
    """
    m = Model(problem=problem, n_steps=n_steps, formulation=formulation, build_deadline=deadline, clock=clock)
    m.pieces = pieces(problem)
    if fuel_cap is not None and problem.planner.cost == "fuel":
        m.dv_max = problem.planner.dt * fuel_cap / problem.vehicle.mass
    for p, u in enumerate(problem.uavs):
        m.check_time(f"reachable sets of {u.name}")
        m.reach.append(uav_reach(problem, u, n_steps, target_at_end=m.arrival_kind(p) is not None,
                                 dv_max=m.dv_max))
        out = [k for k, r in enumerate(m.reach[p].forward) if r.is_empty]
        if out:
            m.blocked.append((f"area[{u.name}]", f"is carried out of the area bounds by step {out[0]}"))
        elif m.arrival_kind(p) is not None and any(r.is_empty for r in m.reach[p].full[1:]):
            m.blocked.append((f"target[{u.name}]", "cannot be reached within the horizon"))
    add_states(m)
    add_targets(m)  # before min speed and avoidance: they are relaxed after arrival
    add_motion_limits(m)
    add_min_speed(m)
    add_waypoints(m)
    add_obstacles(m)
    add_separation(m)
    add_cost(m)
    if m.dv_max is not None:
        cols = [int(c) for w in m.fuel for c in w.ravel()]
        m.b.le(cols, [1.0] * len(cols), fuel_cap, "cost")
    if formulation.cuts and with_cuts:
        add_cuts(m)
    return m
