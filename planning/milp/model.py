"""The MILP of one problem at one horizon: variable layout and the order families are added in."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from planning.milp.builder import ModelBuilder
from planning.milp.geometry import Piece
from planning.milp.options import Formulation
from planning.milp.reach import UavReach, axis_range
from planning.problem import Problem, ProblemError

THESIS_BIG_M = 1000.0


class BuildTimeout(Exception):
    """The time limit ran out while the model was still being built; the message says how far."""


class VisitBinary(NamedTuple):
    """Waypoint visited by `uav` at `step` when column `col` is 1 (6.17-6.18)."""

    uav: int
    step: int
    col: int


class SideBinaries(NamedTuple):
    """One obstacle disjunction: `uav` between `steps` keeps outside one side; a column per side."""

    uav: int
    steps: Sequence[int]
    sides: list[tuple[tuple[np.ndarray, float], int]]  # ((normal, offset), col)


class SeparationBinaries(NamedTuple):
    """One separation disjunction between `uav` and `other` at `steps`; a column per axis side."""

    uav: int
    other: int
    steps: Sequence[int]
    axes: list[tuple[np.ndarray, int]]  # (unit direction the pair is apart along, col)


@dataclass
class Model:
    problem: Problem
    n_steps: int
    formulation: Formulation
    b: ModelBuilder = field(default_factory=ModelBuilder)
    state: list[np.ndarray] = field(default_factory=list)  # per UAV (N+1, 4) cols x, y, vx, vy
    force: list[np.ndarray] = field(default_factory=list)  # per UAV (N, 2) cols fx, fy
    fuel: list[np.ndarray] = field(default_factory=list)  # per UAV (N, 2) cols |fx|, |fy| slacks
    reach: list[UavReach] = field(default_factory=list)
    # arrival binaries per UAV {step: col}; cumulative "arrived by step k" columns {step: col}
    arrival: list[dict[int, int]] = field(default_factory=list)
    arrived: list[dict[int, int]] = field(default_factory=list)
    stays: list[bool] = field(default_factory=list)  # True: base, position kept after arrival
    visits: list[list[VisitBinary]] = field(default_factory=list)  # per waypoint, its candidates
    pieces: list[Piece] = field(default_factory=list)
    arrival_time: list[tuple[list[int], list[float]]] = field(default_factory=list)  # per UAV (cols, coefs)
    side_binaries: list[SideBinaries] = field(default_factory=list)  # each obstacle disjunction's
    separation_binaries: list[SeparationBinaries] = field(default_factory=list)  # each pair's
    # (uav, step) -> binaries choosing the min-speed direction
    speed_binaries: dict[tuple[int, int], list[int]] = field(default_factory=dict)
    # Found while building: a family whose every option was pruned away (model is infeasible).
    blocked: list[tuple[str, str]] = field(default_factory=list)
    # Cap on the total velocity change from a fuel budget (build(fuel_cap=...)), None: no cap.
    dv_max: float | None = None
    # Least fuel of the obstacle-free tour (cuts.tour_bound), when computed.
    fuel_bound: float | None = None
    # The warm start's visibility routes, kept: its references fly the same routes many times.
    # They depend on the problem and horizon only, so a rebuilt model may share them.
    routes: dict = field(default_factory=dict)
    # The warm start's disjunction tables (columns of this model: never shared).
    side_tables: dict = field(default_factory=dict)
    # Waypoint indices per UAV in a visiting order known to be good (a caller's heuristic tour): the
    # warm start's first reference. Every waypoint in exactly one list; None: the warm start's own.
    orders: list[list[int]] | None = None
    # Per UAV, the path that tour flew (planning.milp.track_reference.FlownTrack): the warm start's
    # first reference, at the tour's own timing. None: none given.
    tracks: list | None = None
    # When building must stop (the solve's deadline on `clock`), None: never. Building is the one
    # stage HiGHS cannot time: 40 obstacles over 1000 steps took 75 s under a 5 s limit.
    build_deadline: float | None = None
    clock: Callable[[], float] = time.monotonic

    def check_time(self, where: str) -> None:
        """BuildTimeout if the build deadline has passed; `where` names what was being added."""
        if self.build_deadline is not None and self.clock() > self.build_deadline:
            raise BuildTimeout(f"the time limit ran out while the model was being built ({where}, "
                               f"{self.n_steps} steps per UAV, {len(self.b.integer)} binaries so far)")

    @property
    def dt(self) -> float:
        return self.problem.planner.dt

    @property
    def uses_arrival(self) -> bool:
        return any(self.arrival)

    def arrival_kind(self, p: int) -> str | None:
        """'arrival' (binaries choose the step), 'end' (at the last step) or None (no target)."""
        u = self.problem.uavs[p]
        if u.base is not None:
            return "arrival"
        if u.goal is None and u.final is None:
            return None
        return "end" if self.problem.planner.cost == "fuel" else "arrival"

    def arrived_col(self, p: int, k: int) -> int | None:
        """Column equal to 1 once UAV p has arrived at or before step k (None: cannot have)."""
        cols = self.arrived[p] if p < len(self.arrived) else {}
        if not cols:
            return None
        if k in cols:
            return cols[k]
        first = min(cols)
        return None if k < first else cols[max(cols)]

    def _bounding(self, p: int, k: int) -> str:
        full = self.reach[p].full[k]
        return "full" if self.arrival_kind(p) != "arrival" and not full.is_empty else "forward"

    def bounding_set(self, p: int, k: int):
        """A set holding UAV p's position at step k in every feasible plan: the two-sided reachable
        set when the target is met at the last step (nothing is relaxed before it), else the forward one."""
        return getattr(self.reach[p], self._bounding(p, k))[k]

    def bounding_span(self, p: int, k: int, n) -> tuple[float, float]:
        """min and max of n·q over bounding_set(p, k)."""
        return self.reach[p].span(self._bounding(p, k), k, n)

    def big_m_axis(self, p: int, k: int, axis: int, ref: float, sign: int) -> float:
        """Smallest M with sign*(q_k - ref) <= M for every reachable q_k (q = x or y)."""
        if not self.formulation.tight_big_m:
            return self.thesis_big_m
        x0, y0, x1, y1 = axis_range(self.bounding_set(p, k))
        lo, hi = (x0, x1) if axis == 0 else (y0, y1)
        return max(0.0, (hi - ref) if sign > 0 else (ref - lo))

    @property
    def thesis_big_m(self) -> float:
        r = self.problem
        pts = [u.start[:2] for u in r.uavs] + [w.at for w in r.waypoints]
        span = max(max(abs(c) for c in p) for p in pts) if pts else 0.0
        return max(THESIS_BIG_M, 4 * span)


# Steps per UAV the MILP is built with at most: the thesis's horizons are 20-100 steps, and a model
# past this size takes gigabytes and minutes before the solver even starts.
MAX_STEPS = 1000


def horizon_steps(problem: Problem, seconds: float) -> int:
    """Steps of `seconds` at the planner's dt; ProblemError beyond MAX_STEPS (checked before any
    model is built, so a tiny dt or a huge horizon fails at once with a sentence)."""
    dt = problem.planner.dt
    steps = seconds / dt
    if not steps <= MAX_STEPS:
        given = "planner.horizon" if problem.planner.horizon is not None else "planner.dt"
        raise ProblemError(given, f"a horizon of {seconds:g} s at dt = {dt:g} s is {steps:.3g} steps; the "
                           f"MILP is built with at most {MAX_STEPS} steps per UAV: raise dt or shorten "
                           "the horizon")
    return max(1, int(math.ceil(steps - 1e-9)))
