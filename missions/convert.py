"""Plan -> mission items an autopilot flies, with the map back from mission seq to plan sample.

One UAV path becomes: [home (ArduPilot seq 0)], NAV_TAKEOFF, NAV_WAYPOINT per kept sample (with
DO_CHANGE_SPEED where the planned speed changes, NAV_LOITER_* where asked), then RTL, NAV_LAND or
nothing. Thinning drops samples that lie on a straight enough stretch, but only where the shortcut
is checked with shapely to keep clear of every true obstacle and to stay within a set distance of
the planned path; acceptance radii are cut down until the corner they let the vehicle cut is clear
too, and a landing approach descends along a glide slope. Geometry stays in local metres until
the last step; planning.geodesy is the only place metres become degrees.

Values are rounded the way ArduPilot stores them (acceptance radius, loiter radius, turns and
takeoff pitch in whole units), so what the vehicle reports back after an upload is what we sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from missions.commands import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    MAV_FRAME_MISSION,
)
from missions.items import MissionItem, MissionSet, RawItem
from missions.thinning import Guards, thin
from planning.geodesy import LocalFrame, deg_to_e7
from planning.plan import Plan, UavPath

XY = tuple[float, float]
AUTOPILOTS = ("ardupilot", "px4")
ENDS = ("auto", "rtl", "land", "loiter", "none")
LOITER_KINDS = ("turns", "time", "unlimited")
LANDED_SPEED_M_S = 0.5  # a plan sample this slow at the end of a path is on the ground


class ConversionError(ValueError):
    """The plan cannot become a mission; the message names the option or plan part at fault."""


@dataclass(frozen=True, kw_only=True)
class Loiter:
    """A loiter at a visited waypoint: `turns` circles, `time_s` seconds, or until told otherwise."""

    kind: str = "turns"
    turns: int = 1
    time_s: float = 30.0
    radius_m: int = 60  # positive clockwise, negative counter-clockwise; whole metres as ArduPilot keeps

    def __post_init__(self) -> None:
        if self.kind not in LOITER_KINDS:
            raise ConversionError(f"loiter.kind must be one of {', '.join(LOITER_KINDS)}, not {self.kind!r}")
        if self.kind == "turns" and not (isinstance(self.turns, int) and 1 <= self.turns <= 255):
            raise ConversionError("loiter.turns must be a whole number 1..255")
        if self.kind == "time" and not (math.isfinite(self.time_s) and self.time_s > 0):
            raise ConversionError("loiter.time_s must be a positive number of seconds")
        if not (isinstance(self.radius_m, int) and 1 <= abs(self.radius_m) <= 255):
            raise ConversionError("loiter.radius_m must be a whole number of metres, 1..255 in size")


@dataclass(frozen=True, kw_only=True)
class ConvertOptions:
    autopilot: str = "ardupilot"  # "ardupilot": seq 0 is home; "px4": it is not
    terrain: bool = False  # MAV_FRAME_GLOBAL_TERRAIN_ALT_INT instead of GLOBAL_RELATIVE_ALT_INT
    altitude_m: float | None = None  # above home (or terrain); None: the plan's altitude
    takeoff: bool = True
    takeoff_pitch_deg: int = 15  # ArduPlane: minimum climb pitch
    takeoff_altitude_m: float | None = None  # None: the mission altitude
    end: str = "auto"  # "auto": land where the path ends at rest (a base), else RTL (loiter if blocked)
    glide_slope_deg: float = 5.0  # landing: waypoints near the end descend along this slope (0: off)
    waypoint_tolerance_m: float = 5.0  # planner's Δ: a visited waypoint is accepted within this
    min_acceptance_m: int = 2
    speed_change_m_s: float = 2.0  # a DO_CHANGE_SPEED when the planned speed moves this far
    min_speed_m_s: float = 5.0  # below this the plan is taking off or landing: no speed command
    speed_type: int = 0  # DO_CHANGE_SPEED param1: 0 airspeed (ArduPlane's cruise target), 1 ground
    loiter_at_visits: Loiter | None = None
    thin: bool = True
    max_deviation_m: float = 5.0  # thinned path within this of the plan, both ways
    clearance_m: float = 2.0  # a shortcut must keep this far from every true obstacle
    max_thin_span: int = 200  # samples one shortcut may replace (bounds the work per shortcut)

    def __post_init__(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ConversionError(f"autopilot must be one of {', '.join(AUTOPILOTS)}, not {self.autopilot!r}")
        if self.end not in ENDS:
            raise ConversionError(f"end must be one of {', '.join(ENDS)}, not {self.end!r}")
        for name in ("waypoint_tolerance_m", "speed_change_m_s", "min_speed_m_s", "max_deviation_m",
                     "clearance_m", "glide_slope_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConversionError(f"{name} must be a number >= 0, not {value}")
        for name in ("altitude_m", "takeoff_altitude_m"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ConversionError(f"{name} must be a finite number")
        if self.glide_slope_deg >= 45.0:
            raise ConversionError("glide_slope_deg must be below 45 degrees")
        if self.speed_type not in (0, 1):
            raise ConversionError("speed_type must be 0 (airspeed) or 1 (ground speed)")
        loiter = self.loiter_at_visits
        if self.autopilot == "px4" and loiter is not None and loiter.kind == "turns":
            # PX4 refuses NAV_LOITER_TURNS in a mission (MAV_MISSION_UNSUPPORTED, seen on PX4 main)
            raise ConversionError("PX4 has no loiter-turns mission item; loiter for a time instead "
                                  "(--loiter-time)")


@dataclass(frozen=True, kw_only=True)
class ConvertedMission:
    """A UAV's mission as raw items, and where each item sits on the plan."""

    uav: str
    items: tuple[RawItem, ...]
    sample_of_seq: tuple[int | None, ...]  # plan sample each item flies to (None: home)
    kept_samples: tuple[int, ...]  # samples that got a NAV item, in order
    frame: LocalFrame = field(repr=False)

    @property
    def mission_items(self) -> tuple[MissionItem, ...]:
        return tuple(MissionItem.from_raw(i) for i in self.items)

    def sample_for(self, seq: int) -> int | None:
        """Plan sample the vehicle is heading for when it reports MISSION_CURRENT = seq."""
        if not 0 <= seq < len(self.sample_of_seq):
            return None
        return self.sample_of_seq[seq]

    def seq_for(self, sample: int) -> int | None:
        """First mission seq whose target is at or after plan sample `sample` (to resume there)."""
        for seq, k in enumerate(self.sample_of_seq):
            if k is not None and k >= sample and self.items[seq].command != MAV_CMD_DO_CHANGE_SPEED:
                return seq
        return None

    def mission_set(self, fence_and_rally: MissionSet | None = None) -> MissionSet:
        extra = fence_and_rally or MissionSet()
        return MissionSet(mission=self.items, fence=extra.fence, rally=extra.rally)


