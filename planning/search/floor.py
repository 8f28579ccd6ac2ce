"""How soon any plan could finish a search: a proven floor under the makespan of k UAVs.

Each waypoint must be visited by some UAV that then flies home, so no plan ends before the farthest
waypoint's out-and-back from its nearest base (the old floor). With k UAVs, any k + 1 waypoints
hold two that one UAV visits (pigeonhole), and that UAV flies at least its shortest route through
both: so the floor is also the cheapest such pair route within the k + 1, for whichever set of
k + 1 makes it largest. Over the thesis case-3 area with bases along its west edge this proves what
the tours found: two UAVs cannot finish 45 % sooner than one (floor 61 s, 45 % needs 58 s), three
cannot finish 60 % sooner (floor 48 s, 60 % needs 42 s). Straight lines at v_max, so turns, take-off
and landing only add to it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

from planning.geometry import out_and_back

Point = tuple[float, float]
Ends = tuple[Point, Point]  # (start, base) of one UAV

# Waypoints (the farthest out and back) the pigeonhole sets are drawn from: C(12, 4) = 495 sets for
# three UAVs. Any subset gives a valid floor; the farthest give the highest.
CANDIDATES = 12


def _pair(ends: Sequence[Ends], p: Point, q: Point) -> float:
    d = math.dist(p, q)
    return min(min(math.dist(s, p) + math.dist(q, b), math.dist(s, q) + math.dist(p, b)) + d
               for s, b in ends)


def makespan_floor(ends: Sequence[Ends], waypoints: Sequence[Point], v_max: float) -> float:
    """Seconds no plan of these UAVs (start, base) visiting every waypoint can finish under."""
    if not waypoints:
        return 0.0
    far = sorted(waypoints, key=lambda p: out_and_back(ends, p), reverse=True)
    best = out_and_back(ends, far[0])
    k = len(ends)
    pool = far[:CANDIDATES]
    if len(pool) > k:
        pairs = {(i, j): _pair(ends, pool[i], pool[j])
                 for i, j in itertools.combinations(range(len(pool)), 2)}
        for group in itertools.combinations(range(len(pool)), k + 1):
            best = max(best, min(pairs[ij] for ij in itertools.combinations(group, 2)))
    return best / v_max
