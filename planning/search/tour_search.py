"""Local search on a tour's shares: move runs of stops between and within UAVs while that shortens
the longest route (the makespan), then the sum of routes.

The split of `tour.py` cuts the list of stops into contiguous runs, one per UAV, and 2-opt polishes
each run on its own. Neither moves a stop from one UAV to another, nor a stop within a run to where
it joins best, so two UAVs over one area can end up with a long transit each (thesis case-3 area,
bases along its west edge: 37 % sooner than one UAV). The moves here are those of the vehicle
routing literature: or-opt (a run of one to three stops, either way round, to any place in any
route) and 2-opt within a route. Lengths are straight lines, as the split's are; the caller flies
the result with the real turn limits and keeps it only if it flies sooner. The work is bounded by a
count of evaluated moves, not seconds, so a loaded machine gives the same tour.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planning.search.lawnmower import path_length
from planning.search.tour import reversal_terms

Point = tuple[float, float]
Ends = tuple[Point, Point]  # (start, base) of one UAV

SEGMENTS = (1, 2, 3)
# Moves evaluated in all: about 0.3 s of Python on the 2-core machine. The thesis cases (8-17 stops)
# converge within a few thousand; a 400-stop area stops at the budget with what it has gained.
MOVE_BUDGET = 400_000


def route_length(start: Point, stops: Sequence[Point], base: Point) -> float:
    """start -> stops -> base in straight lines; 0 for no stops: a UAV with no share stays home."""
    if not stops:
        return 0.0
    return math.dist(start, stops[0]) + math.dist(stops[-1], base) + path_length(stops)


def _key(lengths: Sequence[float]) -> tuple[float, float]:
    return (max(lengths), sum(lengths))


def _better(new: tuple[float, float], old: tuple[float, float]) -> bool:
    return new[0] < old[0] - 1e-6 or (new[0] < old[0] + 1e-9 and new[1] < old[1] - 1e-6)


class _Search:
    def __init__(self, shares: Sequence[Sequence[Point]], ends: Sequence[Ends], budget: int):
        self.routes = [list(s) for s in shares]
        self.ends = list(ends)
        self.lengths = [route_length(a, r, b) for (a, b), r in zip(self.ends, self.routes, strict=True)]
        self.budget = budget

    def or_opt(self) -> bool:
        """The first improving move of a run of stops to another place; True if one was made."""
        n_uav = len(self.routes)
        for u in range(n_uav):
            route = self.routes[u]
            for i in range(len(route)):
                for seg_len in SEGMENTS:
                    if i + seg_len > len(route):
                        break
                    if self._move_run(u, i, seg_len):
                        return True
                    if self.budget <= 0:
                        return False
        return False

    def _move_run(self, u: int, i: int, seg_len: int) -> bool:
        route = self.routes[u]
        seg = route[i:i + seg_len]
        rest = route[:i] + route[i + seg_len:]
        inner = path_length(seg)
        rest_len = route_length(self.ends[u][0], rest, self.ends[u][1])
        old = _key(self.lengths)
        for v in range(len(self.routes)):
            target = rest if v == u else self.routes[v]
            lengths = list(self.lengths)
            lengths[u] = rest_len
            base_len = lengths[v]
            # Every place j (between nodes j and j+1 of start + target + base), each way round.
            nodes = np.array([self.ends[v][0], *target, self.ends[v][1]], dtype=float)
            p, q = nodes[:-1], nodes[1:]
            gap = np.hypot(*(q - p).T) if target else np.zeros(len(p))  # an empty route costs nothing
            added = np.stack([_dist(p, run[0]) + inner + _dist(q, run[-1]) - gap
                              for run in (seg, seg[::-1])], axis=1).ravel()
            new = base_len + added
            # The makespan and the total as _key has them: the other routes' max, the sum in order.
            others = lengths[:v] + lengths[v + 1:]
            top = np.maximum(new, max(others)) if others else new
            total = sum(lengths[:v]) + new
            for later in lengths[v + 1:]:
                total = total + later
            better = (top < old[0] - 1e-6) | ((top < old[0] + 1e-9) & (total < old[1] - 1e-6))
            hits = np.flatnonzero(better)
            if not len(hits):
                self.budget -= len(added)
                continue
            k = int(hits[0])
            self.budget -= k + 1
            j, run = k // 2, (seg, seg[::-1])[k % 2]
            if v != u:
                self.routes[u] = rest
            self.routes[v] = target[:j] + list(run) + target[j:]
            lengths[v] = float(new[k])
            self.lengths = lengths
            return True
        return False

    def two_opt(self) -> bool:
        """The first improving reversal of a sub-run within a route; True if one was made."""
        for u, route in enumerate(self.routes):
            full = np.array([self.ends[u][0], *route, self.ends[u][1]], dtype=float)
            for i in range(1, len(full) - 2):
                new, ab, cd = reversal_terms(full, i, i + 1)
                delta = new - ab - cd
                hits = np.flatnonzero(delta < -1e-6)
                if not len(hits):
                    self.budget -= len(delta)
                    continue
                k = int(hits[0])
                self.budget -= k + 1
                j = i + 1 + k
                route[i - 1:j] = reversed(route[i - 1:j])
                self.lengths[u] += float(delta[k])
                return True
        return False


def _dist(pts: np.ndarray, p: Point) -> np.ndarray:
    return np.hypot(pts[:, 0] - p[0], pts[:, 1] - p[1])


def improve(shares: Sequence[Sequence[Point]], ends: Sequence[Ends], *,
            budget: int = MOVE_BUDGET) -> list[list[Point]]:
    """The shares (the stops each UAV visits, in order) after or-opt and 2-opt moves while they
    shorten the longest straight-line route, then the total; every stop stays in exactly one share."""
    search = _Search(shares, ends, budget)
    while search.budget > 0 and (search.two_opt() or search.or_opt()):
        pass
    return search.routes