def plan_to_missions(plan: Plan, *, uav: str | None = None,
                     options: ConvertOptions | None = None) -> ConvertedMission:
    """The mission for one UAV of `plan` (the only one, or the one named)."""
    options = options or ConvertOptions()
    path = _pick(plan, uav)
    if len(path.samples) < 2:
        raise ConversionError(f"UAV {path.name!r} has {len(path.samples)} plan samples; a mission needs 2"
                              f" or more (plan status {plan.status!r})")
    frame = LocalFrame(plan.home.lat, plan.home.lon, plan.home.alt)
    altitude = plan.altitude if options.altitude_m is None else options.altitude_m
    nav_frame = MAV_FRAME_GLOBAL_TERRAIN_ALT_INT if options.terrain else MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    last = len(path.samples) - 1
    xy = np.array([(s.x, s.y) for s in path.samples], dtype=float)
    speed = np.array([math.hypot(s.vx, s.vy) for s in path.samples])
    visits = {v.index for v in path.visits if 0 < v.index <= last}

    # DO_CHANGE_SPEED of type 0 sets the airspeed: the samples' ground velocity less the wind
    wx, wy = plan.wind
    air = np.array([math.hypot(s.vx - wx, s.vy - wy) for s in path.samples])
    commanded, speed_points = _speed_commands(air if options.speed_type == 0 else speed, options)
    launch = launch_of(plan, path.name)
    # The climb-out's end is where the take-off hands over to the plan: a waypoint straight ahead,
    # so a take-off that ends early still flies the checked line to it before the first turn.
    climb_end = min(launch[0], last) if launch is not None else None
    if climb_end:
        # the take-off item flies the climb-out at the autopilot's own take-off speed
        speed_points = {k for k in speed_points if k >= climb_end}
        commanded = [None if k < climb_end else c for k, c in enumerate(commanded)]
    must_keep = {last} | visits | speed_points | ({climb_end} if climb_end else set())
    guards = Guards([o.polygon for o in plan.obstacles], options.clearance_m)
    kept = (thin(xy, must_keep, guards, max_span=options.max_thin_span, max_dev=options.max_deviation_m)
            if options.thin else list(range(1, last + 1)))
    previous = dict(zip(kept, [0, *kept[:-1]], strict=True))
    following = dict(zip(kept, [*kept[1:], None], strict=True))
    # ArduPlane flies RTL straight home (it does not route around fences), so a return that would
    # cross an obstacle is refused when asked for and avoided (loiter at the end) when chosen.
    home_blocked = guards.hit(LineString([xy[last], (0.0, 0.0)])) if np.any(xy[last] != 0.0) else False
    end = options.end
    if end == "auto":
        end = "land" if ends_at_rest(path) else ("loiter" if home_blocked else "rtl")
    if end == "rtl" and home_blocked:
        raise ConversionError(f"RTL from the end of {path.name!r}'s path flies straight home through an "
                              "obstacle; end with land, loiter or none, or plan the way back")
    loiter_radius = abs((options.loiter_at_visits or Loiter()).radius_m)
    for k in sorted(visits) if options.loiter_at_visits is not None else []:
        if guards.hit(Point(xy[k]).buffer(loiter_radius)):
            raise ConversionError(f"a {loiter_radius} m loiter at plan sample {k} of {path.name!r} would "
                                  "enter an obstacle; use a smaller loiter radius")
    final_loiter = None
    if end == "loiter":
        velocity = np.array([(s.vx, s.vy) for s in path.samples], dtype=float)
        # joined from the goal's waypoint, which the mission flies first
        final_loiter = _end_loiter(xy, velocity, plan.dt, (options.loiter_at_visits or Loiter()).radius_m,
                                   guards, xy[last])
        if final_loiter is None:
            raise ConversionError(
                f"no loiter circle at the end of the path of {path.name!r} keeps clear of the obstacles, "
                "down to the tightest turn the plan flies; plan the way back, or end with land or none "
                "(ArduPlane flies RTL when a mission runs out)")

    height = np.full(len(xy), float(altitude))
    if end == "land" and options.glide_slope_deg > 0:
        # Fly the last stretch down a glide slope so the landing does not start as a dive from
        # mission altitude; distances are along the planned path to the touchdown sample.
        to_go = np.concatenate((np.cumsum(np.hypot(*np.diff(xy[::-1], axis=0).T))[::-1], [0.0]))
        height = np.round(np.minimum(height, to_go * math.tan(math.radians(options.glide_slope_deg))), 1)
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    items: list[MissionItem] = []
    samples: list[int | None] = []

    def add(item: MissionItem, sample: int | None) -> None:
        items.append(item)
        samples.append(sample)

    def where(k: int) -> dict[str, float]:
        return {"lat_deg": _deg7(lat[k]), "lon_deg": _deg7(lon[k])}

    if options.autopilot == "ardupilot":
        add(MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=MAV_FRAME_GLOBAL, lat_deg=_deg7(plan.home.lat),
                        lon_deg=_deg7(plan.home.lon), alt_m=plan.home.alt, hold_time_s=0.0,
                        acceptance_radius_m=0.0, pass_radius_m=0.0, yaw_deg=0.0), None)
    if options.takeoff:
        takeoff_alt = altitude if options.takeoff_altitude_m is None else options.takeoff_altitude_m
        if launch is not None and options.takeoff_altitude_m is None:
            takeoff_alt = min(launch[1], altitude)
        elif launch is not None and abs(options.takeoff_altitude_m - launch[1]) > 0.5:
            # a higher take-off runs further before its first turn than the checked climb-out
            raise ConversionError(f"the plan's take-off for {path.name!r} climbs to {launch[1]:g} m, and "
                                  f"only that climb-out was checked against the obstacles; a take-off "
                                  f"altitude of {options.takeoff_altitude_m:g} m would turn elsewhere: "
                                  "plan again with that take-off altitude ([launch] altitude)")
        # At the climb-out's end: PX4 climbs along the line to it; ArduPlane holds its take-off
        # course whatever the position.
        at = climb_end or 0
        add(MissionItem(command=MAV_CMD_NAV_TAKEOFF, frame=nav_frame, alt_m=takeoff_alt, takeoff_flags=0,
                        pitch_deg=float(options.takeoff_pitch_deg), yaw_deg=0.0, **where(at)), at)
    last_speed: float | None = None
    for k in kept:
        if commanded[k] is not None and commanded[k] != last_speed:
            last_speed = commanded[k]
            add(MissionItem(command=MAV_CMD_DO_CHANGE_SPEED, frame=MAV_FRAME_MISSION, throttle_pct=-1.0,
                            speed_type=options.speed_type, speed_m_s=last_speed), k)
        if k == last and end == "land":
            nav = MissionItem(command=MAV_CMD_NAV_LAND, frame=nav_frame, alt_m=0.0, abort_alt_m=0.0,
                              land_mode=0, yaw_deg=0.0, **where(k))
        elif k == last and final_loiter is not None:
            # The goal itself first: a loiter is joined wherever the circle is met, so without this
            # waypoint the vehicle would be "there" up to a radius short of the goal.
            add(_waypoint(xy, previous[k], k, following[k], speed, height, where(k), plan.dt, visits, guards,
                          options), k)
            (cn, ce), radius = final_loiter
            c_lat, c_lon = frame.point_to_geodetic(cn, ce)
            nav = MissionItem(command=MAV_CMD_NAV_LOITER_UNLIM, frame=nav_frame, alt_m=altitude, yaw_deg=0.0,
                              loiter_radius_m=float(radius), lat_deg=_deg7(c_lat), lon_deg=_deg7(c_lon))
        elif k in visits and options.loiter_at_visits is not None:
            nav = _loiter(options.loiter_at_visits, nav_frame, float(height[k]), where(k))
        else:
            nav = _waypoint(xy, previous[k], k, following[k], speed, height, where(k), plan.dt, visits,
                            guards, options)
        add(nav, k)
    if end == "rtl":
        add(MissionItem(command=MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=MAV_FRAME_MISSION), last)
    raws = tuple(item.to_raw(seq) for seq, item in enumerate(items))
    return ConvertedMission(uav=path.name, items=raws, sample_of_seq=tuple(samples), kept_samples=tuple(kept),
                            frame=frame)


