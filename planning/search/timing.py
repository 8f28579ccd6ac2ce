"""Turn a geometric search path into timed samples a fixed-wing UAV can fly.

The limits are the thesis's point-mass ones (ch. 3): speed <= v_max and a force <= f_max on a mass
m, shared between turning (0.8 f_max) and changing speed (0.6 f_max). A turn of radius R can be
flown at v = sqrt(0.8 a R) at most, a = f_max/m (the corrected 7.67-7.69; the printed 7.69 is not
dimensionally consistent), so corners are rounded with the largest arc that fits between the
neighbouring legs and flown at the speed that arc allows. Speeds then rise and fall with at most
0.6 a along the track, from rest at take-off to rest at landing (the v_min = 0 phases of 6.21-6.23).

Once airborne a fixed-wing cannot fly slower than v_min, so it cannot turn tighter than
r_min = v_min^2 / (0.8 a). Wherever a track bends more sharply than that (a reversal between
close lanes, a sharp pattern corner, a join between pieces), `airborne` replaces the stretch by
the shortest Dubins path of radius >= r_min between the poses either side (a fly-by arc, or a loop
or bulb turn for a reversal), kept clear of `avoid`; what cannot be replaced stays as it was and
the plan's below-v_min note says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry

from planning.plan import Sample
from planning.search import dubins

# The force budget f_max is shared: turning may use 0.8 of it and speeding up or slowing down
# 0.6, so that both at once stay within f_max (0.8^2 + 0.6^2 = 1), as the MILP's force polygon.
LATERAL_SHARE = 0.8
ALONG_SHARE = 0.6
SAMPLE_REPAIRS = 8  # rounds of slowing down where a sampled step needs more than f_max
# Replacement turns use this much more than the v_min radius, so that the speed they allow keeps
# a margin above v_min for the sampled steps (which the force repair slows by 0.8 at a time).
TURN_MARGIN = 1.25
# How far before and after a too-sharp stretch a replacement may start and end, in r_min: 0 gives
# loops at the corner itself, about 1 the fly-by arc of a right-angle corner.
WINDOW_STEPS = (0.0, 0.5, 1.0, 1.5, 2.5, 4.0)
FALLBACK_KEEP = 1.0  # in replacement radii, see airborne


@dataclass(frozen=True, kw_only=True)
class Limits:
    v_max: float  # m/s
    v_min: float  # m/s, airborne minimum (stall margin)
    accel: float  # m/s^2, f_max / m

    @property
    def lateral(self) -> float:
        return LATERAL_SHARE * self.accel

    @property
    def along(self) -> float:
        return ALONG_SHARE * self.accel

    def turn_radius(self, v: float | None = None) -> float:
        """Tightest turn at speed v (default v_max): R = m v^2 / (share of f_max)."""
        v = self.v_max if v is None else v
        return v * v / self.lateral

    def speed_for_radius(self, radius: float) -> float:
        return min(self.v_max, math.sqrt(self.lateral * max(radius, 0.0)))


@dataclass(frozen=True)
class Track:
    """A dense polyline with a speed ceiling at every point."""

    xy: np.ndarray  # (n, 2)
    v_limit: np.ndarray  # (n,)

    def __add__(self, other: Track) -> Track:
        if len(self.xy) and len(other.xy) and np.allclose(self.xy[-1], other.xy[0]):
            return Track(
                np.vstack([self.xy, other.xy[1:]]),
                np.concatenate([self.v_limit[:-1], np.minimum(self.v_limit[-1:], other.v_limit[:1]),
                                other.v_limit[1:]]),
            )
        return Track(np.vstack([self.xy, other.xy]), np.concatenate([self.v_limit, other.v_limit]))

    @property
    def length(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.xy, axis=0).T))) if len(self.xy) > 1 else 0.0


def densify(points: Sequence[tuple[float, float]], step: float) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.asarray(out)


def line(a: tuple[float, float], b: tuple[float, float], limits: Limits, step: float = 5.0) -> Track:
    xy = densify([a, b], step)
    return Track(xy, np.full(len(xy), limits.v_max))


# A corner the polyline goes straight through (collinear waypoints along a lane): no arc, and no
# reason to slow down, unlike a reversal.
_STRAIGHT = object()


def rounded_polyline(points: Sequence[tuple[float, float]], limits: Limits, step: float = 5.0,
                     max_radius: float | None = None) -> Track:
    """Legs joined by arcs of the largest radius (up to the v_max turn radius, or max_radius) that
    fits."""
    pts = [np.asarray(p, dtype=float) for i, p in enumerate(points)
           if i == 0 or math.dist(p, points[i - 1]) > 1e-6]
    if len(pts) < 2:
        xy = np.asarray(pts[:1] or [(0.0, 0.0)], dtype=float)
        return Track(xy, np.full(len(xy), limits.v_max))
    r_want = limits.turn_radius() if max_radius is None else min(max_radius, limits.turn_radius())
    # Tangent points of each corner's arc, trimmed so neighbouring arcs never overlap.
    corners = []
    for i in range(1, len(pts) - 1):
        d_in, d_out = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
        l_in, l_out = float(np.hypot(*d_in)), float(np.hypot(*d_out))
        u_in, u_out = d_in / l_in, d_out / l_out
        turn = math.atan2(u_in[0] * u_out[1] - u_in[1] * u_out[0], float(u_in @ u_out))
        if abs(turn) < 1e-6:
            corners.append(_STRAIGHT)
            continue
        room_in = l_in / 2.0 if i > 1 else l_in
        room_out = l_out / 2.0 if i < len(pts) - 2 else l_out
        if abs(turn) > math.pi - 1e-3:  # a reversal: no arc fits between straight legs
            corners.append(None)
            continue
        tan_len = min(r_want * math.tan(abs(turn) / 2.0), room_in, room_out)
        radius = tan_len / math.tan(abs(turn) / 2.0)
        corners.append((tan_len, radius, turn, u_in, u_out))
    xy_parts: list[np.ndarray] = []
    v_parts: list[np.ndarray] = []
    cursor = pts[0]
    for i in range(1, len(pts)):
        c = corners[i - 1] if i < len(pts) - 1 else None
        end = pts[i] if c is None or c is _STRAIGHT else pts[i] - c[3] * c[0]
        seg = densify([tuple(cursor), tuple(end)], step)
        xy_parts.append(seg)
        v_parts.append(np.full(len(seg), limits.v_max))
        if c is None or c is _STRAIGHT:
            if c is None and i < len(pts) - 1:  # a sharp reversal: stop-and-turn, speed floored to v_min
                v_parts[-1][-1] = limits.v_min
            cursor = end
            continue
        tan_len, radius, turn, u_in, u_out = c
        normal = np.array([-u_in[1], u_in[0]]) * math.copysign(1.0, turn)
        centre = end + normal * radius
        a0 = math.atan2(*(end - centre)[::-1])
        n = max(2, math.ceil(abs(turn) * radius / step))
        angles = a0 + np.linspace(0.0, turn, n + 1)
        arc = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
        xy_parts.append(arc)
        v_parts.append(np.full(len(arc), limits.speed_for_radius(radius)))
        cursor = arc[-1]
    xy = np.vstack(xy_parts)
    v = np.concatenate(v_parts)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    return Track(xy[keep], v[keep])


def timed(track: Track, limits: Limits, dt: float, *, v_start: float = 0.0, v_end: float = 0.0,
          t0: float = 0.0, mass: float = 1.0, avoid: BaseGeometry | None = None,
          keep_within: float = 0.0, straight_until_m: float = 0.0) -> list[Sample]:
    """Fastest speed profile within the track's ceilings and a, sampled every dt seconds (forces
    for a point of `mass` kg). Turns too sharp for v_min are first replaced (`airborne`, with
    `avoid`, `keep_within` and `straight_until_m`)."""
    # Repeated points (where pieces join) have no heading of their own; one point left means
    # nowhere to go (e.g. a UAV with no share, already on its base).
    xy, v = _dedup(airborne(track, limits, dt, avoid=avoid, keep_within=keep_within,
                            straight_until_m=straight_until_m))
    if len(xy) < 2:
        return [Sample(t=t0, x=float(xy[0, 0]), y=float(xy[0, 1]), vx=0.0, vy=0.0)]
    ds = np.hypot(*np.diff(xy, axis=0).T)
    cap = ceilings(xy, v, limits, dt)
    cap[0] = min(cap[0], v_start)
    cap[-1] = min(cap[-1], v_end)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    for _ in range(SAMPLE_REPAIRS):
        tq, sq, vx, vy = _profile(xy, ds, s, cap, limits, dt, t0)
        dtq = np.maximum(np.diff(tq), 1e-9)
        # Sampled every dt, a tight curve or a bend just after a kink turns the velocity by more
        # than the force allows from one sample to the next even when the track's own ceilings
        # hold: slow down around each such step and fly it again.
        hard = np.flatnonzero(np.hypot(np.diff(vx), np.diff(vy)) / dtq > limits.accel * (1 + 1e-6))
        if not len(hard):
            break
        for k in hard:
            # The track points around the step, at least the ones either side (near rest a step
            # covers less than the track's spacing).
            lo = max(int(np.searchsorted(s, sq[max(k - 1, 0)])) - 1, 0)
            hi = int(np.searchsorted(s, sq[min(k + 2, len(sq) - 1)], side="right")) + 1
            # Airborne, never below v_min (a fixed-wing cannot fly it): a replacement turn's
            # speed is only 12 % above it, and one round of 0.8 took it to 4.5 m/s of 5. Near
            # take-off and landing, already below it, the speed may fall as far as needed.
            floor = np.where(cap[lo:hi] >= limits.v_min, limits.v_min, 0.0)
            cap[lo:hi] = np.maximum(cap[lo:hi] * 0.8, floor)
    # The force that takes each sample's velocity to the next one's (zero-order hold, as the MILP's).
    fx = np.append(mass * np.diff(vx) / dtq, 0.0)
    fy = np.append(mass * np.diff(vy) / dtq, 0.0)
    x = np.interp(sq, s, xy[:, 0])
    y = np.interp(sq, s, xy[:, 1])
    return [
        Sample(t=float(ti), x=float(xi), y=float(yi), vx=float(a), vy=float(b), fx=float(c), fy=float(d))
        for ti, xi, yi, a, b, c, d in zip(tq, x, y, vx, vy, fx, fy, strict=True)
    ]


def _dedup(track: Track) -> tuple[np.ndarray, np.ndarray]:
    xy, v = track.xy, track.v_limit.astype(float)
    if len(xy) < 2:
        return xy, v
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    return xy[keep], v[keep]


def ceilings(xy: np.ndarray, v_limit: np.ndarray, limits: Limits, dt: float) -> np.ndarray:
    """The speed each point allows: its own ceiling and how sharply the polyline bends there."""
    cap = v_limit.astype(float).copy()
    if len(xy) > 2:
        ds = np.hypot(*np.diff(xy, axis=0).T)
        cap[1:-1] = np.minimum(cap[1:-1], _bend_speeds(xy, ds, limits.lateral, dt))
    return cap


def airborne(track: Track, limits: Limits, dt: float, *, avoid: BaseGeometry | None = None,
             keep_within: float = 0.0, straight_until_m: float = 0.0) -> Track:
    """The track with every interior stretch that needs less than v_min replaced by a Dubins path
    of radius TURN_MARGIN * r_min between the poses either side (see the module docstring).

    Of the windows WINDOW_STEPS around the stretch and the Dubins words, the one adding the least
    length whose path stays out of `avoid` is taken. A window wider than the stretch itself also
    replaces flyable track; it is only taken if every point it drops lies within `keep_within`
    (+1 m) of the new path, so that a camera sweeping the track still sees what they saw: with 0
    a reversal gets its loop beyond the lane end instead of a loop that cuts the lane short, and a
    search pattern may allow a fraction of its camera range. Where no such path is clear of `avoid`,
    one dropping points up to FALLBACK_KEEP turn radii away is taken. Stretches touching the track's ends
    are left alone (take-off and landing, v_min = 0), so are those no clear replacement exists for.
    No replacement starts within the first `straight_until_m` of track: a take-off's climb-out,
    which the plane flies straight to its end before its first turn (planning/launch.py)."""
    if limits.v_min <= 0:
        return track
    xy, v = _dedup(track)
    if len(xy) < 4:
        return track
    radius = TURN_MARGIN * limits.turn_radius(limits.v_min)
    v_turn = limits.speed_for_radius(radius)
    slow_below = limits.v_min - 1e-7  # what the plan's below-v_min measure counts (1e-6) and a margin
    for _ in range(3):  # a replacement's joins are smooth, so a second pass rarely finds more
        cap = ceilings(xy, v, limits, dt)
        runs = _runs_below(cap, slow_below)
        if not runs:
            break
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        changed = False
        upper = len(xy) - 2  # from the last stretch back, so earlier indices stay valid
        straight = int(np.searchsorted(s, straight_until_m - 1e-6))  # 0 without a climb-out
        for k in range(len(runs) - 1, -1, -1):
            lo, hi = runs[k]
            if hi < straight:
                continue
            lower = runs[k - 1][1] + 1 if k else max(1, straight)
            # A turn at the climb-out's end starts there, on the climb-out's heading.
            i0 = max(lo - 1, straight) if straight else lo - 1
            best = _replacement(xy, s, i0, hi + 1, lower, upper, radius, avoid, keep_within + 1.0)
            if best is None and keep_within < FALLBACK_KEEP * radius:
                # Nothing clear without dropping more: a turn that cuts up to FALLBACK_KEEP radii off
                # the track (the coverage certificate shows what that costs) beats one below v_min.
                best = _replacement(xy, s, i0, hi + 1, lower, upper, radius, avoid,
                                    FALLBACK_KEEP * radius)
            if best is None:
                upper = lo - 1
                continue
            i, j, pts, on_arc = best
            xy = np.vstack([xy[:i + 1], pts[:-1], xy[j:]])
            # Straight pieces at full speed: the bend ceilings slow down into the turns.
            v_new = np.where(on_arc[:-1], v_turn, limits.v_max)
            v = np.concatenate([v[:i + 1], v_new, v[j:]])
            upper, changed = i, True
        if not changed:
            break
    return Track(xy, v)


def _runs_below(cap: np.ndarray, floor: float) -> list[tuple[int, int]]:
    """[lo, hi] of each run of interior points whose ceiling is below `floor`, runs less than three
    points apart joined (the poses between them would be too close to turn from)."""
    bad = np.flatnonzero(cap[1:-1] < floor) + 1
    runs: list[tuple[int, int]] = []
    for k in bad:
        if runs and k - runs[-1][1] <= 3:
            runs[-1] = (runs[-1][0], int(k))
        else:
            runs.append((int(k), int(k)))
    return runs


def _replacement(xy: np.ndarray, s: np.ndarray, i0: int, j0: int, lower: int, upper: int, radius: float,
                 avoid: BaseGeometry | None,
                 keep_within: float) -> tuple[int, int, np.ndarray, np.ndarray] | None:
    """(i, j, points after xy[i] up to xy[j], which of them lie on its turns) of the cheapest clear
    Dubins path replacing xy[i:j], lower <= i and j <= upper (s: arc length at each point)."""
    if i0 < max(lower, 1) or j0 > upper:
        return None
    step = max(1.0, min(5.0, radius / 8.0))
    best: tuple[float, int, int, np.ndarray, np.ndarray] | None = None
    tried: set[tuple[int, int]] = set()
    for ext in WINDOW_STEPS:
        i = max(lower, 1, int(np.searchsorted(s, s[i0] - ext * radius / TURN_MARGIN, side="right")) - 1)
        i = min(i, i0)
        j = min(upper, max(j0, int(np.searchsorted(s, s[j0] + ext * radius / TURN_MARGIN))))
        if (i, j) in tried:
            continue
        tried.add((i, j))
        h0 = math.atan2(xy[i, 1] - xy[i - 1, 1], xy[i, 0] - xy[i - 1, 0])
        h1 = math.atan2(xy[j + 1, 1] - xy[j, 1], xy[j + 1, 0] - xy[j, 0])
        for way in dubins.paths(tuple(xy[i]), h0, tuple(xy[j]), h1, radius):
            cost = way.length - (s[j] - s[i])
            if best is not None and cost >= best[0]:
                break  # shortest first: the rest of this window's words cost more
            pts, on_arc = way.sampled(step)
            pts[-1] = xy[j]
            path = shapely.linestrings(np.vstack([xy[i:i + 1], pts]))
            if avoid is not None and shapely.intersects(path, avoid):
                continue
            widened = i < i0 or j > j0
            if widened:
                dropped = shapely.points(np.vstack([xy[i:i0 + 1], xy[j0:j + 1]]))
                if float(shapely.distance(dropped, path).max()) > keep_within:
                    continue
            best = (cost, i, j, pts, on_arc)
            break
    return None if best is None else best[1:]


def _profile(xy: np.ndarray, ds: np.ndarray, s: np.ndarray, cap: np.ndarray, limits: Limits, dt: float,
             t0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample times, arc lengths and velocities of the fastest profile under `cap` and a."""
    v = cap.copy()
    a2 = 2.0 * limits.along
    for i in range(1, len(v)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + a2 * ds[i - 1]))
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + a2 * ds[i]))
    seg_t = 2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-9)
    t = t0 + np.concatenate([[0.0], np.cumsum(seg_t)])
    tq = np.arange(t0, t[-1], dt)
    tq = np.append(tq, t[-1]) if t[-1] - tq[-1] > 1e-9 else tq
    # Within a segment the acceleration is constant, so s(t) is quadratic; linear in t is enough
    # at the few-metre track spacing used here.
    sq = np.interp(tq, t, s)
    vq = np.interp(sq, s, v)
    heading = np.unwrap(np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0])))
    hq = np.interp(sq, s[:-1] + ds / 2.0, heading)
    return tq, sq, vq * np.cos(hq), vq * np.sin(hq)


