"""The autopilot's wind estimate against the wind the plan was made for, said once when they differ.

ArduPilot streams WIND (speed, and the direction it blows from) from its EKF; it is worth
comparing only in flight, and only once it has settled: a difference must last a while before
the operator hears of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcs.flight.vehicle_state import WIND_DISAGREES_MS

SETTLE_S = 10.0  # vehicle seconds a difference must last


@dataclass
class WindWatch:
    plan_wind: tuple[float, float]  # (north, east) m/s the air moves, as planned
    since: float | None = None  # vehicle time the estimate started to differ
    said: bool = False
    last: tuple[float, float] | None = None  # (speed, from_deg) last estimated

    def feed(self, vehicle_time_s: float, speed: float, from_deg: float, flying: bool) -> str | None:
        """One estimate; the sentence to say, the first time a difference has lasted SETTLE_S."""
        self.last = (speed, from_deg % 360.0)
        a = math.radians(from_deg)
        estimate = (-speed * math.cos(a), -speed * math.sin(a))
        if not flying or math.dist(estimate, self.plan_wind) <= WIND_DISAGREES_MS:
            self.since = None
            return None
        if self.since is None:
            self.since = vehicle_time_s
        if self.said or vehicle_time_s - self.since < SETTLE_S:
            return None
        self.said = True
        planned = math.hypot(*self.plan_wind)
        came_from = math.degrees(math.atan2(-self.plan_wind[1], -self.plan_wind[0])) % 360.0
        was = "calm air" if planned < 0.05 else f"{planned:.1f} m/s from {came_from:03.0f} deg"
        return (f"The vehicle estimates the wind at {speed:.1f} m/s from {from_deg % 360:03.0f} deg; the "
                f"plan was made for {was}, so its timing and turns are off: give the scenario a [wind] table "
                "like it")
