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


def _sample(x: float, y: float, h: float, word: str, lengths: tuple[float, ...], radius: float,
            step: float) -> tuple[np.ndarray, float]:
    """Points every <= step metres along the path (the start pose not included) and the end heading."""
    pts = []
    for kind, seg in zip(word, lengths, strict=True):
        length = seg * radius
        n = max(1, math.ceil(length / step)) if length > 1e-9 else 0
        for k in range(1, n + 1):
            s = length * k / n
            if kind == "S":
                pts.append((x + s * math.cos(h), y + s * math.sin(h)))
            else:
                sign = 1.0 if kind == "L" else -1.0
                dh = sign * s / radius
                pts.append((x + sign * radius * (math.sin(h + dh) - math.sin(h)),
                            y - sign * radius * (math.cos(h + dh) - math.cos(h))))
        if kind == "S":
            x, y = x + length * math.cos(h), y + length * math.sin(h)
        else:
            sign = 1.0 if kind == "L" else -1.0
            dh = sign * length / radius
            x, y = (x + sign * radius * (math.sin(h + dh) - math.sin(h)),
                    y - sign * radius * (math.cos(h + dh) - math.cos(h)))
            h += dh
    return np.asarray(pts, dtype=float).reshape(-1, 2), h


def paths(p0: tuple[float, float], h0: float, p1: tuple[float, float], h1: float, radius: float,
          step: float = 5.0) -> list[tuple[float, str, np.ndarray]]:
    """Every Dubins path from pose (p0, h0) to (p1, h1) with turns of `radius`, shortest first, as
    (length m, word, points after p0 up to and including p1)."""
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    d = math.hypot(dx, dy) / radius
    th = math.atan2(dy, dx) if d > 0 else 0.0
    out = []
    for word, t, p, q in _words(d, _mod(h0 - th), _mod(h1 - th)):
        xy, h_end = _sample(p0[0], p0[1], h0, word, (t, p, q), radius, step)
        if not len(xy):
            continue
        miss = math.hypot(xy[-1, 0] - p1[0], xy[-1, 1] - p1[1])
        turn_miss = abs((h_end - h1 + math.pi) % TWO_PI - math.pi)
        if miss <= 1e-3 * radius + 1e-6 and turn_miss <= 1e-4:
            xy[-1] = p1
            out.append(((t + p + q) * radius, word, xy))
    out.sort(key=lambda c: c[0])
    return out
