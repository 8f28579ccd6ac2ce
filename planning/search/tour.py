"""A fast heuristic tour: share an ordered list of stops among UAVs and polish each share.

The stops (the zig-zag waypoints, or the dense points of a pattern) are cut into one contiguous
run per UAV. The cut points are found by bisection on the makespan (a UAV takes stops while its
out-and-back time stays within it), trying every assignment of runs to UAVs. Straight-line times
at v_max are used for the split; the caller flies the result with the real turn limits. Each
share is then improved with 2-opt when its order is free.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

Point = tuple[float, float]
Ends = tuple[Point, Point]  # (start, base) of one UAV


class _Runs:
    """Out-and-back lengths of contiguous runs of stops in O(1) (prefix sums of the legs)."""

    def __init__(self, stops: Sequence[Point], whole: set[int] | None = None):
        self.stops = stops
        self.whole = whole  # run starts that need no lead-in; others begin at the previous stop
        self.cum = [0.0]
        for a, b in zip(stops, stops[1:], strict=False):
            self.cum.append(self.cum[-1] + math.dist(a, b))

    def length(self, start: Point, i: int, j: int, base: Point) -> float:
        """start -> stops[i:j] -> base (0 for an empty run: the UAV stays home)."""
        if j <= i:
            return 0.0
        if self.whole is not None and i > 0 and i not in self.whole:
            i -= 1
        s = self.stops
        return math.dist(start, s[i]) + self.cum[j - 1] - self.cum[i] + math.dist(s[j - 1], base)


def _greedy(runs: _Runs, ends: Sequence[Ends], limit: float, allowed: Sequence[int]) -> list[int] | None:
    """Cut indices when each UAV in turn takes as many stops as fit in `limit` metres, cutting
    only at `allowed` indices (sorted, ending with len(stops))."""
    n = len(runs.stops)
    cuts, i = [], 0
    for k, (start, base) in enumerate(ends):
        j = i
        if k == len(ends) - 1:
            j = n
        else:
            for c in allowed:
                if c <= i:
                    continue
                if runs.length(start, i, c, base) > limit:
                    break
                j = c
        if runs.length(start, i, j, base) > limit + 1e-6:
            return None
        cuts.append(j)
        i = j
    return cuts if cuts[-1] == n else None


def split(stops: Sequence[Point], ends: Sequence[Ends], cuts_at: Sequence[int] | None = None,
          lanes_from: set[int] | None = None) -> list[tuple[int, int]]:
    """Per UAV (in the order of `ends`), the [start, end) range of stops it flies; runs are cut
    only at the indices `cuts_at` when given (e.g. lane boundaries, so no lane is split). With
    `lanes_from` (the lane starts), a run starting mid-lane is costed from the previous stop, as
    the UAV flying it first finishes the lane the previous UAV left."""
    n_uav = len(ends)
    if n_uav == 1:
        return [(0, len(stops))]
    allowed = sorted({c for c in (cuts_at if cuts_at is not None else range(len(stops) + 1))
                      if 0 < c <= len(stops)} | {len(stops)})
    runs = _Runs(stops, lanes_from)
    best: tuple[float, list[tuple[int, int]]] | None = None
    for perm in itertools.permutations(range(n_uav)):
        order = [ends[p] for p in perm]
        lo, hi = 0.0, max(runs.length(a, 0, len(stops), b) for a, b in ends)
        cuts = _greedy(runs, order, hi, allowed)
        if cuts is None:
            continue
        for _ in range(40):
            mid = (lo + hi) / 2.0
            c = _greedy(runs, order, mid, allowed)
            if c is None:
                lo = mid
            else:
                hi, cuts = mid, c
        if best is None or hi < best[0]:
            ranges, start = [None] * n_uav, 0
            for p, end in zip(perm, cuts, strict=True):
                ranges[p] = (start, end)
                start = end
            best = (hi, ranges)  # type: ignore[assignment]
    assert best is not None
    return best[1]


def reversal_terms(xy: np.ndarray, i: int, j0: int) -> tuple[np.ndarray, float, np.ndarray]:
    """For reversing route points xy[i..j], each j from j0 to len(xy) - 2: the two new legs'
    length (a-c plus b-d), and the old legs a-b and c-d, where a = xy[i-1], b = xy[i], c = xy[j]
    and d = xy[j+1]. All j at once: a pure-Python double loop was most of a 400-stop tour's time."""
    a, b = xy[i - 1], xy[i]
    c, d = xy[j0:-1], xy[j0 + 1:]
    new = np.hypot(c[:, 0] - a[0], c[:, 1] - a[1]) + np.hypot(d[:, 0] - b[0], d[:, 1] - b[1])
    return new, math.hypot(b[0] - a[0], b[1] - a[1]), np.hypot(*(d - c).T)


def two_opt(base: Point, stops: list[Point], back: Point, *, max_rounds: int = 50) -> list[Point]:
    """Reverse sub-runs while that shortens base -> stops -> back (each round tries every i, and
    for each i every j in turn, on the route as the reversals before left it)."""
    route = [base, *stops, back]
    xy = np.array(route, dtype=float)
    n = len(route)
    for _ in range(max_rounds):
        improved = False
        for i in range(1, n - 2):
            j0 = i + 1
            while j0 < n - 1:
                new, ab, cd = reversal_terms(xy, i, j0)
                hits = np.flatnonzero(new < ab + cd - 1e-9)
                if not len(hits):
                    break
                j = j0 + int(hits[0])
                route[i:j + 1] = reversed(route[i:j + 1])
                xy[i:j + 1] = xy[i:j + 1][::-1].copy()
                improved, j0 = True, j + 1
        if not improved:
            break
    return route[1:-1]


def tour(stops: Sequence[Point], ends: Sequence[Ends], *, free_order: bool = True,
         cuts_at: Sequence[int] | None = None) -> list[list[Point]]:
    """The stops each UAV visits, in order (start and base not included)."""
    shares = [list(stops[a:b]) for a, b in split(stops, ends, cuts_at)]
    if free_order:
        shares = [two_opt(a, s, b) if len(s) > 2 else s for (a, b), s in zip(ends, shares, strict=True)]
    return shares
