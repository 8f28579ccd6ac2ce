"""A simulated radar: obstacles of the world file within range of the true vehicle, as MAVLink.

The world is a scenario TOML read with planning/scenario_reader.py (the same parser the planner uses, so
one file describes both what the planner knows and what is really there): its [home], every
[[obstacle]] whatever its `known` flag, and a [radar] table:

    [radar]
    range = 130.0      # metres, from the vehicle to the nearest point of the obstacle
    rate_hz = 1.0      # sweeps per simulated second
    noise_m = 0.0      # standard deviation of the reported position, per axis
    miss_rate = 0.0    # probability that an obstacle in range is not reported in a sweep

Each sweep sends one OBSTACLE_DISTANCE_3D (ardupilotmega) per detected obstacle, encoded as:

    sensor_type  = MAV_DISTANCE_SENSOR_RADAR
    frame        = MAV_FRAME_LOCAL_NED
    obstacle_id  = the obstacle's index in the world file (0-based, order of [[obstacle]] tables)
    x, y         = the obstacle's centre (centroid of its polygon), metres north and east of home,
                   plus the sweep's position noise
    z            = 0.0 (ground level at home; obstacles are columns from the ground up)
    min_distance = the obstacle's half extent: half the longer side of its north/east bounding box,
                   so a square of that half size centred at (x, y) covers it
    max_distance = the radar's range
    time_boot_ms = simulated time of the sweep

A receiver rebuilds the contact as the square centre (x, y), half size min_distance.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav
from shapely.geometry import Point, Polygon

from planning.radar_spec import RadarSpec, RadarSpecError, parse_radar
from planning.scenario_reader import ScenarioError, load_scenario_tables, problem_from_tables


class WorldError(ValueError):
    """The world file is wrong; the message names the file and field."""


RadarSettings = RadarSpec  # the world file's [radar], as planning/radar_spec.py reads it


@dataclass(frozen=True)
class WorldObstacle:
    index: int
    polygon: Polygon
    centre: tuple[float, float]
    half_extent: float


def _settings(source: str, table: Any) -> RadarSettings:
    try:
        return parse_radar(table)
    except RadarSpecError as exc:
        raise WorldError(f"{source}: {exc}") from exc


class Radar:
    """Sweeps the world at `rate_hz` simulated time and reports what is in range."""

    def __init__(
        self,
        obstacles: list[WorldObstacle],
        settings: RadarSettings,
        home: tuple[float, float, float] | None = None,
        seed: int = 0,
    ) -> None:
        self.obstacles = obstacles
        self.settings = settings
        self.home = home
        self.heading_deg: float | None = None  # the world's [home] heading, if it gives one
        self._rng = random.Random(f"{seed}:radar")
        self._next_sweep = 0.0

    @classmethod
    def from_file(cls, path: str | Path, seed: int = 0) -> Radar:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise WorldError(f"{p}: cannot read the world file: {exc.strerror}") from exc
        try:
            tables = load_scenario_tables(text, str(p))
            problem = problem_from_tables(tables, text=text, source=str(p))
        except ScenarioError as exc:
            raise WorldError(str(exc)) from exc
        return cls.from_problem(problem, _settings(str(p), tables.get("radar", {})), seed=seed)

    @classmethod
    def from_problem(cls, problem: Any, settings: RadarSettings, seed: int = 0) -> Radar:
        """The radar over `problem`'s obstacles, known or not (a scenario already read)."""
        obstacles = []
        for i, ob in enumerate(problem.obstacles):
            shape = Polygon(ob.polygon)
            min_x, min_y, max_x, max_y = shape.bounds
            obstacles.append(
                WorldObstacle(
                    index=i,
                    polygon=shape,
                    centre=(shape.centroid.x, shape.centroid.y),
                    half_extent=max(max_x - min_x, max_y - min_y) / 2.0,
                )
            )
        home = (problem.home.lat, problem.home.lon, problem.home.alt)
        radar = cls(obstacles, settings, home=home, seed=seed)
        radar.heading_deg = problem.home.heading
        return radar

    def inside(self, x: float, y: float) -> list[int]:
        """Indices of the obstacles containing the point (for checking flights against the truth)."""
        return [o.index for o in self.obstacles if o.polygon.covers(Point(x, y))]

    def sweep(self, x: float, y: float) -> list[tuple[WorldObstacle, float, tuple[float, float]]]:
        """(obstacle, distance, reported centre) for each obstacle detected from (x, y) now."""
        s = self.settings
        found = []
        here = Point(x, y)
        for ob in self.obstacles:
            distance = ob.polygon.distance(here)
            if distance > s.range_m:
                continue
            # Draw noise and miss for every obstacle in range so the streams stay reproducible.
            miss = self._rng.random() < s.miss_rate
            nx, ny = self._rng.gauss(0.0, s.noise_m), self._rng.gauss(0.0, s.noise_m)
            if not miss:
                found.append((ob, distance, (ob.centre[0] + nx, ob.centre[1] + ny)))
        return found

    def due(self, t: float) -> bool:
        """Whether a sweep is due at time `t` (the vehicle's seconds); if so, the next one is
        scheduled a period later (or at `t`, when the caller fell behind)."""
        if t < self._next_sweep:
            return False
        self._next_sweep = max(self._next_sweep + 1.0 / self.settings.rate_hz, t)
        return True

    def contacts(self, sim_s: float, vehicle: Any, event: Callable[..., None]) -> list[Any]:
        """OBSTACLE_DISTANCE_3D messages due at simulated time sim_s (at most one sweep per call)."""
        if not self.due(sim_s):
            return []
        state = vehicle.state
        out = []
        for ob, distance, (cx, cy) in self.sweep(state.x, state.y):
            event(
                "contact",
                obstacle_id=ob.index,
                x=round(cx, 2),
                y=round(cy, 2),
                half_size=ob.half_extent,
                distance=round(distance, 2),
                vehicle_x=round(state.x, 2),
                vehicle_y=round(state.y, 2),
            )
            out.append(
                mav.MAVLink_obstacle_distance_3d_message(
                    int(sim_s * 1000) & 0xFFFFFFFF,
                    mav.MAV_DISTANCE_SENSOR_RADAR,
                    mav.MAV_FRAME_LOCAL_NED,
                    ob.index,
                    cx,
                    cy,
                    0.0,
                    ob.half_extent,
                    self.settings.range_m,
                )
            )
        return out