def _waypoint(xy: np.ndarray, before: int, k: int, after: int | None, speed: np.ndarray, height: np.ndarray,
              at: dict[str, float], dt: float, visits: set[int], guards: Guards,
              options: ConvertOptions) -> MissionItem:
    nav_frame = MAV_FRAME_GLOBAL_TERRAIN_ALT_INT if options.terrain else MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    accept = _acceptance(xy, before, k, after, speed[k], dt, k in visits, guards, options)
    return MissionItem(command=MAV_CMD_NAV_WAYPOINT, frame=nav_frame, alt_m=float(height[k]), hold_time_s=0.0,
                       acceptance_radius_m=accept, pass_radius_m=0.0, yaw_deg=0.0, **at)


def plan_to_all_missions(plan: Plan, *, options: ConvertOptions | None = None) -> dict[str, ConvertedMission]:
    return {u.name: plan_to_missions(plan, uav=u.name, options=options) for u in plan.uavs}


def launch_of(plan: Plan, uav: str) -> tuple[int, float] | None:
    """(sample where the climb-out ends, take-off altitude) of `uav`'s planned launch, if it has one
    (planning/launch.py puts it in plan.extra["launch"])."""
    for entry in plan.extra.get("launch", ()):
        if isinstance(entry, dict) and entry.get("uav") == uav:
            steps, altitude = entry.get("steps"), entry.get("altitude_m")
            if isinstance(steps, int) and steps > 0 and isinstance(altitude, int | float) and altitude > 0:
                return steps, float(altitude)
            raise ConversionError(f"the plan's launch entry for {uav!r} needs a whole number of steps > 0 "
                                  f"and an altitude_m > 0, not {entry!r}")
    return None


