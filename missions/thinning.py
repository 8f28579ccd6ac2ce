"""Thinning a sampled path into the few waypoints an autopilot needs, never at the cost of safety.

A sample is dropped only where the straight shortcut past it keeps clear of every true obstacle
(grown by the clearance) and within `max_dev` of the planned path, both ways; the checks run on
shapely geometry in local metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

XY = tuple[float, float]


class Guards:
    """True obstacles grown by the clearance, in a spatial index for many intersection tests."""

    def __init__(self, obstacles: Sequence[Sequence[XY]], clearance_m: float) -> None:
        self.shapes = [Polygon(o).buffer(clearance_m) for o in obstacles if len(o) >= 3]
        self.tree = shapely.STRtree(self.shapes) if self.shapes else None

    def __bool__(self) -> bool:
        return self.tree is not None

    def hit(self, geom: Any) -> bool:
        return self.tree is not None and len(self.tree.query(geom, predicate="intersects")) > 0


def thin(xy: np.ndarray, must_keep: set[int], guards: Guards, *, max_span: int, max_dev: float) -> list[int]:
    """Samples 1..last to give NAV items: a sample is dropped only if the shortcut past it is safe."""
    last = len(xy) - 1
    kept = []
    i = 0
    while i < last:
        j = i + 1  # the plan's own segment is always allowed
        while (j < last and j not in must_keep and j - i < max_span
               and shortcut_ok(xy, i, j + 1, guards, max_dev)):
            j += 1
        kept.append(j)
        i = j
    return kept


def shortcut_ok(xy: np.ndarray, i: int, j: int, guards: Guards, max_dev: float) -> bool:
    """Segment xy[i] -> xy[j] replaces the planned samples in between: clear and close enough?"""
    chord = LineString([xy[i], xy[j]])
    if chord.length == 0.0:
        return False
    if guards.hit(chord):
        return False
    # Plan -> chord: distance to a segment is convex, so the samples bound it exactly.
    a, b = xy[i], xy[j]
    d = b - a
    t = ((xy[i + 1:j] - a) @ d) / (d @ d)
    foot = a + np.clip(t, 0.0, 1.0)[:, None] * d
    if np.any(np.hypot(*(foot - xy[i + 1:j]).T) > max_dev):
        return False
    # Chord -> plan: if the samples progress monotonically along the chord, every chord point lies
    # between the feet of two consecutive samples, and the planned segment joining them crosses its
    # normal no farther away than the farther sample: the bound above holds both ways.
    if np.all(np.diff(np.concatenate(([0.0], t, [1.0]))) >= 0.0):
        return True
    # Otherwise sample the chord: distance is 1-Lipschitz along it, so points `step` apart bound it.
    step = max(max_dev / 10, 0.05)
    n = int(math.ceil(chord.length / step)) + 1
    points = shapely.points(a + np.linspace(0.0, 1.0, n)[:, None] * d)
    worst = float(np.max(shapely.distance(LineString(xy[i:j + 1]), points)))
    return worst + step / 2 <= max_dev
