"""A plan as the planners return it and as `plan.json` stores it.

The JSON form is self-contained (home, altitude, obstacles), so exporting a mission from a saved
plan needs nothing else. Positions are local metres: x north, y east of home.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any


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


@dataclass(frozen=True, kw_only=True)
class Home:
    lat: float
    lon: float
    alt: float  # metres AMSL


@dataclass(frozen=True, kw_only=True)
class Plan:
    status: str  # "optimal" | "feasible" | "infeasible" | "no_solution" | ...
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
    # Planner-specific results (search coverage, pattern name, reasons, ...), JSON-serialisable.
    extra: dict[str, Any] = field(default_factory=dict)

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
            extra={k: v for k, v in d.items() if k not in known},
        )

    @classmethod
    def from_json(cls, text: str) -> Plan:
        return cls.from_dict(json.loads(text))
