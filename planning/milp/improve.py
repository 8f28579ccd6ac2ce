"""Large-neighbourhood search on the incumbent: re-optimise one time window at a time.

HiGHS rarely improves a big-M trajectory incumbent by itself (its bound stays near the root), so
before the full search the plan is polished: all binaries outside a window of steps are fixed to
the incumbent, the window's binaries are free, and the small MIP is solved with the incumbent as
its start. Windows slide along the horizon; passes repeat while they pay off.
"""

from __future__ import annotations

import numpy as np

from planning.milp.budget import Budget
from planning.milp.model import Model
from planning.milp.run import run
from planning.milp.warmstart import binary_steps


def improve(m: Model, x: np.ndarray, budget: Budget, *, window: int = 14, stride: int = 7,
            sub_time: float = 1.5, min_pass_gain: float = 0.005) -> np.ndarray:
    """Another pass only while the last one gained at least `min_pass_gain` (relative): later passes
    mostly spend their windows' time limits for nothing, time the full search can use better."""
    step = binary_steps(m)
    cost = np.array(m.b.cost)
    best, best_obj = x, float(cost @ x)
    n = m.n_steps
    improved = True
    while improved and not budget.expired():
        improved = False
        pass_start = best_obj
        for lo in range(0, max(1, n - window + stride), stride):
            left = budget.left()
            if left <= 0.2:
                break
            b = m.b.with_own_bounds()
            for c in m.b.integer:
                k = step.get(c, -1)
                if not lo <= k < lo + window:
                    b.lb[c] = b.ub[c] = float(round(best[c]))
            r = run(b, time_limit=min(sub_time, left), mip_gap=1e-4, start=best, clock=budget.clock)
            better = r.objective is not None and r.objective < best_obj - 1e-6 * max(1.0, best_obj)
            if r.x is not None and better:
                best, best_obj = r.x, r.objective
        improved = best_obj < pass_start - min_pass_gain * max(abs(pass_start), 1e-9)
    return best