def ends_at_rest(path: UavPath) -> bool:
    """The path ends landed at a base: it arrives and stops (a goal or final state keeps flying)."""
    if path.arrival_index is None or not path.samples:
        return False
    last = path.samples[-1]
    return math.hypot(last.vx, last.vy) < LANDED_SPEED_M_S


# --- the pieces ----------------------------------------------------------------------------------

def _pick(plan: Plan, uav: str | None) -> UavPath:
    names = [u.name for u in plan.uavs]
    if not plan.uavs:
        raise ConversionError(f"the plan has no paths (status {plan.status!r})")
    if uav is None:
        if len(plan.uavs) > 1:
            raise ConversionError(f"the plan has {len(names)} UAVs ({', '.join(names)}); name one")
        return plan.uavs[0]
    for u in plan.uavs:
        if u.name == uav:
            return u
    raise ConversionError(f"the plan has no UAV {uav!r}; it has {', '.join(names)}")


def _speed_commands(speed: np.ndarray, options: ConvertOptions) -> tuple[list[float | None], set[int]]:
    """Speed to command on the leg to each sample (None: leave as is), and where it changes."""
    commanded: list[float | None] = [None] * len(speed)
    changes: set[int] = set()
    current: float | None = None
    for k in range(1, len(speed)):
        v = float(speed[k])
        if v < options.min_speed_m_s:
            commanded[k] = current
            continue
        if current is None or abs(v - current) > options.speed_change_m_s:
            current = round(v, 1)
            changes.add(k)
        commanded[k] = current
    return commanded, changes


