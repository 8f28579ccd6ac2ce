"""One time budget shared by every HiGHS run of a solve: warm start, improvement, search, diagnosis.

A re-plan in flight asks for a plan within T seconds; if each stage kept its own time limit the
stages would add up to several times T. Every stage instead asks the budget for its slice, which
is never more than what is left, and the clock is injected so that the split can be tested
without waiting.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable


class Budget:
    def __init__(self, seconds: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.start = clock()
        self.deadline = self.start + max(0.0, float(seconds))

    def elapsed(self) -> float:
        return self.clock() - self.start

    def left(self) -> float:
        return max(0.0, self.deadline - self.clock())

    def slice(self, cap: float = math.inf, share: float = 1.0) -> float:
        """Seconds for the next stage: `share` of what is left, at most `cap`."""
        return max(0.0, min(cap, share * self.left()))

    def sub(self, seconds: float) -> Budget:
        """A budget for one stage that ends no later than this one."""
        out = Budget(0.0, self.clock)  # starts now, by one reading of the clock
        out.deadline = min(self.deadline, out.start + max(0.0, seconds))
        return out

    def expired(self, reserve: float = 0.0) -> bool:
        return self.left() <= reserve
