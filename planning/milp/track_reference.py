"""A path another planner already flew (the search's heuristic tour) as the warm start's reference.

The warm start's own references fly each route at a cruise speed of at most 0.75 v_max, safe for
the LP but slow: on the thesis's lawnmower cases its first plan took 153-177 s where the tour that
gave it the order flew 118-128 s. Taking the tour's own timing instead (slowed just enough for the
inscribed speed and force polygons) starts the MILP next to the tour, so its search can only improve
on it, which is what lets the search planner stop as soon as the bound says the rest is not worth it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planning.milp.model import Model
from planning.milp.references import Reference


@dataclass(frozen=True)
class FlownTrack:
    """One UAV's path as samples: times (s), positions (m), when it passed each waypoint it visits
    (index into the problem's waypoints -> s) and when it arrived at its target (None: never)."""

    t: np.ndarray
    xy: np.ndarray
    visits: dict[int, float] = field(default_factory=dict)
    arrival_s: float | None = None

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0


def stretches(m: Model) -> list[float]:
    """Time factors to try, slowest last: the inscribed M-gon's speed and, squared, its force (a path
    slowed by s needs 1/s^2 of the acceleration), then a little more room each time."""
    inscribed = 1.0 / math.cos(math.pi / m.problem.vehicle.polygon_sides)
    return [inscribed * f for f in (1.0, 1.05, 1.15)]


def from_track(m: Model, p: int, track: FlownTrack, stretch: float) -> Reference:
    """UAV p's reference: `track` flown `stretch` times slower, a position per step of m."""
    n, dt = m.n_steps, m.dt
    t0 = float(track.t[0]) if len(track.t) else 0.0
    when = np.arange(n + 1) * dt / stretch + t0
    if len(track.t) < 2:
        start = m.problem.uavs[p].start[:2] if not len(track.t) else track.xy[0]
        ref = np.tile(np.asarray(start, dtype=float), (n + 1, 1))
    else:
        ref = np.stack([np.interp(when, track.t, track.xy[:, 0]), np.interp(when, track.t, track.xy[:, 1])],
                       axis=1)
    visit = {c: max(1, min(n, round((s - t0) * stretch / dt))) for c, s in track.visits.items()}
    arrival = None
    if m.arrival_kind(p) == "arrival":
        end = track.arrival_s if track.arrival_s is not None else t0 + track.duration_s
        arrival = max(1, min(n, math.ceil((end - t0) * stretch / dt - 1e-9)))
    return ref, visit, arrival