def _acceptance(xy: np.ndarray, prev: int, k: int, nxt: int | None, v: float, dt: float, visited: bool,
                guards: Guards, options: ConvertOptions) -> float:
    """Acceptance radius at sample k, in whole metres as ArduPilot stores it.

    Half a step's travel, so that two consecutive samples are never inside at once; at a planned
    waypoint no more than the planner's Δ. The vehicle turns for the next leg once inside, cutting
    the corner across the triangle (r back along the incoming leg, the waypoint, r along the
    outgoing one); the radius is halved until that triangle clears every obstacle too.
    """
    radius = v * dt / 2
    if visited:
        radius = min(radius, options.waypoint_tolerance_m)
    r = min(255, max(options.min_acceptance_m, int(math.floor(radius))))
    while r > options.min_acceptance_m and nxt is not None and guards:
        if not guards.hit(_corner(xy[prev], xy[k], xy[nxt], r)):
            break
        r = max(options.min_acceptance_m, r // 2)
    return float(r)


def _corner(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> Polygon | LineString:
    into, out = b - a, c - b
    la, lc = float(np.hypot(*into)), float(np.hypot(*out))
    if la == 0.0 or lc == 0.0:
        return LineString([b, b + (1e-9, 0.0)])
    p = b - into / la * min(r, la)
    q = b + out / lc * min(r, lc)
    tri = Polygon([p, b, q])
    return tri if tri.area > 0 else LineString([p, q])


def _loiter(spec: Loiter, frame: int, altitude: float, where: dict[str, float]) -> MissionItem:
    common = {"frame": frame, "alt_m": altitude, "loiter_radius_m": float(spec.radius_m), **where}
    if spec.kind == "turns":
        return MissionItem(command=MAV_CMD_NAV_LOITER_TURNS, turns=float(spec.turns), heading_required=0,
                           xtrack_exit=0.0, **common)
    if spec.kind == "time":
        return MissionItem(command=MAV_CMD_NAV_LOITER_TIME, hold_time_s=float(spec.time_s),
                           heading_required=0, xtrack_exit=0.0, **common)
    return MissionItem(command=MAV_CMD_NAV_LOITER_UNLIM, yaw_deg=0.0, **common)


def _end_loiter(xy: np.ndarray, velocity: np.ndarray, dt: float, radius_m: int, guards: Guards,
                previous: np.ndarray) -> tuple[XY, int] | None:
    """Centre and signed radius (ArduPilot: positive clockwise) of a clear loiter at the path's end.

    First the circle around the last sample; where that enters an obstacle, circles through the
    last sample tangent to the arrival heading (the vehicle turns straight into them: to the right
    clockwise, to the left counter-clockwise), their radius shrinking down to the tightest turn the
    plan itself flies at its end speed (a smaller circle is one the vehicle could not hold). The
    loiter starts at the previous waypoint: the vehicle joins the circle from there, inside the
    convex hull of that point and the circle, which must be clear too.
    """
    end = xy[-1]

    def clear(centre: np.ndarray, r: int) -> bool:
        circle = Point(centre).buffer(abs(r))
        return not guards.hit(circle) and not guards.hit(circle.union(Point(previous)).convex_hull)

    if clear(end, radius_m):
        return (float(end[0]), float(end[1])), radius_m
    moving = [v for v in velocity[::-1] if np.hypot(*v) > 0]
    if not moving:
        return None
    heading = moving[0] / np.hypot(*moving[0])
    right = np.array([-heading[1], heading[0]])  # north/east axes: right of north is east
    # Lateral acceleration the plan demands between samples: |v x dv| / |v| / dt.
    v0, dv = velocity[:-1], np.diff(velocity, axis=0)
    norm = np.hypot(*v0.T)
    lateral = np.abs(v0[:, 0] * dv[:, 1] - v0[:, 1] * dv[:, 0]) / np.where(norm > 0, norm, np.inf) / dt
    if not np.any(lateral > 0):
        return None
    tightest = max(1, math.ceil(float(np.hypot(*moving[0])) ** 2 / float(lateral.max())))
    r = abs(radius_m)
    while r >= tightest:
        for side, sign in ((right, 1), (-right, -1)):
            centre = end + side * r
            if clear(centre, r):
                return (float(centre[0]), float(centre[1])), sign * r
        r -= max(1, r // 8)
    return None


def _deg7(deg: float) -> float:
    return deg_to_e7(deg) / 1e7
