"""TOML scenario file -> Problem, with errors that name the table, index, field and line.

Tables and keys (x north, y east of home, metres; defaults in planning/problem.py):
  [home] lat, lon, alt, heading (degrees true a vehicle on the ground takes off along; omit: the
         plan starts airborne where the UAV stands, unless the vehicle's own heading is given)
  [vehicle] mass, v_max, v_min, f_max, polygon_sides, altitude
  [launch] ground_roll, climb_gradient, climb_speed, roll_time, min_altitude, lateral (how the
           take-off runs before the first turn: planning/launch.py), altitude (the take-off's;
           omit: the planner chooses)
  [planner] dt, horizon (omit: sized from the route), cost ("fuel" | "time" | "mixed"),
            fuel_weight, time_weight, waypoint_tolerance, time_limit, mip_gap, order ("free" |
            "fixed"), corner_cutting ("inter_sample" | "margin"), separation, clearance,
            takeoff_steps, landing_steps, horizon_factor
  [bounds] corners = [x_min, y_min, x_max, y_max]
  [[uav]] name, start = [x, y, vx, vy], heading (its own launch heading), and at most one of
          final = [x, y, vx, vy],
          goal = [x, y] (or goal_lat_lon), base = [x, y] (or base_lat_lon: return and stay)
  [[waypoint]] at = [x, y] or lat_lon = [lat, lon], tolerance, name
  [[obstacle]] at/lat_lon + half_size | corners = [x_min, y_min, x_max, y_max] | polygon =
               [[x, y], ...] | polygon_lat_lon = [[lat, lon], ...]; known (default true),
               kind ("obstacle" | "no_fly"), name
Unknown keys are rejected. A whole scenario (with its [search] table) is read by
planning.scenario_spec.parse_scenario; the raw tables stay reachable here (`load_scenario_tables`,
`problem_from_tables`) for readers of their own tables, and `field_error` words and locates their errors.
"""

from __future__ import annotations

import math
import re
import tomllib
from typing import Any

from pymap3d.haversine import anglesep

from planning.geodesy import LocalFrame
from planning.problem import (
    MAX_FROM_HOME_M,
    LaunchModel,
    Obstacle,
    PlannerSettings,
    Problem,
    ProblemError,
    Uav,
    Vehicle,
    Waypoint,
    Wind,
)
from planning.site import Bounds, Home

EARTH_RADIUS_M = 6_371_008.8  # mean: enough to tell 100 km from home from the antipode

# Tables other planners own; this loader passes them through untouched.
FOREIGN_TABLES = ("search", "radar")  # [radar]: the simulator's sensor and the flight's re-planning

_HOME_KEYS = {"lat", "lon", "alt", "heading"}
_LAUNCH_KEYS = {"ground_roll", "climb_gradient", "climb_speed", "roll_time", "min_altitude", "lateral",
                "wind_s", "altitude"}
_VEHICLE_KEYS = {"mass", "v_max", "v_min", "f_max", "polygon_sides", "altitude"}
_PLANNER_KEYS = {
    "dt", "horizon", "cost", "fuel_weight", "time_weight", "waypoint_tolerance", "time_limit", "mip_gap",
    "order", "corner_cutting", "separation", "clearance", "takeoff_steps", "landing_steps", "horizon_factor",
}
_BOUNDS_KEYS = {"corners"}
# connect/sysid: which vehicle flies this UAV (read by gcs.flight, ignored by the planners)
_UAV_KEYS = {"name", "start", "heading", "final", "goal", "goal_lat_lon", "base", "base_lat_lon", "connect",
             "sysid"}
_WAYPOINT_KEYS = {"at", "lat_lon", "tolerance", "name"}
_OBSTACLE_KEYS = {"at", "lat_lon", "half_size", "corners", "polygon", "polygon_lat_lon", "known", "kind",
                  "name"}
_WIND_KEYS = {"speed", "from_deg"}
_TOP_KEYS = {"home", "vehicle", "launch", "wind", "planner", "bounds", "uav", "waypoint", "obstacle",
             *FOREIGN_TABLES}


