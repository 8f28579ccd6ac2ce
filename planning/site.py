"""Where a flight happens: home and the operating area, in local metres (x north, y east of home).

The bottom of the planning modules: problems are posed and plans are stored around these, so both
`problem.py` and `plan.py` build on this module and neither on the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec2 = tuple[float, float]


class ProblemError(ValueError):
    """A problem field is invalid; the message starts with the field's name."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ProblemError(name, "must be a finite number")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class Home:
    lat: float
    lon: float
    alt: float  # metres AMSL
    heading: float | None = None  # degrees true a vehicle on the ground here takes off along


@dataclass(frozen=True, kw_only=True)
class Bounds:
    """The operating area, a north/east rectangle in local metres (also carried by plans)."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        for f in ("x_min", "y_min", "x_max", "y_max"):
            finite(f"bounds.{f}", getattr(self, f))
        if self.x_min >= self.x_max or self.y_min >= self.y_max:
            raise ProblemError("bounds", "needs x_min < x_max and y_min < y_max")

    def contains(self, p: Vec2) -> bool:
        return self.x_min <= p[0] <= self.x_max and self.y_min <= p[1] <= self.y_max

    def corners(self) -> tuple[Vec2, ...]:
        """The four corners, counter-clockwise in north/east order (as the scenario draws them)."""
        return ((self.x_min, self.y_min), (self.x_max, self.y_min), (self.x_max, self.y_max),
                (self.x_min, self.y_max))
