"""A polyline route turned into a sampled trajectory the vehicle model can fly: the MILP's warm start.

The route (e.g. from the visibility graph) has sharp corners; a fixed-wing that cannot stop and
whose force limit gives a turn radius of m v^2 / f_max (about 740 m at 20 m/s for the thesis
vehicle) cannot fly them. So the corners are rounded with arcs whose radius keeps the cut inside
each corner within `corner_tolerance`, the speed is lowered ahead of each arc to what the arc
allows (v = sqrt(a r)), and a discrete-time tracking controller flies the rounded route through
the exact zero-order-hold double-integrator model, one force per step.

What the result guarantees, by construction (and tested):
  * the samples obey the dynamics exactly (to float rounding):
      p[k+1] = p[k] + v[k] dt + f[k] dt^2 / (2 m),   v[k+1] = v[k] + f[k] dt / m;
  * |f[k]| <= f_max (Euclidean, so also inside any M-sided polygon circumscribing that circle);
  * v_lo <= |v[k]| <= v_max for every k >= `speed_ok_from`, where v_lo = v_min, or
    v_min / cos(pi/M) with `polygon_sides` = M so that the MILP's direction-binary minimum speed
    (some polygon direction d with v.d >= v_min) is met too. `speed_ok_from` is 0 unless the start
    velocity itself is outside those limits; from there the controller gets inside as fast as the
    force allows and stays.
What it does not guarantee, and reports instead: clearance from obstacles (the rounded route
cuts up to about `corner_tolerance` inside each corner of the given route -- so route around
obstacles grown by at least that much more than the planner's own margin), being within a
waypoint tolerance of each route corner listed in `hit_vertices` at some sample (`hit_errors`),
and reaching the end within `steps` (`arrival_index`). After the end of the route the vehicle
circles it at the lowest speed allowed (it cannot stop). A caller that needs any of these must
check them, as a MIP solver does when given the result as a start.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from planning.geometry import Point

_SHRINK = 1e-9  # keep strictly inside the limits despite float rounding
# Less than the search timer's 0.8/0.6 split (planning/search/timing.py), on purpose: a warm start
# is repaired into the MILP's discrete steps afterwards and needs force left for that.
_A_LAT = 0.7  # share of the acceleration budget planned for turning ...
_A_TAN = 0.5  # ... and for slowing down ahead of a turn; the rest is left for corrections
_A_MIN_SPEED_TURN = 0.9  # a turn that must be flown at the minimum speed uses more of it
_TIMING_STEPS = 12  # start adjusting speed this many steps before a corner that must be hit


@dataclass(frozen=True, eq=False)
class WarmStart:
    x: np.ndarray  # (steps + 1,)
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    fx: np.ndarray  # (steps,)
    fy: np.ndarray
    speed_ok_from: int  # first index from which v_lo <= |v| <= v_max holds for good
    arrival_index: int | None  # first sample within arrival_tolerance of the route's end
    hit_indices: tuple[int, ...]  # per given hit vertex (in the order given), then the end: the
    hit_errors: tuple[float, ...]  # sample that visits it, and its distance from it, m
    max_deviation: float  # largest distance from the given route of a sample up to the arrival, m
    corner_cuts: tuple[float, ...]  # per inner route corner: how far the rounded route passes inside it

    def __iter__(self) -> Iterator[np.ndarray]:
        """Unpacks as x, y, vx, vy, fx, fy."""
        return iter((self.x, self.y, self.vx, self.vy, self.fx, self.fy))


def warm_start_trajectory(
    path: Sequence[Point],
    *,
    start_velocity: Sequence[float],
    v_max: float,
    v_min: float,
    f_max: float,
    mass: float,
    dt: float,
    steps: int,
    cruise_speed: float | None = None,
    corner_tolerance: float = 5.0,
    hit_vertices: Sequence[int] = (),
    polygon_sides: int | None = None,
    arrival_tolerance: float | None = None,
    stop_at_end: bool = False,
    wind: Sequence[float] = (0.0, 0.0),
) -> WarmStart:
    """Fly `path` from path[0] with `start_velocity` for `steps` steps of `dt`; see the module doc
    for what is guaranteed. `hit_vertices` index into `path` as given (repeated points allowed);
    the route's end is always a hit vertex, reported last. `stop_at_end`: brake below the minimum
    speed once braking to a stop at the end takes all that is left, and stay there (a landing at a
    base; the speed guarantee then holds only up to that point). `wind` (north, east m/s): the
    speed limits hold for the airspeed v - wind; positions and velocities are over the ground."""
    for name, val in (("v_max", v_max), ("f_max", f_max), ("mass", mass), ("dt", dt)):
        if not (val > 0 and math.isfinite(val)):
            raise ValueError(f"{name} must be a positive number, got {val}")
    if steps < 0 or int(steps) != steps:
        raise ValueError(f"steps must be a non-negative integer, got {steps}")
    if corner_tolerance <= 0:
        raise ValueError(f"corner_tolerance must be positive, got {corner_tolerance}")
    pts, where = _clean(path)
    given = []
    for h in hit_vertices:
        if isinstance(h, bool) or not isinstance(h, int | np.integer) or not 0 <= h < len(where):
            raise ValueError(f"hit_vertices: {h!r} is not an index into the path (0..{len(where) - 1})")
        given.append(where[int(h)])
    v_lo = v_min / math.cos(math.pi / polygon_sides) if polygon_sides else v_min
    v_hi = v_max * (1 - _SHRINK)
    v_lo = v_lo * (1 + _SHRINK) if v_lo > 0 else 0.0
    if v_lo >= v_hi:
        raise ValueError(f"minimum speed {v_lo:g} m/s (after the polygon) is not below v_max {v_max:g}")
    cruise = min(cruise_speed or v_max, v_hi)
    cruise = max(cruise, v_lo)
    acc = f_max / mass
    du = acc * dt * (1 - _SHRINK)
    air = np.array(wind, dtype=float)
    if air.shape != (2,) or not np.isfinite(air).all():
        raise ValueError("wind must be a finite (north, east) pair")
    arrive_tol = corner_tolerance if arrival_tolerance is None else arrival_tolerance

    hits = sorted({h for h in given if 0 < h < len(pts) - 1} | {len(pts) - 1}) if len(pts) > 1 else []
    ref = _Reference(pts, cruise, v_lo, acc, corner_tolerance, set(hits))

    p = np.array(pts[0], dtype=float)
    v = np.array(start_velocity, dtype=float)
    if v.shape != (2,) or not np.isfinite(v).all():
        raise ValueError("start_velocity must be a finite (vx, vy) pair")
    xs, vs, fs, prog = [p.copy()], [v.copy()], [], []
    j = 0  # dense-reference segment the vehicle is at (never goes back)
    hit_queue = [ref.s_hit[h] for h in hits]
    a_stop = _A_MIN_SPEED_TURN * acc
    end = ref.at(ref.length)
    if stop_at_end:
        ref.end_at(v_lo)
    for _ in range(int(steps)):
        j, s_here = ref.project(p, j, 2 * max(np.hypot(*v), v_lo, 1.0) * dt)
        prog.append(s_here)
        while hit_queue and s_here >= hit_queue[0] - 1e-9 and len(hit_queue) > 1:
            hit_queue.pop(0)
        w_stop = _stopping(p, v, end, ref.length - s_here, cruise, v_lo, a_stop, dt) if stop_at_end else None
        # the speed ring is the airspeed's: centred on the wind in ground velocities
        if w_stop is not None:
            w = _feasible(v - air, w_stop - air, du, 0.0, v_hi) + air
        else:
            w_des = _desired_velocity(ref, p, v, s_here, hit_queue, dt, v_lo, cruise)
            w = _feasible(v - air, w_des - air, du, v_lo, v_hi) + air
        f = (w - v) * mass / dt
        p = p + v * dt + f * (dt * dt / (2 * mass))
        v = v + f * (dt / mass)
        xs.append(p.copy())
        vs.append(v.copy())
        fs.append(f)
    prog.append(ref.project(p, j, 2 * max(np.hypot(*v), v_lo, 1.0) * dt)[1])
    x = np.array(xs)
    vv = np.array(vs)
    ff = np.array(fs).reshape(-1, 2)
    cuts = tuple(ref.cuts.get(i, 0.0) for i in range(1, len(pts) - 1))
    s_hits = [ref.s_hit[h] for h in hits]
    reach = (v_max + float(np.hypot(*air))) * dt
    ws = _result(x, vv, ff, pts, hits, s_hits, np.array(prog), reach, v_lo, v_max, arrive_tol, cuts, air)
    # report in the caller's terms: one entry per given hit vertex, in the order given, then the end
    found = {0: (0, float(np.hypot(*(x[0] - np.array(pts[0])))))}
    found.update({h: (k, e) for h, k, e in zip(hits, ws.hit_indices, ws.hit_errors, strict=True)})
    last = len(pts) - 1
    order = [*given, last]
    return dataclasses.replace(ws, hit_indices=tuple(found[h][0] for h in order),
                               hit_errors=tuple(found[h][1] for h in order))


def _clean(path: Sequence[Point]) -> tuple[list[Point], list[int]]:
    """The path without repeated consecutive points, and where each given point went."""
    pts: list[Point] = []
    where: list[int] = []
    for i, q in enumerate(path):
        if len(q) != 2 or not all(math.isfinite(float(c)) for c in q):
            raise ValueError(f"path point {i} is not a finite (x, y) pair")
        q = (float(q[0]), float(q[1]))
        if not pts or q != pts[-1]:
            pts.append(q)
        where.append(len(pts) - 1)
    if not pts:
        raise ValueError("path needs at least one point")
    return pts, where


class _Reference:
    """The route with arcs at its corners, as a dense polyline with arc length, a speed cap from
    the arcs and a backward pass for braking ahead of them."""

    def __init__(self, pts: Sequence[Point], cruise: float, v_lo: float, acc: float, tol: float,
                 hits: set[int]) -> None:
        a_lat, a_tan = _A_LAT * acc, _A_TAN * acc
        n = len(pts)
        p = np.array(pts)
        dense: list[np.ndarray] = [p[0][None, :]]
        cap: list[np.ndarray] = [np.array([cruise])]
        corner_at: dict[int, int] = {}
        self.cuts: dict[int, float] = {}  # route corner -> how far the arc passes inside it, m
        last = p[0]
        for i in range(1, n - 1):
            a, b, c = p[i - 1], p[i], p[i + 1]
            u1, u2 = (b - a) / np.hypot(*(b - a)), (c - b) / np.hypot(*(c - b))
            turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
            th = abs(turn)
            if th < 1e-9:
                if i in hits:  # a visited vertex on a straight line: no arc, but still a hit
                    self.cuts[i] = 0.0
                    dense.append(_line(last, b))
                    cap.append(np.full(len(dense[-1]), cruise))
                    corner_at[i] = sum(len(d) for d in dense) - 1
                    last = b
                continue
            leg_in = np.hypot(*(b - a)) * (1.0 if i == 1 else 0.5)
            leg_out = np.hypot(*(c - b)) * (1.0 if i == n - 2 else 0.5)
            straight = th < math.pi - 1e-9
            if i in hits:
                # a corner to be visited is flown through, then turned after: the overshoot to
                # the outside, about r (1 - cos th), is what the tolerance bounds here
                r = tol / (1 - math.cos(min(th, math.pi / 2)))
            else:
                # other corners are cut by an arc tangent to both legs, r (1/cos(th/2) - 1) inside
                r_fit = min(leg_in, leg_out) / math.tan(th / 2) if straight else 0.0
                r = min(tol / (1 / math.cos(th / 2) - 1) if straight else 0.0, r_fit)
            r = min(r, cruise * cruise / a_lat)
            v_c = min(max(math.sqrt(a_lat * r), v_lo), cruise)
            if v_c * v_c > a_lat * r * (1 + 1e-9):
                # cannot fly slowly enough for that arc: the tightest arc at the lowest speed,
                # with almost the whole force budget, and a larger cut than asked for
                r = v_c * v_c / (_A_MIN_SPEED_TURN * acc)
                if i not in hits:  # no larger than the legs allow; past that it overshoots
                    r = min(r, r_fit)
            if i in hits:
                self.cuts[i] = 0.0
                dense.append(_line(last, b))
                cap.append(np.full(len(dense[-1]), cruise))
                corner_at[i] = sum(len(d) for d in dense) - 1
                arc = _arc_towards(b, u1, math.copysign(1.0, turn), r, c)
                last = arc[-1]
            else:
                self.cuts[i] = r * (1 / math.cos(th / 2) - 1) if straight else math.inf
                tlen = r * math.tan(th / 2)
                t_in, t_out = b - u1 * tlen, b + u2 * tlen
                dense.append(_line(last, t_in))
                cap.append(np.full(len(dense[-1]), cruise))
                arc = _arc(t_in, u1, turn, r)
                corner_at[i] = sum(len(d) for d in dense) + len(arc) // 2
                last = t_out if r > 0 else b
            dense.append(arc)
            cap.append(np.full(len(arc), v_c))
        dense.append(_line(last, p[-1]))
        cap.append(np.full(len(dense[-1]), cruise))
        self.xy = np.vstack(dense)
        keep = np.ones(len(self.xy), dtype=bool)
        keep[1:] = np.any(np.diff(self.xy, axis=0) != 0, axis=1)
        remap = np.cumsum(keep) - 1
        self.xy = self.xy[keep]
        cap_all = np.concatenate(cap)
        self.cap = np.minimum.reduceat(cap_all, np.nonzero(keep)[0])  # duplicates: the lower cap
        seg = np.hypot(*np.diff(self.xy, axis=0).T) if len(self.xy) > 1 else np.zeros(0)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.s[-1])
        self._a_tan = a_tan
        self._brake()
        self.s_hit = {i: float(self.s[remap[k]]) for i, k in corner_at.items()}
        self.s_hit[n - 1] = self.length

    def _brake(self) -> None:
        """Speeds allowed along the route: the caps, lowered ahead of each so it can be met.

        allow[k]^2 = min over j >= k of cap[j]^2 + 2 a (s[j] - s[k]): braking at a from any later
        cap; a running minimum from the end, so no loop over the dense points."""
        two_a_s = 2 * self._a_tan * self.s
        tail = np.minimum.accumulate((self.cap**2 + two_a_s)[::-1])[::-1]
        self.allow = np.sqrt(np.maximum(tail - two_a_s, 0.0))

    def end_at(self, speed: float) -> None:
        """Arrive at the end no faster than `speed`."""
        self.cap[-1] = min(self.cap[-1], speed)
        self._brake()

    def project(self, q: np.ndarray, j: int, reach: float) -> tuple[int, float]:
        """Nearest point of the dense route to q, searching forward from segment j over `reach` m."""
        if len(self.xy) == 1:
            return 0, 0.0
        hi = int(np.searchsorted(self.s, self.s[j] + reach)) + 1
        hi = min(max(hi, j + 2), len(self.xy))
        a, b = self.xy[j : hi - 1], self.xy[j + 1 : hi]
        d = b - a
        ll = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("ij,ij->i", q - a, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        dist = np.hypot(*(a + t[:, None] * d - q).T)
        k = int(np.argmin(dist))
        return j + k, float(self.s[j + k] + t[k] * math.sqrt(ll[k]))

    def at(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), self.length)
        return np.array([np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])])

    def speed_at(self, s: float) -> float:
        return float(np.interp(s, self.s, self.allow))


def _line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(int(np.hypot(*(b - a)) // 2.0), 1)
    return a[None, :] + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)[None, :]


def _arc(t_in: np.ndarray, u1: np.ndarray, turn: float, r: float) -> np.ndarray:
    if r <= 0:
        return t_in[None, :]
    left = np.array([-u1[1], u1[0]]) * math.copysign(1.0, turn)
    centre = t_in + left * r
    a0 = math.atan2(*(t_in - centre)[::-1])
    n = max(int(abs(turn) * r // 2.0), 8)
    ang = a0 + np.linspace(0.0, turn, n + 1)
    return centre[None, :] + r * np.column_stack([np.cos(ang), np.sin(ang)])


def _arc_towards(b: np.ndarray, u1: np.ndarray, sign: float, r: float, c: np.ndarray) -> np.ndarray:
    """Arc of radius r from b, leaving along u1 and turning (left for sign > 0) until it heads
    straight for c; a full half turn more at most, if c lies inside the turning circle."""
    left = np.array([-u1[1], u1[0]]) * sign
    centre = b + left * r
    phi = np.linspace(0.0, 2 * math.pi, 721)
    rad0 = b - centre
    cos, sin = np.cos(sign * phi), np.sin(sign * phi)
    q = centre + np.column_stack([rad0[0] * cos - rad0[1] * sin, rad0[0] * sin + rad0[1] * cos])
    head = np.column_stack([u1[0] * cos - u1[1] * sin, u1[0] * sin + u1[1] * cos])
    to_c = c - q
    cross = (head[:, 0] * to_c[:, 1] - head[:, 1] * to_c[:, 0]) * sign
    ahead = np.einsum("ij,ij->i", head, to_c) > 0
    done = np.nonzero((cross <= 0) & ahead)[0]
    k = int(done[0]) if len(done) else len(phi) // 2
    return q[: max(k, 1) + 1]


def _desired_velocity(ref: _Reference, p: np.ndarray, v: np.ndarray, s_here: float, hit_queue: list[float],
                      dt: float, v_lo: float, cruise: float) -> np.ndarray:
    speed = float(np.hypot(*v))
    if s_here >= ref.length - 1e-6:  # past the end: circle it, as slowly as allowed
        target = ref.at(ref.length)
        if np.hypot(*(target - p)) < 1e-9:
            return v if speed > 0 else np.array([v_lo, 0.0])
        return v_lo * (target - p) / np.hypot(*(target - p))
    allowed = max(min(ref.speed_at(s_here), cruise), v_lo)
    v_des = allowed
    if hit_queue:
        d = hit_queue[0] - s_here
        if 0 < d < _TIMING_STEPS * v_des * dt:
            # a whole number of steps to the corner: slow down a little, or speed up a little
            # if slowing would go below the minimum speed
            n = max(math.ceil(d / (v_des * dt) - 1e-9), 1)
            if d / (n * dt) < v_lo and n > 1:
                n -= 1
            timed = d / (n * dt)
            if n == 1:
                timed = 2 * d / dt - speed  # land on it: the step covers (|v| + |w|) / 2 * dt
            v_des = min(max(timed, v_lo), allowed)  # never faster than the turn or stop ahead allows
    look = max(1.2 * max(speed, v_des) * dt, 1.0)
    if s_here + look >= ref.length:
        target = ref.at(ref.length)
        gap = np.hypot(*(target - p))
        if gap > 1e-9:
            return v_des * (target - p) / gap
    target = ref.at(s_here + look)
    gap = np.hypot(*(target - p))
    return v_des * (target - p) / gap if gap > 1e-9 else v


def _stopping(p: np.ndarray, v: np.ndarray, end: np.ndarray, left: float, cruise: float, v_lo: float,
              a_stop: float, dt: float) -> np.ndarray | None:
    """The velocity to want this step so as to stand on `end` (None: not yet time to brake).

    Braking starts once the route left (`left`, m) and the straight gap are within the braking
    room from the present speed (at least v_lo) and a step. The speed w after this step is the one
    from which the rest still stops in time, counting this step's (|v| + w) dt / 2 and the steps
    after it: w^2 / (2 a) + w dt / 2 more."""
    gap = float(np.hypot(*(end - p)))
    speed = float(np.hypot(*v))
    room = max(speed, v_lo) ** 2 / (2 * a_stop) + max(speed, v_lo) * dt
    if left > room or gap > room:
        return None
    disc = dt * dt - 2 * (speed * dt / 2 - gap) / a_stop
    w = min(cruise, max(0.0, a_stop * (-dt + math.sqrt(disc))) if disc > 0 else 0.0)
    return w * (end - p) / gap if gap > 1e-9 else np.zeros(2)


def _feasible(v: np.ndarray, w_des: np.ndarray, du: float, v_lo: float, v_hi: float) -> np.ndarray:
    """The velocity closest to w_des that one step's force can reach from v (|w - v| <= du) and
    that lies in the speed ring v_lo <= |w| <= v_hi; if the ring cannot be reached this step,
    the reachable velocity nearest to it."""

    def ok(w):
        return math.hypot(w[0] - v[0], w[1] - v[1]) <= du * (1 + 1e-12) and v_lo <= math.hypot(*w) <= v_hi

    if math.hypot(w_des[0] - v[0], w_des[1] - v[1]) <= du and v_lo <= math.hypot(w_des[0], w_des[1]) <= v_hi:
        return w_des  # reachable and in the ring: nothing is closer to it (most steps)
    cands = [w_des]
    off = w_des - v
    n_off = float(np.hypot(*off))
    if n_off > 1e-9 * max(du, 1e-300):  # a vanishing offset has no direction worth scaling
        cands.append(v + off * (du / n_off))
    nd = np.hypot(*w_des)
    for r in (v_lo * (1 + 1e-9), v_hi * (1 - 1e-9)):  # a hair inside the ring
        if r > 0:
            cands.append(w_des * (r / nd) if nd > 0 else np.array([r, 0.0]))
            cands += _circle_meet(v, du * (1 - 1e-9), r)
    good = [w for w in cands if ok(w)]
    if not good:  # a corner case the closed forms missed: search the reachable disc
        ang = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
        ring = np.column_stack([np.cos(ang), np.sin(ang)])
        grid = v + np.vstack([ring * du * f for f in (1 - 1e-9, 0.75, 0.5, 0.25)])
        good = [w for w in grid if ok(w)]
    if good:
        best = min(good, key=lambda w: float(np.hypot(*(w - w_des))))
        # pull strictly inside the disc: round-off must not push |f| past f_max
        step = best - v
        n = np.hypot(*step)
        if n > du:
            best = v + step * (du / n)
        return best
    sp = np.hypot(*v)
    if sp > v_hi:
        return v * ((sp - du) / sp)
    direction = v / sp if sp > 0 else (w_des / nd if nd > 0 else np.array([1.0, 0.0]))
    return v + direction * du


def _circle_meet(c: np.ndarray, rc: float, r0: float) -> list[np.ndarray]:
    """Points where the circle |w - c| = rc meets the circle |w| = r0."""
    d = float(np.hypot(*c))
    if d == 0 or d > rc + r0 or d < abs(rc - r0):
        return []
    a = (r0 * r0 - rc * rc + d * d) / (2 * d)
    h = math.sqrt(max(r0 * r0 - a * a, 0.0))
    u = c / d
    base = u * a
    perp = np.array([-u[1], u[0]])
    out = []
    for sgn in (1.0, -1.0):
        w = base + sgn * h * perp
        out.append(w)
    return out


def _result(x: np.ndarray, vv: np.ndarray, ff: np.ndarray, pts: Sequence[Point], hits: list[int],
            s_hits: list[float], prog: np.ndarray, reach: float, v_lo: float, v_max: float, arrive_tol: float,
            cuts: dict[int, float], air: np.ndarray) -> WarmStart:
    speed = np.hypot(vv[:, 0] - air[0], vv[:, 1] - air[1])  # the airspeed
    bad = np.nonzero((speed < v_lo * (1 - 1e-12)) | (speed > v_max))[0]
    speed_ok_from = int(bad[-1]) + 1 if len(bad) else 0
    # each hit corner: the closest sample among those that have not yet got well past it along
    # the route (progress never decreases), so a later loop near it does not count
    hit_idx, hit_err = [], []
    lo = 0
    arrival = None
    for h, s_h in zip(hits, s_hits, strict=True):
        window = np.arange(lo, len(x))
        if h != len(pts) - 1:
            window = window[prog[lo:] <= s_h + 2 * reach]
            if len(window) == 0:
                window = np.array([lo])
        d = np.hypot(*(x[window] - np.array(pts[h])).T)
        k = int(window[np.argmin(d)])
        if h == len(pts) - 1:
            # arriving is reaching the end along the route, not passing near it earlier (a route
            # that loiters on circles through its end passes it once per circle)
            near = window[(d <= arrive_tol) & (prog[window] >= s_h - 2 * reach)]
            if len(near):
                k = arrival = int(near[0])
        hit_idx.append(k)
        hit_err.append(float(np.hypot(*(x[k] - np.array(pts[h])))))
        lo = k
    route = shapely.LineString(pts) if len(pts) > 1 else shapely.Point(pts[0])
    upto = len(x) if arrival is None else arrival + 1
    dev = float(shapely.distance(shapely.points(x[:upto]), route).max())
    return WarmStart(
        x=x[:, 0].copy(), y=x[:, 1].copy(), vx=vv[:, 0].copy(), vy=vv[:, 1].copy(),
        fx=ff[:, 0].copy(), fy=ff[:, 1].copy(), speed_ok_from=speed_ok_from, arrival_index=arrival,
        hit_indices=tuple(hit_idx), hit_errors=tuple(hit_err), max_deviation=dev, corner_cuts=cuts,
    )