class ScenarioError(ValueError):
    """A scenario file is wrong; the message names where (table, index, field, line)."""


class _Where:
    """Names a field and finds its line in the source text for the message."""

    def __init__(self, text: str, source: str):
        self.lines = text.splitlines()
        self.source = source

    def line_of(self, table: str, index: int | None, key: str | None) -> int | None:
        header = re.compile(r"^\s*\[\[\s*" + re.escape(table) + r"\s*\]\]" if index is not None
                            else r"^\s*\[\s*" + re.escape(table) + r"\s*\]")
        seen = -1
        start = None
        for n, line in enumerate(self.lines):
            if header.match(line):
                seen += 1
                if index is None or seen == index:
                    start = n
                    break
        if start is None and index is None:
            # an array of tables ([[wayponit]]) named where a table is expected, or a key
            first = re.compile(r"^\s*\[\[\s*" + re.escape(table) + r"\s*\]\]")
            start = next((n for n, line in enumerate(self.lines) if first.match(line)), None)
            if start is None:
                return self._top_level_line(table)
        if start is None:
            return None
        if key is None:
            return start + 1
        key_re = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for n in range(start + 1, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[n]):
                break
            if key_re.match(self.lines[n]):
                return n + 1
        return start + 1

    def _top_level_line(self, name: str) -> int | None:
        """The line of `name = value` written where a table belongs (before the first header)."""
        key_re = re.compile(r"^\s*" + re.escape(name) + r"\s*=")
        for n, line in enumerate(self.lines):
            if re.match(r"^\s*\[", line):
                return None
            if key_re.match(line):
                return n + 1
        return None

    def error(self, table: str, index: int | None, key: str | None, message: str) -> ScenarioError:
        name = table if index is None else f"{table}[{index}]"
        if key:
            name += f".{key}"
        line = self.line_of(table, index, key)
        at = f"{self.source}:{line}" if line else self.source
        return ScenarioError(f"{at}: {name}: {message}")


def field_error(text: str, source: str, table: str, key: str | None, message: str) -> ScenarioError:
    """An error in a table another loader checks (e.g. [search]), located and worded as this loader's."""
    return _Where(text, source).error(table, None, key, message)


