"""When the search MILP is worth waiting for: its proven bound against the best plan in hand.

The heuristic tour is the first answer, in milliseconds. Planning time counts against the search
(thesis 6.8), so the MILP that may improve on it runs only while the flight time it could still
save is more than the wait it would cost: after each step of its horizon search the bound says how
much faster any plan could be, and the last step's duration how long the next is likely to take
(they get harder, not easier, near the optimum). Each step is capped (PROBE_CAP), so the rule
hears from the search every few seconds, and two steps in a row that moved neither the plan nor the
bound end it too. The cap counts branch-and-bound nodes, so that which steps answer does not depend
on how loaded the machine is. The first sentence this returns stops the search.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from planning.milp.run import ProbeCap, SolveProgress

# The thesis cases' probes answer within 1-349 nodes (0.01-1.6 s on the 2-core machine; case 4's
# 69 s plan needs the 349); a two-UAV polygon field's root alone ran 22 s for nothing.
PROBE_CAP = ProbeCap(nodes=600, root_s=4.0)
FRUITLESS_STEPS = 2


@dataclass
class WorthWaiting:
    """A stop rule for `planning.milp.solve(enough=..., probe_cap=...)`: `heuristic_s` is the
    tour's flight time."""

    heuristic_s: float
    probe_cap: ProbeCap = PROBE_CAP
    history: list[SolveProgress] = field(default_factory=list)

    def solve_options(self) -> dict[str, Any]:
        """Keyword arguments for `planning.milp.solve`: this rule, the probe cap, and no search for
        plans slower than the tour."""
        return {"enough": self, "probe_cap": self.probe_cap, "useful_below_s": self.heuristic_s}

    def _fruitless_steps(self) -> int:
        """How many of the last steps moved neither plan nor bound. Before the first there was no
        plan, and its bound may be the one the search started from, so it counts if it found none."""
        states = [(None, self.history[0].bound)] + [(q.incumbent, q.bound) for q in self.history]
        run = 0
        for before, after in zip(reversed(states[:-1]), reversed(states[1:]), strict=True):
            if before != after:
                break
            run += 1
        return run

    def __call__(self, p: SolveProgress) -> str | None:
        last = self.history[-1].elapsed_s if self.history else 0.0
        self.history.append(p)
        if p.bound is None:
            return None
        step = p.elapsed_s - last
        if p.bound >= self.heuristic_s:
            return (f"its bound shows no plan of its model flies under {p.bound:.0f} s, and the "
                    f"heuristic tour flies {self.heuristic_s:.0f} s")
        best = min(self.heuristic_s, p.incumbent if p.incumbent is not None else self.heuristic_s)
        gain = best - p.bound
        if gain <= step:
            return (f"at most {gain:.0f} s of flight was left to gain over the {best:.0f} s in hand, "
                    f"less than the {step:.1f} s its last step took")
        if self._fruitless_steps() >= FRUITLESS_STEPS:
            before = self.history[:-FRUITLESS_STEPS]
            since = before[-1].elapsed_s if before else 0.0
            return (f"its last {FRUITLESS_STEPS} steps ({p.elapsed_s - since:.1f} s) found neither a faster "
                    f"plan nor a higher bound than {p.bound:.0f} s")
        return None
