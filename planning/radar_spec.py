"""A scenario's [radar] table: the sensor the simulator flies with (sitl/radar.py) and the flight
re-plans against. One schema, so `gcs plan` and `gcs sitl --world` accept the same files.

    [radar]
    range = 130.0      # metres, from the vehicle to the nearest point of the obstacle
    rate_hz = 1.0      # sweeps per simulated second
    noise_m = 0.0      # standard deviation of the reported position, per axis
    miss_rate = 0.0    # probability that an obstacle in range is not reported in a sweep

Pure: the parsed table in, a RadarSpec out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class RadarSpec:
    range_m: float = 130.0
    rate_hz: float = 1.0
    noise_m: float = 0.0
    miss_rate: float = 0.0


class RadarSpecError(ValueError):
    """A [radar] field is wrong: `field` (empty for the table itself) and the message."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"[radar] {message}")
        self.field, self.message = field, message


# key -> (attribute, lowest, highest, whether the lowest itself is allowed)
_KEYS = {
    "range": ("range_m", 0.0, math.inf, False),
    "rate_hz": ("rate_hz", 0.0, math.inf, False),
    "noise_m": ("noise_m", 0.0, math.inf, True),
    "miss_rate": ("miss_rate", 0.0, 1.0, True),
}


def parse_radar(table: Any) -> RadarSpec:
    if not isinstance(table, dict):
        raise RadarSpecError("", "must be a table")
    unknown = sorted(set(table) - set(_KEYS))
    if unknown:
        raise RadarSpecError(unknown[0], f"unknown key {unknown[0]!r} (expected {', '.join(sorted(_KEYS))})")
    values = {}
    for key, (attr, lo, hi, lo_ok) in _KEYS.items():
        if key not in table:
            continue
        v = table[key]
        number = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
        if not number or v > hi or v < lo or (v == lo and not lo_ok):
            bound = f"{'at least' if lo_ok else 'above'} {lo:g}"
            if hi != math.inf:
                bound += f" and at most {hi:g}"
            raise RadarSpecError(key, f"{key} must be a number {bound}, not {v!r}")
        values[attr] = float(v)
    return RadarSpec(**values)