def load_scenario_tables(text: str, source: str = "<scenario>") -> dict[str, Any]:
    """Parse TOML into its raw tables (TOML syntax errors carry their line)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from exc


def problem_from_tables(tables: dict[str, Any], *, text: str = "", source: str = "<scenario>") -> Problem:
    """Build and validate a Problem from parsed tables; foreign tables (e.g. [search]) are ignored."""
    w = _Where(text, source)
    for key in tables:
        if key not in _TOP_KEYS:
            expected = ", ".join(sorted(_TOP_KEYS))
            raise w.error(key, None, None, f"unknown table or key (expected one of {expected})")
    home_t = _table(w, tables, "home", required=True)
    _check_keys(w, "home", None, home_t, _HOME_KEYS)
    home = Home(
        lat=_number(w, "home", None, home_t, "lat", required=True, lo=-90, hi=90),
        lon=_number(w, "home", None, home_t, "lon", required=True, lo=-180, hi=180),
        alt=_number(w, "home", None, home_t, "alt", default=0.0),
        heading=_heading(w, "home", None, home_t),
    )
    geo = _Geo(home)
    vehicle_t = _table(w, tables, "vehicle")
    _check_keys(w, "vehicle", None, vehicle_t, _VEHICLE_KEYS)
    vehicle = _build(w, "vehicle", None, Vehicle, {
        k: (_integer(w, "vehicle", None, vehicle_t, k) if k == "polygon_sides"
            else _number(w, "vehicle", None, vehicle_t, k)) for k in vehicle_t})
    launch_t = _table(w, tables, "launch")
    _check_keys(w, "launch", None, launch_t, _LAUNCH_KEYS)
    launch = _build(w, "launch", None, LaunchModel,
                    {k: _number(w, "launch", None, launch_t, k) for k in launch_t})
    wind_t = _table(w, tables, "wind")
    _check_keys(w, "wind", None, wind_t, _WIND_KEYS)
    wind = _build(w, "wind", None, Wind, {k: _number(w, "wind", None, wind_t, k) for k in wind_t})
    planner_t = _table(w, tables, "planner")
    _check_keys(w, "planner", None, planner_t, _PLANNER_KEYS)
    pkw: dict[str, Any] = {}
    for k in planner_t:
        if k in ("cost", "order", "corner_cutting"):
            pkw[k] = _string(w, "planner", None, planner_t, k)
        elif k in ("takeoff_steps", "landing_steps"):
            pkw[k] = _integer(w, "planner", None, planner_t, k)
        else:
            pkw[k] = _number(w, "planner", None, planner_t, k)
    planner = _build(w, "planner", None, PlannerSettings, pkw)

    bounds = None
    if "bounds" in tables:
        bounds_t = _table(w, tables, "bounds")
        _check_keys(w, "bounds", None, bounds_t, _BOUNDS_KEYS)
        c = _vec(w, "bounds", None, bounds_t, "corners", 4, required=True)
        bounds = _build(w, "bounds", None, Bounds, dict(x_min=c[0], y_min=c[1], x_max=c[2], y_max=c[3]))

    uavs = []
    for i, t in enumerate(_array(w, tables, "uav", required=True)):
        _check_keys(w, "uav", i, t, _UAV_KEYS)
        # which vehicle flies it: not the planners' business, but checked here so that a wrong
        # value is named with its line by `gcs plan`, not found later by `gcs fly`
        _string(w, "uav", i, t, "connect")
        if "sysid" in t and not 1 <= _integer(w, "uav", i, t, "sysid") <= 255:
            raise w.error("uav", i, "sysid", "must be a MAVLink system id, 1 to 255")
        name = _string(w, "uav", i, t, "name", default=f"uav{i + 1}")
        kw: dict[str, Any] = {"name": name, "start": _vec(w, "uav", i, t, "start", 4, required=True),
                              "heading": _heading(w, "uav", i, t)}
        if "final" in t:
            kw["final"] = _vec(w, "uav", i, t, "final", 4)
        for key in ("goal", "base"):
            if key in t and f"{key}_lat_lon" in t:
                raise w.error("uav", i, key, f"give {key} or {key}_lat_lon, not both")
            if key in t:
                kw[key] = _vec(w, "uav", i, t, key, 2)
            elif f"{key}_lat_lon" in t:
                kw[key] = geo.local(w, "uav", i, f"{key}_lat_lon", _vec(w, "uav", i, t, f"{key}_lat_lon", 2))
        uavs.append(_build(w, "uav", i, Uav, kw))

    waypoints = []
    for i, t in enumerate(_array(w, tables, "waypoint")):
        _check_keys(w, "waypoint", i, t, _WAYPOINT_KEYS)
        at = _position(w, geo, "waypoint", i, t)
        tol = _number(w, "waypoint", i, t, "tolerance", lo=0.0) if "tolerance" in t else None
        waypoints.append(_build(w, "waypoint", i, Waypoint, dict(
            at=at, tolerance=tol, name=_string(w, "waypoint", i, t, "name", default=""))))

    obstacles = []
    for i, t in enumerate(_array(w, tables, "obstacle")):
        _check_keys(w, "obstacle", i, t, _OBSTACLE_KEYS)
        obstacles.append(_obstacle(w, geo, i, t))

    for i, u in enumerate(uavs):
        for j, o in enumerate(obstacles):
            if o.known and o.shape.buffer(1e-9).contains(_point(u.start[:2])):
                raise w.error("uav", i, "start", f"lies inside obstacle[{j}]")
    try:
        return Problem(home=home, vehicle=vehicle, planner=planner, uavs=tuple(uavs),
                       waypoints=tuple(waypoints), obstacles=tuple(obstacles), bounds=bounds, launch=launch,
                       wind=wind)
    except ProblemError as exc:
        m = re.match(r"(\w+)\[(\d+)\]\.(\w+)", exc.field)
        if m:
            raise w.error(m.group(1), int(m.group(2)), m.group(3), str(exc).split(": ", 1)[1]) from exc
        m = re.match(r"(\w+)\.(\w+)$", exc.field)
        if m and m.group(1) in tables:
            raise w.error(m.group(1), None, m.group(2), str(exc).split(": ", 1)[1]) from exc
        raise ScenarioError(f"{source}: {exc}") from exc


def _point(p: tuple[float, float]) -> Any:
    from shapely.geometry import Point

    return Point(p)


class _Geo:
    def __init__(self, home: Home):
        self.home = home

    def local(self, w: _Where, table: str, index: int | None, key: str, lat_lon: tuple[float, ...]):
        lat, lon = lat_lon
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise w.error(table, index, key, "latitude must be in [-90, 90] and longitude in [-180, 180]")
        away = EARTH_RADIUS_M * math.radians(anglesep(self.home.lon, self.home.lat, lon, lat))
        if away > MAX_FROM_HOME_M:
            # far points fold back into the flat frame (the antipode lands 30 km from home)
            raise w.error(table, index, key, f"lies {away / 1000:.0f} km from home; positions are planned "
                          f"in a flat frame around home and must lie within {MAX_FROM_HOME_M / 1000:.0f} km")
        return LocalFrame(self.home.lat, self.home.lon, self.home.alt).point_to_local(lat, lon)


def _obstacle(w: _Where, geo: _Geo, i: int, t: dict[str, Any]) -> Obstacle:
    shapes = [k for k in ("half_size", "corners", "polygon", "polygon_lat_lon") if k in t]
    if len(shapes) != 1:
        raise w.error("obstacle", i, None,
                      "give exactly one of half_size (with at or lat_lon), corners, polygon, polygon_lat_lon")
    kw: dict[str, Any] = {
        "known": _bool(w, "obstacle", i, t, "known", default=True),
        "kind": _string(w, "obstacle", i, t, "kind", default="obstacle"),
        "name": _string(w, "obstacle", i, t, "name", default=""),
    }
    if shapes[0] == "half_size":
        cx, cy = _position(w, geo, "obstacle", i, t)
        h = _number(w, "obstacle", i, t, "half_size", required=True)
        if h <= 0:
            raise w.error("obstacle", i, "half_size", "must be a positive number")
        poly = ((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h))
    elif shapes[0] == "corners":
        if "at" in t or "lat_lon" in t:
            raise w.error("obstacle", i, "at", "not used with corners")
        x0, y0, x1, y1 = _vec(w, "obstacle", i, t, "corners", 4)
        if x0 >= x1 or y0 >= y1:
            raise w.error("obstacle", i, "corners", "must be [x_min, y_min, x_max, y_max] with min < max")
        poly = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    else:
        key = shapes[0]
        if "at" in t or "lat_lon" in t:
            raise w.error("obstacle", i, "at", f"not used with {key}")
        what = "[lat, lon]" if key == "polygon_lat_lon" else "[x, y]"
        raw = t[key]
        if not isinstance(raw, list) or len(raw) < 3:
            raise w.error("obstacle", i, key, f"must be a list of at least 3 {what} corners")
        pts = []
        for j, p in enumerate(raw):
            if not isinstance(p, list) or len(p) != 2 or not all(_is_num(v) for v in p):
                raise w.error("obstacle", i, key, f"corner {j} must be {what} numbers")
            corner = (float(p[0]), float(p[1]))
            pts.append(geo.local(w, "obstacle", i, key, corner) if key == "polygon_lat_lon" else corner)
        poly = tuple(pts)
    try:
        return Obstacle(polygon=poly, **kw)
    except ProblemError as exc:
        key = exc.field.split(".", 1)[1].split("[")[0]
        raise w.error("obstacle", i, key, str(exc).split(": ", 1)[1]) from exc


def _position(w: _Where, geo: _Geo, table: str, i: int, t: dict[str, Any]) -> tuple[float, float]:
    if "at" in t and "lat_lon" in t:
        raise w.error(table, i, "at", "give at or lat_lon, not both")
    if "at" in t:
        return _vec(w, table, i, t, "at", 2)  # type: ignore[return-value]
    if "lat_lon" in t:
        return geo.local(w, table, i, "lat_lon", _vec(w, table, i, t, "lat_lon", 2))
    raise w.error(table, i, "at", "missing (give at = [x, y] or lat_lon = [lat, lon])")


def _build(w: _Where, table: str, index: int | None, cls: type, kw: dict[str, Any]) -> Any:
    try:
        return cls(**kw)
    except ProblemError as exc:
        key = exc.field.split(".", 1)[1] if "." in exc.field else None
        key = key.split("[")[0] if key else None
        raise w.error(table, index, key, str(exc).split(": ", 1)[1]) from exc


def _table(w: _Where, tables: dict[str, Any], name: str, required: bool = False) -> dict[str, Any]:
    if name not in tables:
        if required:
            raise w.error(name, None, None, "missing table")
        return {}
    t = tables[name]
    if not isinstance(t, dict):
        raise w.error(name, None, None, f"must be a table [{name}]")
    return t


def _array(w: _Where, tables: dict[str, Any], name: str, required: bool = False) -> list[dict[str, Any]]:
    if name not in tables:
        if required:
            raise w.error(name, None, None, f"missing (add at least one [[{name}]] table)")
        return []
    a = tables[name]
    if not isinstance(a, list) or not all(isinstance(t, dict) for t in a):
        raise w.error(name, None, None, f"must be an array of tables [[{name}]]")
    return a


def _check_keys(w: _Where, table: str, index: int | None, t: dict[str, Any], allowed: set[str]) -> None:
    for k in t:
        if k not in allowed:
            raise w.error(table, index, k, f"unknown key (expected one of {', '.join(sorted(allowed))})")


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _number(w: _Where, table: str, index: int | None, t: dict[str, Any], key: str, *, required: bool = False,
            default: float | None = None, lo: float | None = None, hi: float | None = None) -> Any:
    if key not in t:
        if required:
            raise w.error(table, index, key, "missing")
        return default
    v = t[key]
    if not _is_num(v):
        raise w.error(table, index, key, f"must be a number, not {type(v).__name__} {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise w.error(table, index, key, f"must be between {lo} and {hi}")
    return float(v)


def _heading(w: _Where, table: str, index: int | None, t: dict[str, Any]) -> float | None:
    if "heading" not in t:
        return None
    v = _number(w, table, index, t, "heading")
    if not 0.0 <= v < 360.0:
        raise w.error(table, index, "heading", f"must be in degrees true, from 0 (north) to below 360, "
                      f"not {v:g}")
    return v


def _integer(w: _Where, table: str, index: int | None, t: dict[str, Any], key: str) -> int:
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise w.error(table, index, key, f"must be an integer, not {type(v).__name__} {v!r}")
    return v


def _string(w: _Where, table: str, index: int | None, t: dict[str, Any], key: str,
            default: str | None = None) -> Any:
    if key not in t:
        return default
    v = t[key]
    if not isinstance(v, str):
        raise w.error(table, index, key, f"must be a string, not {type(v).__name__} {v!r}")
    return v


def _bool(w: _Where, table: str, index: int | None, t: dict[str, Any], key: str, default: bool) -> bool:
    if key not in t:
        return default
    v = t[key]
    if not isinstance(v, bool):
        raise w.error(table, index, key, f"must be true or false, not {v!r}")
    return v


def _vec(w: _Where, table: str, index: int | None, t: dict[str, Any], key: str, n: int,
         required: bool = False) -> tuple[float, ...]:
    if key not in t:
        if required:
            raise w.error(table, index, key, "missing")
        raise w.error(table, index, key, "missing")
    v = t[key]
    if not isinstance(v, list) or len(v) != n or not all(_is_num(x) for x in v):
        raise w.error(table, index, key, f"must be a list of {n} numbers, not {v!r}")
    return tuple(float(x) for x in v)
