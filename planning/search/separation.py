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


def _track(path: UavPath) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float]]:
    t = np.array([s.t for s in path.samples])
    x = np.array([s.x for s in path.samples])
    y = np.array([s.y for s in path.samples])
    return t, x, y, airborne(path)


def _pair_approach(a: tuple, b: tuple, delay_b: float = 0.0) -> float:
    """Closest approach of two tracks (from `_track`) while both are airborne, `b` held
    `delay_b` seconds longer on the ground."""
    (ta, xa, ya, (a0, a1)), (tb, xb, yb, (b0, b1)) = a, b
    lo, hi = max(a0, b0 + delay_b), min(a1, b1 + delay_b)
    if hi <= lo:
        return math.inf
    t = np.arange(lo, hi, 0.25)
    dx = np.interp(t, ta, xa) - np.interp(t, tb + delay_b, xb)
    dy = np.interp(t, ta, ya) - np.interp(t, tb + delay_b, yb)
    return float(np.min(np.hypot(dx, dy)))


def closest_approach(paths: Sequence[UavPath]) -> float:
    """Smallest distance between any two UAVs at equal times while both are airborne."""
    tracks = [_track(p) for p in paths]
    return min((_pair_approach(tracks[i], tracks[j])
                for i in range(len(tracks)) for j in range(i + 1, len(tracks))), default=math.inf)


def delayed(path: UavPath, delay: float) -> UavPath:
    first = path.samples[0]
    held = [replace(first, t=first.t + k) for k in np.arange(0.0, delay, SAMPLE_DT)]
    moved = [replace(s, t=s.t + delay) for s in path.samples]
    shift = len(held)
    return replace(path, samples=tuple(held + moved),
                   visits=tuple(replace(v, index=v.index + shift) for v in path.visits),
                   arrival_index=None if path.arrival_index is None else path.arrival_index + shift)


def separate(paths: list[UavPath], separation: float) -> tuple[list[UavPath], list[str]]:
    """Hold later UAVs on the ground, 5 s at a time, until none comes closer than `separation`
    to one before it (shared bases). Only the pairs with the UAV being held are measured: the
    ones before it are placed already, and a pair among them that cannot be kept apart must not
    hold this one back too."""
    notes = []
    tracks = [_track(p) for p in paths]
    for i in range(1, len(paths)):
        delay = 0.0
        while delay < 600.0 and min(_pair_approach(t, tracks[i], delay) for t in tracks[:i]) < separation:
            delay += 5.0
        if delay:
            paths[i] = delayed(paths[i], delay)
            tracks[i] = _track(paths[i])
            notes.append(f"{paths[i].name} takes off {delay:.0f} s later to keep {separation:g} m separation")
    return paths, notes
