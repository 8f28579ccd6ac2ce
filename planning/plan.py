"""A plan as the planners return it and as `plan.json` stores it.

The JSON form is self-contained (home, altitude, obstacles), so exporting a mission from a saved
plan needs nothing else. Positions are local metres: x north, y east of home.

What the scenario says about where the vehicles may fly, which the mission's geofence, rally points
and acceptance radii are made from, travels with the plan (`gcs plan` writes it; files written
before it existed have none, and read as "not known"):

- `bounds`: the scenario's operating area, `{"x_min", "y_min", "x_max", "y_max"}` in local metres,
  or null when the scenario has no [bounds]; the mission's inclusion fence.
- `bases`: `[[x, y], ...]`, every UAV's base in scenario order (rally points), or null when not
  known (then the places where the paths end at rest are taken).
- `waypoint_tolerance`: the planner's Δ in metres, or null when not known.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any

from planning.site import Bounds, Home


@dataclass(frozen=True, kw_only=True)
class Sample:
    t: float
    x: float
    y: float
    vx: float
    vy: float
    fx: float = 0.0
    fy: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Visit:
    waypoint: int  # index into the problem's waypoint list
    index: int  # sample index at which the waypoint is within tolerance


@dataclass(frozen=True, kw_only=True)
class UavPath:
    name: str
    samples: tuple[Sample, ...]
    visits: tuple[Visit, ...] = ()
    arrival_index: int | None = None  # first sample at the goal/base, if any


@dataclass(frozen=True, kw_only=True)
class PlannedObstacle:
    polygon: tuple[tuple[float, float], ...]  # the true obstacle
    planned_polygon: tuple[tuple[float, float], ...]  # what the planner avoided (with margin)


class PlanStatus(StrEnum):
    """How a planner ended. A str: a plan's JSON keeps the value, and it compares with the text."""

    OPTIMAL = "optimal"  # proven within the gap asked for
    FEASIBLE = "feasible"  # a plan, not proven optimal (a time limit, a heuristic)
    INFEASIBLE = "infeasible"  # proven: no plan exists for this model
    NO_SOLUTION = "no_solution"  # none found in the time given; one may exist
    ERROR = "error"  # the solver failed

    @property
    def usable(self) -> bool:
        """A plan that may be flown (once checked)."""
        return self in (PlanStatus.OPTIMAL, PlanStatus.FEASIBLE)


@dataclass(frozen=True, kw_only=True)
class Plan:
    status: PlanStatus  # a plain string is taken as its PlanStatus
    objective: float | None
    bound: float | None
    mip_gap: float | None
    solve_time_s: float
    dt: float
    home: Home
    altitude: float  # metres above home for mission items
    uavs: tuple[UavPath, ...]
    obstacles: tuple[PlannedObstacle, ...] = ()
    safe: bool = False
    # From the scenario (see the module docstring); None: not known.
    bounds: Bounds | None = None
    bases: tuple[tuple[float, float], ...] | None = None
    waypoint_tolerance: float | None = None
    wind: tuple[float, float] = (0.0, 0.0)  # (north, east) m/s the air moves: samples are over the ground
    # Planner-specific results (search coverage, pattern name, reasons, ...), JSON-serialisable.
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", PlanStatus(self.status))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        extra = d.pop("extra")
        d.update(extra)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Plan:
        known = {f for f in cls.__dataclass_fields__}
        uavs = tuple(
            UavPath(
                name=u["name"],
                samples=tuple(Sample(**s) for s in u["samples"]),
                visits=tuple(Visit(**v) for v in u.get("visits", ())),
                arrival_index=u.get("arrival_index"),
            )
            for u in d["uavs"]
        )
        obstacles = tuple(
            PlannedObstacle(
                polygon=tuple(tuple(p) for p in o["polygon"]),
                planned_polygon=tuple(tuple(p) for p in o.get("planned_polygon", o["polygon"])),
            )
            for o in d.get("obstacles", ())
        )
        return cls(
            status=d["status"],
            objective=d.get("objective"),
            bound=d.get("bound"),
            mip_gap=d.get("mip_gap"),
            solve_time_s=float(d.get("solve_time_s", 0.0)),
            dt=float(d["dt"]),
            home=Home(**d["home"]),
            altitude=float(d["altitude"]),
            uavs=uavs,
            obstacles=obstacles,
            safe=bool(d.get("safe", False)),
            bounds=_bounds(d.get("bounds")),
            bases=_bases(d.get("bases")),
            waypoint_tolerance=_tolerance(d.get("waypoint_tolerance")),
            wind=_wind(d.get("wind")),
            extra={k: v for k, v in d.items() if k not in known},
        )

    @classmethod
    def from_json(cls, text: str) -> Plan:
        return cls.from_dict(json.loads(text))


def _bounds(value: Any) -> Bounds | None:
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) != {"x_min", "y_min", "x_max", "y_max"}:
        raise ValueError("bounds must be null or an object with exactly x_min, y_min, x_max and y_max")
    return Bounds(**value)


def _bases(value: Any) -> tuple[tuple[float, float], ...] | None:
    if value is None:
        return None
    ok = isinstance(value, list) and all(
        isinstance(b, list) and len(b) == 2
        and all(isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in b)
        for b in value)
    if not ok:
        raise ValueError("bases must be null or a list of [x, y] pairs of finite numbers")
    return tuple((float(b[0]), float(b[1])) for b in value)


def _wind(value: Any) -> tuple[float, float]:
    if value is None:
        return (0.0, 0.0)
    if not isinstance(value, list | tuple) or len(value) != 2 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ValueError(f"plan wind must be a (north, east) pair of m/s, not {value!r}")
    return (float(value[0]), float(value[1]))


def _tolerance(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise ValueError(f"waypoint_tolerance must be null or a number of metres >= 0, not {value!r}")
    return float(value)
