"""How a fixed-wing autopilot flies a list of waypoints: ArduPlane's L1 guidance, bank-limited.

The safety check certifies the straight lines between plan samples, but the autopilot does not
fly straight lines: L1 guidance aims at a point one L1 distance ahead on the current leg, so the
plane swings wide of a sharp corner and converges onto the next leg over several hundred metres
(measured on ArduPlane 4.7: 20-45 m past the 3 s-sampled corners of a MILP plan). This module
predicts that track, so the plan can be checked as flown rather than as drawn.

The law is AP_L1_Control::update_waypoint: L1 = damping * period * ground speed / pi, lateral
acceleration K * v^2 / L1 * sin(Nu), K = 4 damping^2, Nu = Nu1 (cross-track, capped at 45 deg)
+ Nu2 (heading error), with its capture branch when behind the leg's start. The bank follows the
demand with a first-order lag, limited to the roll limit. A waypoint is passed within its
acceptance radius or on crossing the line through it square to its leg (ArduPlane's
verify_nav_waypoint), and the next leg then runs from that waypoint. In wind the plane flies its
heading at its airspeed and drifts with the air; L1 steers by the velocity over the ground, as
ArduPlane's does (its AHRS ground-speed vector). Pure: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning.problem import G

MAX_CAPTURE_SINE = math.sin(math.radians(45.0))  # Nu1's cap in AP_L1_Control
# The real ArduPlane 4.7 SITL plane (NAVL1_PERIOD 15, damping 0.75, roll limit 65) turns as this
# law does with a period 1.4 times its own: fitted on one flight (worst miss 41 m at 1.0, 14 m at
# 1.4), then checked on another it was not fitted to (tests/real/test_tracking.py: worst 16.5 m
# at 1.0, 10.5 m at 1.4; 32 / 18 m when its first leg came in from the side). The roll and
# airspeed loops behind the L1 demand are what the factor stands for.
ARDUPLANE_PERIOD_SCALE = 1.4


@dataclass(frozen=True)
class Guidance:
    """The autopilot's tuning, as ArduPlane names it (defaults: ArduPlane 4.7's SITL plane)."""

    period_s: float = 15.0 * ARDUPLANE_PERIOD_SCALE  # NAVL1_PERIOD, times the scale for ArduPlane
    damping: float = 0.75  # NAVL1_DAMPING
    roll_limit_deg: float = 65.0  # ROLL_LIMIT_DEG
    roll_tau_s: float = 0.5  # how quickly the bank follows the demand (RLL2SRV_TCONST)
    accel: float = 2.0  # m/s^2 of airspeed change towards a new target speed
    step_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("period_s", "damping", "roll_tau_s", "accel", "step_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"guidance {name} must be positive")
        if not 0 < self.roll_limit_deg < 90:
            raise ValueError("guidance roll_limit_deg must be between 0 and 90")

    @classmethod
    def arduplane(cls, navl1_period: float = 15.0, roll_limit_deg: float = 65.0) -> Guidance:
        """ArduPlane's tuning as it flies (NAVL1_PERIOD scaled; see ARDUPLANE_PERIOD_SCALE)."""
        return cls(period_s=navl1_period * ARDUPLANE_PERIOD_SCALE, roll_limit_deg=roll_limit_deg)

    def l1_distance(self, speed: float) -> float:
        return max(1.0, self.damping * self.period_s * speed / math.pi)


@dataclass(frozen=True)
class Leg:
    """One waypoint to fly to: where (north, east m), how close counts as there, at what speed."""

    at: tuple[float, float]
    acceptance_m: float = 0.0
    speed: float | None = None  # airspeed from here on; None: keep the current one


@dataclass(frozen=True)
class Track:
    points: np.ndarray  # (n, 2) north, east every step_s
    reached: list[int]  # index into points where each leg's waypoint was passed
    times: np.ndarray  # (n,) seconds from the start


