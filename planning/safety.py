"""Continuous-time safety check of a plan: every straight segment between samples, every UAV pair.

The MILP only constrains the samples, so a plan can be feasible and still cut an obstacle's corner
between two of them (thesis 3.6). This check looks at what the vehicle is told to fly -- the
straight line from sample k to sample k+1, which is also what the mission items become -- against
the true obstacles, and at the closest approach of every two UAVs in between their samples. It
trusts nothing the planner says about itself.

Obstacles: a segment that reaches into the interior of a true obstacle deeper than `tolerance`
is a violation; running along an edge or touching a corner is not. Separation: positions are
interpolated linearly in time between samples, so the closest approach of two UAVs over each
common time interval is a quadratic in time, minimised exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point as ShapelyPoint
from shapely.strtree import STRtree

from planning.geometry import Point, as_polygon
from planning.plan import Plan, UavPath

# Solver feasibility tolerances put samples up to ~1e-7 m past a row they should sit on; a
# millimetre is still far below anything that matters to a vehicle.
DEFAULT_TOLERANCE = 1e-3


@dataclass(frozen=True, kw_only=True)
class Violation:
    kind: str  # "obstacle" | "separation"
    uav: str
    k: int  # the segment from sample k to k+1 (sample k itself for a one-sample path)
    t: float  # time of the deepest point / of the closest approach, s
    point: Point  # where: deepest point inside the obstacle / this UAV at closest approach
    obstacle: int | None = None  # index into the obstacles passed in
    depth: float = 0.0  # obstacle: how far inside the obstacle the segment reaches, m
    other: str | None = None  # separation: the other UAV ...
    other_k: int | None = None  # ... and its segment
    distance: float = 0.0  # separation: closest approach, m

    def describe(self) -> str:
        if self.kind == "obstacle":
            return (
                f"{self.uav} segment {self.k}-{self.k + 1} enters obstacle {self.obstacle} by "
                f"{self.depth:.2f} m at t={self.t:.1f} s ({self.point[0]:.1f}, {self.point[1]:.1f})"
            )
        return (
            f"{self.uav} segment {self.k}-{self.k + 1} and {self.other} segment {self.other_k}-"
            f"{(self.other_k or 0) + 1} come within {self.distance:.2f} m at t={self.t:.1f} s"
        )


@dataclass(frozen=True, kw_only=True)
class SafetyReport:
    safe: bool
    violations: tuple[Violation, ...]
    segments_checked: int
    pairs_checked: int

    def summary(self) -> str:
        if self.safe:
            return (
                f"safe: {self.segments_checked} segments clear of obstacles, "
                f"{self.pairs_checked} UAV pairs separated"
            )
        lines = [f"UNSAFE: {len(self.violations)} violation(s)"]
        lines += ["  " + v.describe() for v in self.violations[:20]]
        if len(self.violations) > 20:
            lines.append(f"  ... and {len(self.violations) - 20} more")
        return "\n".join(lines)


def check_plan(
    plan: Plan,
    obstacles: Sequence[Sequence[Point]],
    *,
    separation: float | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> SafetyReport:
    """Check every UAV path of `plan` against the true `obstacles` and, if `separation` is given,
    every pair of UAVs against each other. Pure; raises ValueError on malformed input."""
    polys = [as_polygon(o, name=f"obstacle {i}") for i, o in enumerate(obstacles)]
    tracks = [_track(u) for u in plan.uavs]
    violations: list[Violation] = []
    segments = 0
    for u, (t, xy) in zip(plan.uavs, tracks, strict=True):
        segments += max(len(t) - 1, 0)
        violations += _obstacle_violations(u.name, t, xy, polys, tolerance)
    pairs = 0
    if separation is not None:
        if separation < 0:
            raise ValueError(f"separation must be >= 0, got {separation}")
        for a in range(len(tracks)):
            for b in range(a + 1, len(tracks)):
                pairs += 1
                violations += _separation_violations(
                    plan.uavs[a].name, tracks[a], plan.uavs[b].name, tracks[b], separation, tolerance
                )
    return SafetyReport(
        safe=not violations, violations=tuple(violations), segments_checked=segments, pairs_checked=pairs
    )


def _track(u: UavPath) -> tuple[np.ndarray, np.ndarray]:
    if not u.samples:
        raise ValueError(f"uav {u.name!r} has no samples")
    t = np.array([s.t for s in u.samples], dtype=float)
    xy = np.array([(s.x, s.y) for s in u.samples], dtype=float)
    if not (np.isfinite(t).all() and np.isfinite(xy).all()):
        raise ValueError(f"uav {u.name!r} has a sample with a non-finite time or position")
    if len(t) > 1 and not (np.diff(t) > 0).all():
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"uav {u.name!r}: sample times must increase (sample {k + 1}, t={t[k + 1]})")
    return t, xy


def _segment_geoms(xy: np.ndarray) -> np.ndarray:
    """One geometry per segment k..k+1: a line, or a point where the UAV did not move."""
    if len(xy) == 1:
        return shapely.points(xy)
    a, b = xy[:-1], xy[1:]
    geoms = shapely.linestrings(np.stack([a, b], axis=1))
    still = np.all(a == b, axis=1)
    if still.any():
        geoms[still] = shapely.points(a[still])
    return geoms


def _obstacle_violations(
    name: str, t: np.ndarray, xy: np.ndarray, polys: list, tolerance: float
) -> list[Violation]:
    if not polys:
        return []
    geoms = _segment_geoms(xy)
    tree = STRtree(polys)
    seg_idx, poly_idx = tree.query(geoms, predicate="intersects")
    if len(seg_idx) == 0:
        return []
    # intersects and not touches <=> the interiors meet
    enters = ~shapely.touches(geoms[seg_idx], np.asarray(polys, dtype=object)[poly_idx])
    out = []
    for k, j in zip(seg_idx[enters], poly_idx[enters], strict=True):
        a = xy[k]
        b = xy[k + 1] if k + 1 < len(xy) else xy[k]
        depth, frac = _deepest(a, b, polys[j])
        if depth <= tolerance:
            continue
        tk = t[k] + frac * ((t[k + 1] - t[k]) if k + 1 < len(t) else 0.0)
        p = a + frac * (b - a)
        out.append(
            Violation(
                kind="obstacle", uav=name, k=int(k), t=float(tk), point=(float(p[0]), float(p[1])),
                obstacle=int(j), depth=float(depth),
            )
        )
    return out


def _deepest(a: np.ndarray, b: np.ndarray, poly) -> tuple[float, float]:
    """Largest distance to the obstacle boundary of a point of segment a-b inside it, and where
    (fraction along a-b). Each piece of the segment inside the obstacle is sampled densely, then
    again around the best sample, four times over. The distance is 1-Lipschitz along the segment,
    so the result is a lower bound on the true depth, short by at most 1/128 of the piece's length
    in general and by about 2e-5 of it where the depth has a single peak (always so in a convex
    obstacle)."""
    boundary = poly.boundary
    ab = b - a
    ll = float(ab @ ab)
    if ll == 0.0:
        return float(shapely.distance(ShapelyPoint(a), boundary)), 0.0
    inside = shapely.intersection(shapely.LineString([a, b]), poly)
    best = (0.0, 0.0)
    for piece in shapely.get_parts(inside):
        if piece.geom_type != "LineString" or piece.length == 0.0:
            continue  # a single shared point has no depth
        coords = np.asarray(piece.coords)
        lo, hi = sorted(float((c - a) @ ab) / ll for c in (coords[0], coords[-1]))
        for n in (65, 17, 17, 17):
            f = np.linspace(lo, hi, n)
            d = shapely.distance(shapely.points(a[None, :] + f[:, None] * ab[None, :]), boundary)
            i = int(np.argmax(d))
            if d[i] > best[0]:
                best = (float(d[i]), float(f[i]))
            lo, hi = f[max(i - 1, 0)], f[min(i + 1, n - 1)]
    return best


def _separation_violations(
    name_a: str,
    track_a: tuple[np.ndarray, np.ndarray],
    name_b: str,
    track_b: tuple[np.ndarray, np.ndarray],
    separation: float,
    tolerance: float,
) -> list[Violation]:
    ta, pa = track_a
    tb, pb = track_b
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if hi < lo:
        return []  # never in the air at the same time
    times = np.union1d(ta[(ta >= lo) & (ta <= hi)], tb[(tb >= lo) & (tb <= hi)])
    times = np.union1d(times, [lo, hi])

    def at(t_ref, p, tq):
        return np.column_stack([np.interp(tq, t_ref, p[:, 0]), np.interp(tq, t_ref, p[:, 1])])

    d = at(ta, pa, times) - at(tb, pb, times)
    if len(times) == 1:
        s = np.zeros(1)
        dist = np.hypot(d[:, 0], d[:, 1])
        t_star = times
    else:
        d0, e = d[:-1], d[1:] - d[:-1]
        ee = np.einsum("ij,ij->i", e, e)
        s = np.where(ee > 0, np.clip(-np.einsum("ij,ij->i", d0, e) / np.where(ee > 0, ee, 1.0), 0, 1), 0.0)
        closest = d0 + s[:, None] * e
        dist = np.hypot(closest[:, 0], closest[:, 1])
        t_star = times[:-1] + s * (times[1:] - times[:-1])
    bad = np.nonzero(dist < separation - tolerance)[0]
    by_segment: dict[int, Violation] = {}
    for i in bad:
        tt = float(t_star[i])
        ka = _segment_at(ta, tt)
        kb = _segment_at(tb, tt)
        p = at(ta, pa, np.array([tt]))[0]
        v = Violation(
            kind="separation", uav=name_a, k=ka, t=tt, point=(float(p[0]), float(p[1])),
            other=name_b, other_k=kb, distance=float(dist[i]),
        )
        if ka not in by_segment or v.distance < by_segment[ka].distance:
            by_segment[ka] = v
    return [by_segment[k] for k in sorted(by_segment)]


def _segment_at(t: np.ndarray, tq: float) -> int:
    if len(t) == 1:
        return 0
    return int(np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2))
