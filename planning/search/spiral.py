"""The Archimedes search spiral of thesis ch. 7, flown from the outside in.

Shape (7.3): r(theta) = rho - (a + b*theta), theta >= 0, so the radius shrinks as theta grows. The
camera sizes it (7.39-7.40): successive laps are 2*r_cam apart, b = r_cam/pi, a = r_cam. For a
target drifting at up to v_t (7.45-7.47) the laps overlap by beta = v_t * t_lap (t_lap: the first,
longest lap), i.e. lap spacing 2*r_cam - beta and a^ = a - beta; found by fixed-point iteration
since t_lap depends on the spacing.

Two corrections to the printed chapter, both checked by the coverage certificate and tests:
  * Rim: if the first lap starts at R - r_cam (R the search radius) the lap after it is already
    2*r_cam further in, leaving a crescent of the rim unseen (average width r_cam). The first lap
    therefore starts at r_start = R - r_cam + spacing (= R + r_cam when beta = 0), i.e.
    rho = r_start + a^ = R + 2*r_cam - 2*beta.
  * Centre: ending at r = a (7.20) leaves a lens near the centre unseen, so the spiral runs to the
    centre, the r >= 0 bound of 7.4: theta_max = (rho - a^)/b^.
The arc length from r down to the centre is (b/2){A sqrt(1+A^2) + ln(A + sqrt(1+A^2))}, A = r/b:
this is 7.34 read as the length *remaining* at theta (7.33's constant is not zero; dx = -dtheta).

Flyable end: near the centre the laps curve more sharply than a fixed-wing at its minimum airspeed
can turn (radius of curvature below r_min = v_min^2 / a_lat; 7.69 read as v <= sqrt(a r) gives
v < v_min there). `flyable_track` ends the spiral where the curvature still allows v_min (with the
margin flight.TURN_MARGIN) and, if the camera from that last lap leaves part of the centre unseen,
flies straight passes through the centre, turned evenly like a star (n passes see a disc of radius
r_cam / sin(90 deg / n)), joined by Dubins turns of that radius.

Orientation (replacing the quadrant tables after 7.17): the start point is placed so that the
straight line from the base meets the spiral tangentially there, solved directly with atan2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point as ShapelyPoint

from planning.search import dubins
from planning.search.coverage import footprint
from planning.search.timing import TURN_MARGIN, Limits, Track, densify


class SpiralError(ValueError):
    pass


@dataclass(frozen=True, kw_only=True)
class Spiral:
    centre: tuple[float, float]
    rho: float  # m, 7.3
    a: float  # m, a^ of 7.46 (= r_cam for a still target)
    b: float  # m/rad, b^ (= r_cam/pi for a still target)
    psi: float  # rad, rotation of the spiral frame {s} in {n}
    theta_max: float  # rad, where r reaches the centre
    beta: float  # m, lap overlap for a moving target
    entry_tangent: bool  # False when the base lies inside the first lap (no tangent entry exists)

    @property
    def r_start(self) -> float:
        return self.rho - self.a

    def radius(self, theta: np.ndarray | float) -> np.ndarray | float:
        return self.rho - (self.a + self.b * np.asarray(theta))

    def point(self, theta: np.ndarray | float) -> np.ndarray:
        th = np.asarray(theta, dtype=float)
        r = self.radius(th)
        ang = self.psi + th
        return np.stack([self.centre[0] + r * np.cos(ang), self.centre[1] + r * np.sin(ang)], axis=-1)

    def tangent(self, theta: float) -> np.ndarray:
        """Unit flight direction at theta (7.53-7.55, rotated by psi)."""
        r = float(self.radius(theta))
        ang = self.psi + theta
        d = np.array([-self.b * math.cos(ang) - r * math.sin(ang),
                      -self.b * math.sin(ang) + r * math.cos(ang)])
        return d / float(np.hypot(*d))

    def curvature(self, theta: np.ndarray | float) -> np.ndarray:
        """Exact curvature of r = c - b*theta: (r^2 + 2b^2)/(r^2 + b^2)^1.5 (7.5 uses 1/r)."""
        r = np.asarray(self.radius(theta), dtype=float)
        return (r * r + 2 * self.b ** 2) / (r * r + self.b ** 2) ** 1.5

    def remaining_length(self, theta: float) -> float:
        """Closed-form arc length from theta to the centre (7.34)."""
        A = float(self.radius(theta)) / self.b
        return self.b / 2.0 * (A * math.sqrt(1 + A * A) + math.asinh(A))

    @property
    def length(self) -> float:
        return self.remaining_length(0.0)

    def theta_for_curvature(self, kappa: float) -> float:
        """The largest theta whose curvature is at most kappa (it grows towards the centre)."""
        if float(self.curvature(self.theta_max)) <= kappa:
            return self.theta_max
        if float(self.curvature(0.0)) > kappa:
            return 0.0
        lo, hi = 0.0, self.theta_max
        for _ in range(60):
            mid = (lo + hi) / 2.0
            lo, hi = (mid, hi) if float(self.curvature(mid)) <= kappa else (lo, mid)
        return lo

    def track(self, limits: Limits, step: float = 3.0, theta_end: float | None = None) -> Track:
        """Dense points with the curvature speed limit v <= sqrt(a_lat / kappa) (7.67-7.69), to the
        centre or to theta_end."""
        end = self.theta_max if theta_end is None else min(theta_end, self.theta_max)
        thetas = [0.0]
        while thetas[-1] < end:
            r = float(self.radius(thetas[-1]))
            thetas.append(min(end, thetas[-1] + step / math.hypot(r, self.b)))
        th = np.asarray(thetas)
        v = np.minimum(limits.v_max, np.sqrt(limits.lateral / self.curvature(th)))
        return Track(self.point(th), v)

    def waypoints(self, tolerance: float) -> list[tuple[float, float]]:
        """Points whose chords stay within `tolerance` of the spiral (sagitta c^2 kappa / 8)."""
        thetas = [0.0]
        while thetas[-1] < self.theta_max:
            th = thetas[-1]
            r = float(self.radius(th))
            # The curvature grows inwards, so size the chord by the curvature at its inner end.
            kappa = float(self.curvature(min(self.theta_max, th + 0.5)))
            chord = math.sqrt(8.0 * tolerance / kappa)
            thetas.append(min(self.theta_max, th + chord / math.hypot(r, self.b)))
        return [tuple(map(float, p)) for p in self.point(np.asarray(thetas))]


@dataclass(frozen=True)
class FlyableEnd:
    theta_end: float  # rad, where the spiral is left (theta_max when it is flown to the centre)
    end_radius_m: float  # distance of that point from the centre
    centre_passes: int  # straight passes through the centre flown after it
    unseen_m2: float  # of the disc inside the last lap, what its camera missed before the passes


def flyable_track(sp: Spiral, limits: Limits, r_cam: float, step: float = 3.0) -> tuple[Track, FlyableEnd]:
    """The spiral as far as its curvature allows v_min, then passes through the centre if the
    camera has not yet seen it (module docstring)."""
    if limits.v_min <= 0:
        return sp.track(limits, step), FlyableEnd(sp.theta_max, 0.0, 0, 0.0)
    turn = TURN_MARGIN * limits.turn_radius(limits.v_min)
    theta_end = sp.theta_for_curvature(1.0 / turn)
    trk = sp.track(limits, step, theta_end)
    if theta_end >= sp.theta_max:
        return trk, FlyableEnd(theta_end, 0.0, 0, 0.0)
    r_end = float(sp.radius(theta_end))
    spacing = 2 * math.pi * sp.b
    c = np.asarray(sp.centre)
    near = np.hypot(*(trk.xy - c).T) <= r_end + 2 * spacing
    inner = ShapelyPoint(*sp.centre).buffer(r_end + spacing, quad_segs=32)
    miss = inner.difference(footprint(trk.xy[near], r_cam, quad_segs=16))
    if miss.area <= 1e-3 * inner.area:
        return trk, FlyableEnd(theta_end, r_end, 0, float(miss.area))
    reach = max(math.dist(sp.centre, p) for g in getattr(miss, "geoms", [miss])
                for p in g.exterior.coords) + step
    n = max(1, math.ceil(math.pi / (2 * math.asin(min(1.0, 0.95 * r_cam / reach)))))
    t_end = sp.tangent(theta_end)  # also when not even the first point is flyable (theta_end 0)
    pose = (tuple(map(float, trk.xy[-1])), math.atan2(t_end[1], t_end[0]))
    best: tuple[float, list[np.ndarray]] | None = None
    for k0 in range(8):  # the star's first heading: the one that makes the shortest manoeuvre
        pieces, total = _star(pose, c, reach, n, math.pi * k0 / (8 * n), turn, step)
        if best is None or total < best[0]:
            best = (total, pieces)
    assert best is not None
    xy = [trk.xy]
    v = [trk.v_limit]
    for kind, pts in best[1]:
        xy.append(pts)
        v.append(np.full(len(pts), limits.v_max if kind == "pass" else limits.speed_for_radius(turn)))
    return Track(np.vstack(xy), np.concatenate(v)), FlyableEnd(theta_end, r_end, n, float(miss.area))


def _star(pose: tuple[tuple[float, float], float], c: np.ndarray, reach: float, n: int, phi0: float,
          turn: float, step: float) -> tuple[list[tuple[str, np.ndarray]], float]:
    """n passes of half-length `reach` through c at headings phi0 + k pi / n, each flown in the
    direction its Dubins turn from the previous pose makes shorter; pieces and total length."""
    pieces: list[tuple[str, np.ndarray]] = []
    total = 0.0
    here, h = pose
    for k in range(n):
        phi = phi0 + math.pi * k / n
        options = []
        for sign in (1.0, -1.0):
            u = np.array([math.cos(phi), math.sin(phi)]) * sign
            a, b = c - reach * u, c + reach * u
            ways = dubins.paths(here, h, tuple(map(float, a)), math.atan2(u[1], u[0]), turn)
            if ways:
                options.append((ways[0].length, ways[0].points(step), a, b, math.atan2(u[1], u[0])))
        length, way, a, b, hd = min(options, key=lambda o: o[0])
        line_pts = densify([tuple(a), tuple(b)], step)[1:]
        pieces += [("turn", way), ("pass", line_pts)]
        total += length + 2 * reach
        here, h = tuple(map(float, b)), hd
    return pieces, total


def lap_overlap(target_speed: float, r_cam: float, radius: float, v_lap: float) -> float:
    """beta of 7.45-7.47: how far the target moves during the first (longest) lap."""
    if target_speed <= 0:
        return 0.0
    beta = 0.0
    for _ in range(50):
        spacing = 2 * r_cam - beta
        r_start = radius - r_cam + spacing
        lap = 2 * math.pi * (r_start - spacing / 2)  # mean radius of the first lap
        new = target_speed * lap / v_lap
        if new >= 2 * r_cam:
            raise SpiralError(
                f"target speed {target_speed:g} m/s moves {new:.0f} m during one lap, more than the "
                f"camera swath {2 * r_cam:.0f} m; the spiral cannot keep it inside"
            )
        if abs(new - beta) < 1e-6:
            break
        beta = new
    return beta


def design(
    centre: tuple[float, float],
    radius: float,
    r_cam: float,
    base: tuple[float, float],
    *,
    target_speed: float = 0.0,
    v_lap: float = 20.0,
) -> Spiral:
    if r_cam <= 0 or radius <= 0:
        raise SpiralError("camera range and search radius must both be > 0")
    beta = lap_overlap(target_speed, r_cam, radius, v_lap)
    spacing = 2 * r_cam - beta
    a = r_cam - beta  # 7.46
    b = spacing / (2 * math.pi)  # 7.39 with the overlap taken off the lap spacing (cf. 7.47)
    r_start = max(radius - r_cam + spacing, spacing / 2)
    rho = r_start + a
    theta_max = r_start / b  # r(theta_max) = 0, the 7.4 bound
    # Tangent entry: base = P - lam * t with P = (r0, 0) and t = (-b, r0)/L in the spiral frame.
    dx, dy = base[0] - centre[0], base[1] - centre[1]
    d = math.hypot(dx, dy)
    if d > r_start:
        L = math.hypot(b, r_start)
        k = r_start * b / L
        lam = -k + math.sqrt(k * k + d * d - r_start * r_start)
        phi_local = math.atan2(-lam * r_start / L, r_start + lam * b / L)
        psi = math.atan2(dy, dx) - phi_local
        tangent = True
    else:
        psi = math.atan2(dy, dx) if d > 0 else 0.0
        tangent = False
    return Spiral(centre=centre, rho=rho, a=a, b=b, psi=psi, theta_max=theta_max, beta=beta,
                  entry_tangent=tangent)


def los_return(
    start: tuple[float, float],
    heading: float,
    goal: tuple[float, float],
    limits: Limits,
    *,
    lookahead: float | None = None,
    step: float = 5.0,
) -> Track:
    """Lookahead line-of-sight steering (7.61-7.66) from the spiral's end back to the base.

    The UAV leaves the spiral along its tangent, so it is not pointing home; the course command
    chi_d = alpha + atan(-e / Delta) brings it onto the straight line to the base, turning no
    faster than a / v allows.
    """
    x1, y1 = start
    alpha = math.atan2(goal[1] - y1, goal[0] - x1)  # 7.66
    delta = lookahead if lookahead is not None else max(limits.turn_radius(), 2 * step)
    v = limits.v_max
    max_turn = limits.lateral / v * (step / v)  # course change per step at the lateral limit
    x, y, chi = x1, y1, heading
    pts = [(x, y)]
    total = math.dist(start, goal)
    pursuit, turned = False, 0.0
    for _ in range(int(4 * (total + 10 * delta) / step) + 200):
        if math.dist((x, y), goal) <= step:
            break
        along = (x - x1) * math.cos(alpha) + (y - y1) * math.sin(alpha)
        e = -(x - x1) * math.sin(alpha) + (y - y1) * math.cos(alpha)  # 7.64
        pursuit = pursuit or along >= total - delta
        if pursuit:  # the last lookahead distance: head for the base itself
            chi_d = math.atan2(goal[1] - y, goal[0] - x)
        else:
            chi_d = alpha + math.atan2(-e, delta)  # 7.61-7.63
        err = (chi_d - chi + math.pi) % (2 * math.pi) - math.pi
        if pursuit and abs(err) < math.radians(1.0):
            break  # pointing at the base: the rest is the straight landing approach
        turn = max(-max_turn, min(max_turn, err))
        chi += turn
        turned += abs(turn) if pursuit else 0.0
        if turned > 2 * math.pi:  # circling a base inside the turn circle: fly out and come back
            for _ in range(int(2 * limits.turn_radius() / step) + 1):
                x, y = x + step * math.cos(chi), y + step * math.sin(chi)
                pts.append((x, y))
            turned = 0.0
        x, y = x + step * math.cos(chi), y + step * math.sin(chi)
        pts.append((x, y))
    pts.append(goal)
    xy = np.asarray(pts)
    return Track(xy, np.full(len(xy), limits.v_max))


def los_entry(start: tuple[float, float], goal: tuple[float, float], heading: float, limits: Limits,
              **kw: float) -> Track:
    """From `start` to `goal`, arriving on `heading`: the LOS return flown backwards in time
    (leave `goal` against `heading`, steer onto the line to `start`, then reverse the path)."""
    back = los_return(goal, heading + math.pi, start, limits, **kw)
    xy = back.xy[::-1].copy()
    return Track(xy, back.v_limit[::-1].copy())