def fly(legs: Sequence[Leg], start: tuple[float, float], heading_deg: float, speed: float,
        guidance: Guidance | None = None, *, origin: tuple[float, float] | None = None,
        max_time_s: float | None = None, wind: tuple[float, float] = (0.0, 0.0)) -> Track:
    """The track flown from `start` (heading, airspeed) through every leg in turn, the air moving
    at `wind` (north, east m/s).

    `origin`: where the first leg starts (its line runs from there to the first waypoint); by
    default the start. Stops at the last waypoint, or at max_time_s (default: four times the
    straight-line time at `speed`, so a leg that is never reached still ends).
    """
    g = guidance or Guidance()
    if not legs:
        return Track(np.array([start], dtype=float), [], np.zeros(1))
    x, y = float(start[0]), float(start[1])
    psi = math.radians(heading_deg)
    v = max(float(speed), 1.0)
    target_v = v
    roll = 0.0
    roll_max = math.radians(g.roll_limit_deg)
    if max_time_s is None:
        length = sum(math.dist(a, b) for a, b in zip([start, *[leg.at for leg in legs]],
                                                      [leg.at for leg in legs], strict=False))
        max_time_s = 4.0 * length / v + 60.0
    prev = origin if origin is not None else (x, y)
    i = 0
    points = [(x, y)]
    times = [0.0]
    reached: list[int] = []
    t = 0.0
    if legs[0].speed is not None:
        target_v = legs[0].speed
    while i < len(legs) and t < max_time_s:
        leg = legs[i]
        bx, by = leg.at
        if _passed((x, y), prev, leg):
            reached.append(len(points) - 1)
            prev = leg.at
            i += 1
            if i < len(legs) and legs[i].speed is not None:
                target_v = legs[i].speed
            continue
        ground = np.array([v * math.cos(psi) + wind[0], v * math.sin(psi) + wind[1]])
        acc = _lateral_acceleration((x, y), ground, prev, (bx, by), g)
        demand = max(-roll_max, min(roll_max, math.atan2(acc, G)))
        roll += (demand - roll) * min(1.0, g.step_s / g.roll_tau_s)
        psi += G * math.tan(roll) / v * g.step_s
        v += max(-g.accel * g.step_s, min(g.accel * g.step_s, target_v - v))
        x += (v * math.cos(psi) + wind[0]) * g.step_s
        y += (v * math.sin(psi) + wind[1]) * g.step_s
        t += g.step_s
        points.append((x, y))
        times.append(t)
    return Track(np.array(points), reached, np.array(times))


def _passed(pos: tuple[float, float], prev: tuple[float, float], leg: Leg) -> bool:
    """Within the acceptance radius, or past the line through the waypoint square to the leg."""
    bx, by = leg.at
    dx, dy = bx - pos[0], by - pos[1]
    if math.hypot(dx, dy) <= max(leg.acceptance_m, 1.0):
        # (at least a metre: a waypoint where the vehicle already is -- a re-plan's first item,
        # rounded to 1e-7 degrees -- is reached, not circled back to)
        return True
    lx, ly = bx - prev[0], by - prev[1]
    if math.hypot(lx, ly) < 1e-6:
        return math.hypot(dx, dy) < 1.0
    return (pos[0] - bx) * lx + (pos[1] - by) * ly > 0.0


def _lateral_acceleration(pos: tuple[float, float], vel: np.ndarray, a: tuple[float, float],
                          b: tuple[float, float], g: Guidance) -> float:
    """AP_L1_Control::update_waypoint's lateral acceleration demand (positive: to the right), from
    the velocity over the ground."""
    v = max(float(np.hypot(*vel)), 1.0)
    l1 = g.l1_distance(v)
    k = 4.0 * g.damping ** 2
    ab = np.array([b[0] - a[0], b[1] - a[1]])
    if np.hypot(*ab) < 1e-6:
        ab = np.array([b[0] - pos[0], b[1] - pos[1]])
        if np.hypot(*ab) < 1e-6:
            return 0.0
    ab = ab / np.hypot(*ab)
    a_air = np.array([pos[0] - a[0], pos[1] - a[1]])
    dist_a = float(np.hypot(*a_air))
    along = float(a_air @ ab)
    if dist_a > l1 and along / max(dist_a, 1.0) < -0.7071:
        # Behind the leg's start by more than L1: fly to the start first (the capture branch).
        unit = -a_air / dist_a
        nu = math.atan2(_cross(vel, unit), float(vel @ unit))
    else:
        nu2 = math.atan2(_cross(vel, ab), float(vel @ ab))
        xtrack = _cross(a_air, ab)
        sine_nu1 = max(-MAX_CAPTURE_SINE, min(MAX_CAPTURE_SINE, xtrack / l1))
        nu = math.asin(sine_nu1) + nu2
    nu = max(-math.pi / 2, min(math.pi / 2, nu))
    return k * v * v / l1 * math.sin(nu)


def _cross(u: np.ndarray, w: np.ndarray) -> float:
    return float(u[0] * w[1] - u[1] * w[0])
