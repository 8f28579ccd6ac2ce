"""Keeping UAVs apart in time: closest approach while airborne, staggered take-offs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from planning.plan import UavPath
from planning.search.routing import SAMPLE_DT


def airborne(path: UavPath) -> tuple[float, float]:
    """Times between leaving the start and landing (a UAV at rest at either end is on the ground)."""
    moving = [s.t for s in path.samples if math.hypot(s.vx, s.vy) > 1e-6]
    if not moving:
        return (math.inf, -math.inf)
    return moving[0] - SAMPLE_DT, moving[-1] + SAMPLE_DT


def closest_approach(paths: Sequence[UavPath]) -> float:
    """Smallest distance between any two UAVs at equal times while both are airborne."""
    best = math.inf
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            a, b = paths[i].samples, paths[j].samples
            (a0, a1), (b0, b1) = airborne(paths[i]), airborne(paths[j])
            lo, hi = max(a0, b0), min(a1, b1)
            if hi <= lo:
                continue
            t = np.arange(lo, hi, 0.25)
            pa = [np.interp(t, [s.t for s in a], [getattr(s, k) for s in a]) for k in ("x", "y")]
            pb = [np.interp(t, [s.t for s in b], [getattr(s, k) for s in b]) for k in ("x", "y")]
            best = min(best, float(np.min(np.hypot(pa[0] - pb[0], pa[1] - pb[1]))))
    return best


def delayed(path: UavPath, delay: float) -> UavPath:
    first = path.samples[0]
    held = [replace(first, t=first.t + k) for k in np.arange(0.0, delay, SAMPLE_DT)]
    moved = [replace(s, t=s.t + delay) for s in path.samples]
    shift = len(held)
    return replace(path, samples=tuple(held + moved),
                   visits=tuple(replace(v, index=v.index + shift) for v in path.visits),
                   arrival_index=None if path.arrival_index is None else path.arrival_index + shift)


def separate(paths: list[UavPath], separation: float) -> tuple[list[UavPath], list[str]]:
    """Hold later UAVs on the ground until no two come closer than `separation` (shared bases)."""
    notes = []
    for i in range(1, len(paths)):
        delay = 0.0
        while closest_approach(paths[: i + 1]) < separation and delay < 600.0:
            delay += 5.0
            paths[i] = delayed(paths[i], 5.0)
        if delay:
            notes.append(f"{paths[i].name} takes off {delay:.0f} s later to keep {separation:g} m separation")
    return paths, notes
