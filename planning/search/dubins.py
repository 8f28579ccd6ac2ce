"""Shortest paths of bounded curvature between two poses (Dubins 1957), for turns a fixed-wing can
fly at its minimum airspeed.

A path is three pieces, each a left arc (L), a straight (S) or a right arc (R) of one radius:
LSL, RSR, LSR, RSL, RLR, LRL (Shkel and Lumelsky 2001 give the lengths in closed form). Headings
are math angles (atan2(dy, dx)); L turns them up. Every candidate is sampled and its end pose
checked, so a word whose formula has no solution (or a slip in one) is simply not offered.
The PyPI `dubins` package (2018, C extension, no wheels for current Pythons) would do the same
in 60 fewer lines but cannot be installed here.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
EPS = 1e-9  # a squared length this far below zero is a tangent case lost to rounding


def _mod(x: float) -> float:
    m = x % TWO_PI
    return 0.0 if m > TWO_PI - 1e-9 else m


def _words(d: float, a: float, b: float) -> Iterator[tuple[str, float, float, float]]:
    """(word, t, p, q) in units of the radius for a start heading a and end heading b, measured
    from the line joining the poses, d apart (also in radii)."""
    sa, sb, ca, cb, cab = math.sin(a), math.sin(b), math.cos(a), math.cos(b), math.cos(a - b)
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= -EPS:
        th = math.atan2(cb - ca, d + sa - sb)
        yield "LSL", _mod(-a + th), math.sqrt(max(p2, 0.0)), _mod(b - th)
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= -EPS:
        th = math.atan2(ca - cb, d - sa + sb)
        yield "RSR", _mod(a - th), math.sqrt(max(p2, 0.0)), _mod(-b + th)
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= -EPS:
        p = math.sqrt(max(p2, 0.0))
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        yield "LSR", _mod(-a + th), p, _mod(-_mod(b) + th)
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= -EPS:
        p = math.sqrt(max(p2, 0.0))
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        yield "RSL", _mod(a - th), p, _mod(b - th)
    c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        yield "RLR", t, p, _mod(a - b - t + p)
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(c) <= 1:
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2)
        yield "LRL", t, p, _mod(_mod(b) - a - t + p)


def _advance(x: float, y: float, h: float, kind: str, length: np.ndarray | float, radius: float):
    """Pose after `length` metres of one piece (L, S or R) from (x, y, h); vectorised in length."""
    if kind == "S":
        return x + length * np.cos(h), y + length * np.sin(h), h + 0.0 * length
    sign = 1.0 if kind == "L" else -1.0
    dh = sign * np.asarray(length) / radius
    return (x + sign * radius * (np.sin(h + dh) - math.sin(h)),
            y - sign * radius * (np.cos(h + dh) - math.cos(h)), h + dh)


@dataclass(frozen=True)
class Path:
    length: float  # m
    word: str
    pieces: tuple[float, float, float]  # lengths of the three pieces, in radii
    start: tuple[float, float, float]  # x, y, heading
    radius: float

    def points(self, step: float = 5.0) -> np.ndarray:
        """Points every <= step metres after the start, the last one the end point."""
        return self.sampled(step)[0]

    def sampled(self, step: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
        """The points of `points` and, for each, whether it lies on a turn (or ends one)."""
        x, y, h = self.start
        out, on_arc = [], []
        for kind, seg in zip(self.word, self.pieces, strict=True):
            length = seg * self.radius
            if length <= 1e-9:
                continue
            n = max(1, math.ceil(length / step))
            px, py, _ = _advance(x, y, h, kind, length * np.arange(1, n + 1) / n, self.radius)
            out.append(np.column_stack([px, py]))
            on_arc.append(np.full(n, kind != "S"))
            x, y, h = (float(v) for v in _advance(x, y, h, kind, length, self.radius))
        if not out:
            return np.zeros((0, 2)), np.zeros(0, dtype=bool)
        return np.vstack(out), np.concatenate(on_arc)


def paths(p0: tuple[float, float], h0: float, p1: tuple[float, float], h1: float,
          radius: float) -> list[Path]:
    """Every Dubins path from pose (p0, h0) to (p1, h1) with turns of `radius`, shortest first
    (each word's end pose checked)."""
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    d = math.hypot(dx, dy) / radius
    th = math.atan2(dy, dx) if d > 0 else 0.0
    out = []
    for word, t, p, q in _words(d, _mod(h0 - th), _mod(h1 - th)):
        if t + p + q <= 1e-12:
            continue
        x, y, h = p0[0], p0[1], h0
        for kind, seg in zip(word, (t, p, q), strict=True):
            x, y, h = (float(v) for v in _advance(x, y, h, kind, seg * radius, radius))
        miss = math.hypot(x - p1[0], y - p1[1])
        turn_miss = abs((h - h1 + math.pi) % TWO_PI - math.pi)
        if miss <= 1e-3 * radius + 1e-6 and turn_miss <= 1e-4:
            out.append(Path((t + p + q) * radius, word, (t, p, q), (p0[0], p0[1], h0), radius))
    out.sort(key=lambda c: c.length)
    return out
