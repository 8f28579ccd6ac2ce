"""When the search MILP is worth waiting for: its proven bound against the best plan in hand.

The heuristic tour is the first answer, in milliseconds. Planning time counts against the search
(thesis 6.8), so the MILP that may improve on it runs only while the flight time it could still
save is more than the wait it would cost: after each step of its horizon search the bound says how
much faster any plan could be, and the last step's duration how long the next is likely to take
(they get harder, not easier, near the optimum). The first sentence this returns stops the search.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from planning.milp.run import SolveProgress


@dataclass
class WorthWaiting:
    """A stop rule for `planning.milp.solve(enough=...)`: `heuristic_s` is the tour's flight time."""

    heuristic_s: float
    history: list[SolveProgress] = field(default_factory=list)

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
        return None