def _bend_speeds(xy: np.ndarray, ds: np.ndarray, lateral: float, dt: float) -> np.ndarray:
    """Speed ceilings at the interior points of a polyline from how sharply it bends there, whatever
    drew it: the turn angle alpha over the neighbouring half-legs is a curvature, v <= sqrt(a/kappa);
    and a sample taken just before a kink and one just after differ by 2 v sin(alpha/2) in velocity,
    so v <= a dt / (2 sin(alpha/2)). On a drawn arc both equal or exceed the arc's own speed; they
    bite at kinks (a reversal, a join between pieces), which without them asked for up to 18 f_max."""
    if len(xy) < 3:
        return np.zeros(0)
    heading = np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0]))
    alpha = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)
    half = (ds[:-1] + ds[1:]) / 2.0
    with np.errstate(divide="ignore"):
        by_curvature = np.sqrt(lateral * half / alpha)
        by_sample = lateral * dt / (2.0 * np.sin(alpha / 2.0))
    return np.where(alpha > 1e-9, np.minimum(by_curvature, by_sample), np.inf)


def flyover_polyline(points: Sequence[tuple[float, float]], limits: Limits, step: float = 5.0,
                     avoid: BaseGeometry | None = None) -> Track:
    """Through every point: fly to it, then turn until heading for the next one, then straight.

    Unlike `rounded_polyline` (which cuts corners), each interior point is passed exactly, as a
    waypoint visit needs. The turn radius is the v_max one, tightened (and the speed lowered) only
    where the next point would otherwise lie inside the turning circle (R <= d / (2 sin theta)),
    or where the turn would swing into `avoid` (known obstacles): then it is halved, slowing down,
    until the turn and the leg after it are clear or the radius is the one v_min allows."""
    pts = [np.asarray(p, dtype=float) for i, p in enumerate(points)
           if i == 0 or math.dist(p, points[i - 1]) > 1e-6]
    if len(pts) < 2:
        xy = np.asarray(pts[:1] or [(0.0, 0.0)], dtype=float)
        return Track(xy, np.full(len(xy), limits.v_max))
    xy_parts = [pts[0][None, :]]
    v_parts = [np.array([limits.v_max])]
    here = pts[0]
    heading = (pts[1] - pts[0]) / float(np.hypot(*(pts[1] - pts[0])))
    for i in range(1, len(pts)):
        target = pts[i]
        to = target - here
        d = float(np.hypot(*to))
        if d < 1e-9:
            continue
        cross = heading[0] * to[1] - heading[1] * to[0]
        theta = math.atan2(cross, float(heading @ to))
        if abs(theta) > 1e-4:
            sign = math.copysign(1.0, theta)
            radius = limits.turn_radius()
            if abs(math.sin(theta)) > 1e-9 and abs(theta) <= math.pi / 2:
                radius = min(radius, 0.9 * d / (2 * abs(math.sin(theta))))
            elif abs(theta) > math.pi / 2:
                radius = min(radius, 0.45 * d)  # behind: a tight turn back, slowly
            arc = _turn_arc(here, heading, target, sign, radius, step)
            # 1 % over the v_min radius: the sampled arc's chords bend it a hair tighter than drawn.
            tightest = radius / 16.0
            if limits.v_min > 0:
                tightest = min(radius, 1.01 * limits.turn_radius(limits.v_min))
            while avoid is not None and radius > tightest and \
                    LineString([here, *arc, target]).intersects(avoid):
                radius = max(radius / 2.0, tightest)
                arc = _turn_arc(here, heading, target, sign, radius, step)
            xy_parts.append(np.asarray(arc))
            v_parts.append(np.full(len(arc), limits.speed_for_radius(radius)))
            here = arc[-1]
        seg = densify([tuple(here), tuple(target)], step)[1:]
        xy_parts.append(seg)
        v_parts.append(np.full(len(seg), limits.v_max))
        heading = (target - here) / max(float(np.hypot(*(target - here))), 1e-9)
        here = target
    xy, v = np.vstack(xy_parts), np.concatenate(v_parts)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    return Track(xy[keep], v[keep])


def _turn_arc(here: np.ndarray, heading: np.ndarray, target: np.ndarray, sign: float, radius: float,
              step: float) -> list[np.ndarray]:
    """Points of the turn of `radius` (sign +1 right, -1 left) from `here` on `heading` until the
    heading points at (or just past) `target`."""
    normal = np.array([-heading[1], heading[0]]) * sign
    centre = here + normal * radius
    a0 = math.atan2(*(here - centre)[::-1])
    dalpha = min(step / radius, 0.1)
    arc = []
    for k in range(1, int(2 * math.pi / dalpha) + 2):
        ang = a0 + sign * k * dalpha
        p = centre + radius * np.array([math.cos(ang), math.sin(ang)])
        h = np.array([-math.sin(ang), math.cos(ang)]) * sign
        arc.append(p)
        rest = target - p
        if h[0] * rest[1] - h[1] * rest[0] <= 0 if sign > 0 else h[0] * rest[1] - h[1] * rest[0] >= 0:
            break  # now heading at (or just past) the target
    return arc
