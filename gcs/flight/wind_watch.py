"""The autopilot's wind estimate against the wind the plan was made for, said once when they differ.

ArduPilot streams WIND (speed, and the direction it blows from) from its EKF; it is worth
comparing only in flight, and only once it has settled: a difference must last a while before
the operator hears of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcs.flight.vehicle_state import WIND_DISAGREES_MS
from planning.problem import Wind

SETTLE_S = 10.0  # vehicle seconds a difference must last


@dataclass
class WindWatch:
    """The plan's wind against the vehicle's estimate (kept too: holds are sized by the stronger)."""

    plan_wind: tuple[float, float]  # (north, east) m/s the air moves, as planned
    since: float | None = None  # vehicle time the estimate started to differ
    said: bool = False
    estimate: tuple[float, float] | None = None  # the vehicle's last estimate in flight, (north, east) m/s

    def feed(self, vehicle_time_s: float, speed: float, from_deg: float, flying: bool) -> str | None:
        """One estimate; the sentence to say, the first time a difference has lasted SETTLE_S."""
        estimate = Wind(speed=speed, from_deg=from_deg % 360.0).velocity
        if flying:
            self.estimate = estimate
        if not flying or math.dist(estimate, self.plan_wind) <= WIND_DISAGREES_MS:
            self.since = None
            return None
        if self.since is None:
            self.since = vehicle_time_s
        if self.said or vehicle_time_s - self.since < SETTLE_S:
            return None
        self.said = True
        was = Wind.from_velocity(self.plan_wind).describe()
        return (f"The vehicle estimates the wind at {speed:.1f} m/s from {from_deg % 360:03.0f} deg; the "
                f"plan was made for {was}, so its timing and turns are off: give the scenario a [wind] table "
                "like it")
