"""The vehicle's clock as the ground sees it: time_boot_ms at the last fix, run on at a measured rate.

Every timing policy of a live flight runs on this clock, so a simulator's speed-up (vehicle
seconds per wall second) changes nothing. The rate is measured from fixes at least 0.05 wall
seconds apart and smoothed; until then the settings' rate, if any, else 1 (a real vehicle).
"""

from __future__ import annotations

from dataclasses import dataclass

MIN_WALL_GAP_S = 0.05  # fixes closer in wall time than this say nothing about the rate
SMOOTHING = 0.2  # weight of each new rate measurement


@dataclass
class VehicleClock:
    rate_measured: float | None = None  # vehicle s per wall s, smoothed over fixes
    fix_wall_s: float | None = None  # wall time of the last position fix
    fix_vehicle_s: float | None = None  # the vehicle's time_boot_ms at that fix, in s
    anchor: tuple[float, float] | None = None  # (wall, vehicle) of the last fix the rate is run from

    def on_fix(self, wall_s: float, vehicle_s: float) -> None:
        self.fix_wall_s = wall_s
        self.fix_vehicle_s = vehicle_s
        if self.anchor is not None:
            dw, dv = wall_s - self.anchor[0], vehicle_s - self.anchor[1]
            if dw > MIN_WALL_GAP_S and dv > 0:
                r = dv / dw
                self.rate_measured = r if self.rate_measured is None else (
                    (1 - SMOOTHING) * self.rate_measured + SMOOTHING * r)
        if self.anchor is None or wall_s - self.anchor[0] > MIN_WALL_GAP_S:
            self.anchor = (wall_s, vehicle_s)

    def rate(self, fallback: float | None = None) -> float:
        """Vehicle seconds per wall second: measured, else `fallback` (the settings'), else 1."""
        return self.rate_measured or fallback or 1.0

    def now(self, wall_s: float, fallback: float | None = None) -> float:
        """The vehicle's time at wall time `wall_s`; 0 before the first fix (no clock yet)."""
        if self.fix_vehicle_s is None or self.anchor is None:
            return 0.0
        return self.fix_vehicle_s + (wall_s - self.anchor[0]) * self.rate(fallback)

    def stale_s(self, wall_s: float, fallback: float | None = None) -> float:
        """Vehicle seconds since the last fix (0 without one)."""
        if self.fix_wall_s is None:
            return 0.0
        return max(0.0, wall_s - self.fix_wall_s) * self.rate(fallback)
