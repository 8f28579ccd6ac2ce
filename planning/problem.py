"""What the planners are asked: vehicle limits, UAVs, waypoints, obstacles, settings.

Pure data in local metres (x north, y east of `home`), validated on construction so that a
planner never sees a half-valid problem. Every error names the field it is about.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from shapely.geometry import Point, Polygon

from planning.site import Bounds, Home, ProblemError, finite

Vec2 = tuple[float, float]
State = tuple[float, float, float, float]  # x, y, vx, vy

COSTS = ("fuel", "time", "mixed")
ORDERS = ("free", "fixed")
CORNER_CUTTING = ("inter_sample", "margin")
OBSTACLE_KINDS = ("obstacle", "no_fly")


G = 9.80665  # m/s^2, standard gravity


def bank_turn_rate(airspeed: float, bank_deg: float) -> float:
    """rad/s of a level turn at `bank_deg`: g tan(bank) / v (every bank-limited turn uses this)."""
    return G * math.tan(math.radians(bank_deg)) / airspeed


def bank_turn_radius(speed: float, bank_deg: float) -> float:
    """m of a level turn at `bank_deg`: v^2 / (g tan(bank))."""
    return speed * speed / (G * math.tan(math.radians(bank_deg)))

MAX_POLYGON_SIDES = 64  # M in (3.54)-(3.55); cos(pi / 64) = 0.9988
# The local frame is flat (north, east of home): beyond this its error and the models' sizes grow
# past use, and a fixed-wing UAV is no faster than sound.
MAX_FROM_HOME_M = 100_000.0
MAX_SPEED = 340.0
MAX_ACCELERATION = 1000.0  # m/s^2, about 100 g: f_max / mass beyond it is a typo, not an airframe


def _is_number(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)


def check_heading(name: str, value: object) -> float:
    """Degrees true, 0 (north) to below 360."""
    v = finite(name, value)
    if not 0.0 <= v < 360.0:
        raise ProblemError(name, "must be a heading in degrees true, from 0 (north) to below 360")
    return v


def _positive(name: str, value: object) -> float:
    v = finite(name, value)
    if v <= 0:
        raise ProblemError(name, "must be a positive number")
    return v


def _vector(name: str, value: object, n: int) -> tuple[float, ...]:
    """A position (x, y) or a state (x, y, vx, vy), within MAX_FROM_HOME_M and MAX_SPEED."""
    if not isinstance(value, tuple | list) or len(value) != n:
        raise ProblemError(name, f"must be a list of {n} numbers")
    out = tuple(finite(f"{name}[{i}]", v) for i, v in enumerate(value))
    for i, v in enumerate(out):
        limit, what = (MAX_FROM_HOME_M, "m from home") if i < 2 else (MAX_SPEED, "m/s")
        if abs(v) > limit:
            raise ProblemError(f"{name}[{i}]", f"{v:g} is beyond {limit:g} {what}: plans are made in a flat "
                               f"frame around home, for a vehicle no faster than {MAX_SPEED:g} m/s")
    return out


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """Point-mass limits (thesis ch. 3 values as defaults)."""

    mass: float = 2.8  # kg
    v_max: float = 20.0  # m/s
    v_min: float = 5.0  # m/s, stall margin while airborne (0 allowed)
    f_max: float = 1.5  # N
    polygon_sides: int = 10  # M in (3.54)-(3.55)
    altitude: float = 100.0  # m above home, for mission items

    def __post_init__(self) -> None:
        _positive("vehicle.mass", self.mass)
        _positive("vehicle.v_max", self.v_max)
        _positive("vehicle.f_max", self.f_max)
        if self.v_max > MAX_SPEED:
            raise ProblemError("vehicle.v_max", f"must be at most {MAX_SPEED:g} m/s (the speed of sound)")
        accel = self.f_max / self.mass
        if not accel <= MAX_ACCELERATION:
            raise ProblemError("vehicle.f_max", f"f_max / mass = {accel:.3g} m/s^2 is beyond "
                               f"{MAX_ACCELERATION:g} m/s^2 (about 100 g); check f_max and mass")
        if finite("vehicle.v_min", self.v_min) < 0 or self.v_min >= self.v_max:
            raise ProblemError("vehicle.v_min", "must be >= 0 and below v_max")
        if isinstance(self.polygon_sides, bool) or not isinstance(self.polygon_sides, int) \
                or not 4 <= self.polygon_sides <= MAX_POLYGON_SIDES:
            raise ProblemError("vehicle.polygon_sides", f"must be an integer from 4 to {MAX_POLYGON_SIDES} "
                               "(64 sides are within 0.12 % of the circle; more only grow the model)")
        if finite("vehicle.altitude", self.altitude) <= 0:
            # the mission flies this far above home: at or below it is into the ground
            raise ProblemError("vehicle.altitude", "must be above 0 m (metres above home); at or below "
                               "home the mission would fly into the ground")

    @property
    def v_max_outer(self) -> float:
        """Largest speed the M-sided polygon admits (its corners)."""
        return self.v_max / math.cos(math.pi / self.polygon_sides)

    @property
    def v_max_inner(self) -> float:
        """v_max times cos(pi / M): a speed the M-sided polygon holds in every direction."""
        return self.v_max * math.cos(math.pi / self.polygon_sides)

    def bank_deg(self, force: float | None = None) -> float:
        """Bank of a level turn with `force` (default f_max) sideways: tan(bank) = a / g."""
        return math.degrees(math.atan((self.f_max if force is None else force) / self.mass / G))

    def force_for_bank(self, bank_deg: float) -> float:
        return self.mass * G * math.tan(math.radians(bank_deg))  # the force bank_turn_rate turns with

    @property
    def a_max_outer(self) -> float:
        """Largest acceleration the M-sided force polygon admits."""
        return self.f_max / math.cos(math.pi / self.polygon_sides) / self.mass


@dataclass(frozen=True, kw_only=True)
class Wind:
    """A steady wind (scenario [wind]): the air mass moves, and the vehicle's speed limits hold for
    its airspeed, so its ground velocity is airspeed plus this."""

    speed: float = 0.0  # m/s
    from_deg: float = 0.0  # degrees true it blows from, as forecasts and ArduPilot's WIND give it

    def __post_init__(self) -> None:
        if finite("wind.speed", self.speed) < 0:
            raise ProblemError("wind.speed", "must be a number of m/s >= 0")
        if self.speed > MAX_SPEED:
            raise ProblemError("wind.speed", f"must be at most {MAX_SPEED:g} m/s")
        check_heading("wind.from_deg", self.from_deg)

    @property
    def velocity(self) -> Vec2:
        """(north, east) m/s the air moves: towards from_deg + 180."""
        a = math.radians(self.from_deg)
        return (-self.speed * math.cos(a), -self.speed * math.sin(a))

    @classmethod
    def from_velocity(cls, velocity: Vec2) -> Wind:
        return cls(speed=math.hypot(*velocity),
                   from_deg=math.degrees(math.atan2(-velocity[1], -velocity[0])) % 360.0)

    def describe(self) -> str:
        if self.speed < 0.05:
            return "calm air"
        return f"{round(self.speed, 1):g} m/s from {self.from_deg:03.0f} deg"


CALM = Wind()


@dataclass(frozen=True, kw_only=True)
class LaunchModel:
    """How far and how long a fixed-wing's take-off runs before it can turn (scenario [launch]);
    planning/launch.py plans with it. Defaults as measured on ArduPlane 4.7 SITL (plane.parm)."""

    ground_roll: float = 55.0  # m from standstill to lift-off (measured 45-49)
    climb_gradient: float = 0.36  # m climbed per m of ground track, tan 20 deg (measured 0.37-0.41)
    climb_speed: float = 22.0  # m/s over the ground while climbing (measured about 25)
    roll_time: float = 3.0  # s from standstill to lift-off (measured 3)
    min_altitude: float = 20.0  # m above home: the lowest take-off altitude the planner may choose
    lateral: float = 5.0  # m either side of the line kept clear (measured under 0.2)
    altitude: float | None = None  # m above home the take-off climbs to; None: the planner chooses
    # Seconds of tailwind the climb-out lengthens by, and of crosswind it drifts sideways by:
    # measured 3.3 s and 3.4 s (ArduPlane 4.7 to 60 m: 213 m calm, 239 m with 8 m/s behind, 158 m
    # into it, 27 m off its line in 8 m/s across); twice that, since a climb-out planned too long
    # costs a straight stretch and one too short puts its waypoint behind the plane.
    wind_s: float = 7.0

    def __post_init__(self) -> None:
        for name in ("ground_roll", "lateral", "wind_s"):
            value = getattr(self, name)
            if not _is_number(value) or value < 0:
                raise ProblemError(f"launch.{name}", "must be a number of metres >= 0")
        for name in ("climb_gradient", "climb_speed", "min_altitude"):
            value = getattr(self, name)
            if not _is_number(value) or value <= 0:
                raise ProblemError(f"launch.{name}", "must be a positive number")
        if self.altitude is not None and (not _is_number(self.altitude) or self.altitude <= 0):
            raise ProblemError("launch.altitude", "must be a positive number of metres above home")
        if not _is_number(self.roll_time) or self.roll_time < 0:
            raise ProblemError("launch.roll_time", "must be a number of seconds >= 0")
        if self.climb_gradient > 1.0:
            raise ProblemError("launch.climb_gradient", "must be at most 1 (a 45 degree climb); a "
                               "fixed-wing climbs along a gentler line")

    def length(self, altitude: float, tailwind: float = 0.0) -> float:
        """Ground track from standstill to the take-off altitude, with `tailwind` m/s behind (a
        headwind shortens it, which is not counted: the plane then flies on straight)."""
        return self.ground_roll + altitude / self.climb_gradient + max(0.0, tailwind) * self.wind_s

    def drift(self, crosswind: float) -> float:
        """How far the climb-out may be blown off its line, either way."""
        return abs(crosswind) * self.wind_s

    def duration(self, altitude: float) -> float:
        return self.roll_time + altitude / self.climb_gradient / self.climb_speed


@dataclass(frozen=True, kw_only=True)
class Uav:
    name: str
    start: State
    final: State | None = None  # full state to reach (at the last step for fuel cost)
    goal: Vec2 | None = None  # position to reach (as early as possible for time cost)
    base: Vec2 | None = None  # return here, land and stay (6.19-6.20)
    # degrees true it takes off along, when it starts on the ground (None: the home's heading)
    heading: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ProblemError("uav.name", "must be a non-empty string")
        n = f"uav '{self.name}'"
        if self.heading is not None:
            object.__setattr__(self, "heading", check_heading(f"{n}.heading", self.heading))
        object.__setattr__(self, "start", _vector(f"{n}.start", self.start, 4))
        if self.final is not None:
            object.__setattr__(self, "final", _vector(f"{n}.final", self.final, 4))
        if self.goal is not None:
            object.__setattr__(self, "goal", _vector(f"{n}.goal", self.goal, 2))
        if self.base is not None:
            object.__setattr__(self, "base", _vector(f"{n}.base", self.base, 2))
        if sum(v is not None for v in (self.final, self.goal, self.base)) > 1:
            raise ProblemError(f"{n}", "give at most one of final, goal and base")

    @property
    def target(self) -> Vec2 | None:
        """Where the UAV must end up, if anywhere."""
        if self.base is not None:
            return self.base
        if self.goal is not None:
            return self.goal
        if self.final is not None:
            return (self.final[0], self.final[1])
        return None

    def lands(self, v_min: float) -> bool:
        """Ends at rest: at a base, or in a final state slower than v_min (the landing phase, 6.23)."""
        if self.base is not None:
            return True
        return self.final is not None and math.hypot(self.final[2], self.final[3]) < v_min


@dataclass(frozen=True, kw_only=True)
class Waypoint:
    at: Vec2
    tolerance: float | None = None  # Δ, m; None = the planner's waypoint_tolerance
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "at", _vector("waypoint.at", self.at, 2))
        if self.tolerance is not None and finite("waypoint.tolerance", self.tolerance) < 0:
            raise ProblemError("waypoint.tolerance", "must be >= 0")


@dataclass(frozen=True, kw_only=True)
class Obstacle:
    """A polygon the vehicle must not enter. Non-convex polygons are allowed (the MILP splits them)."""

    polygon: tuple[Vec2, ...]
    known: bool = True  # False: only radar reveals it, the a-priori planner ignores it
    kind: str = "obstacle"  # "obstacle" | "no_fly" (same constraint, different meaning for fences)
    name: str = ""

    def __post_init__(self) -> None:
        pts = tuple(_vector(f"obstacle.polygon[{i}]", p, 2) for i, p in enumerate(self.polygon))
        if len(pts) >= 2 and pts[0] == pts[-1]:
            pts = pts[:-1]
        if len(pts) < 3:
            raise ProblemError("obstacle.polygon", "needs at least 3 corners")
        shape = Polygon(pts)
        if not shape.is_valid or shape.area <= 0:
            raise ProblemError("obstacle.polygon", "must be a simple polygon (not self-intersecting)")
        if not shape.exterior.is_ccw:
            pts = tuple(reversed(pts))
        object.__setattr__(self, "polygon", pts)
        if self.kind not in OBSTACLE_KINDS:
            raise ProblemError("obstacle.kind", f"must be one of {', '.join(OBSTACLE_KINDS)}")
        if not isinstance(self.known, bool):
            raise ProblemError("obstacle.known", "must be true or false")

    @property
    def shape(self) -> Polygon:
        return Polygon(self.polygon)

    @classmethod
    def square(cls, center: Vec2, half_size: float, **kw: object) -> Obstacle:
        cx, cy = center
        h = half_size
        return cls(polygon=((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)), **kw)


@dataclass(frozen=True, kw_only=True)
class PlannerSettings:
    dt: float = 3.0  # s
    horizon: float | None = None  # s; None: sized from the route length (thesis 6.25)
    cost: str = "fuel"  # "fuel" | "time" | "mixed"
    fuel_weight: float = 1.0  # mixed: J = fuel_weight * sum|f| + time_weight * t_arrival
    time_weight: float = 1.0
    waypoint_tolerance: float = 5.0  # Δ, m
    time_limit: float = 60.0  # s of solver time
    mip_gap: float = 0.01  # relative gap at which a plan counts as optimal
    order: str = "free"  # waypoint visiting order: "free" | "fixed" (6.24)
    corner_cutting: str = "inter_sample"  # "inter_sample" (shared free side) | "margin" (3.66)
    separation: float = 20.0  # m between UAVs, per axis (6.1)
    clearance: float = 0.0  # m kept from every obstacle on top of any margin: wingspan, tracking error
    takeoff_steps: int = 3  # steps at v_min = 0 after a start below v_min (6.21)
    landing_steps: int = 3  # steps at v_min = 0 before landing at a base or slow final state (6.23)
    horizon_factor: float = 1.3  # Γ in (6.25)

    def __post_init__(self) -> None:
        _positive("planner.dt", self.dt)
        if self.horizon is not None and _positive("planner.horizon", self.horizon) < self.dt:
            raise ProblemError("planner.horizon", "must be at least one step (dt)")
        if self.cost not in COSTS:
            raise ProblemError("planner.cost", f"must be one of {', '.join(COSTS)}")
        if finite("planner.fuel_weight", self.fuel_weight) < 0:
            raise ProblemError("planner.fuel_weight", "must be >= 0")
        if finite("planner.time_weight", self.time_weight) < 0:
            raise ProblemError("planner.time_weight", "must be >= 0")
        if finite("planner.waypoint_tolerance", self.waypoint_tolerance) < 0:
            raise ProblemError("planner.waypoint_tolerance", "must be >= 0")
        _positive("planner.time_limit", self.time_limit)
        if not 0 <= finite("planner.mip_gap", self.mip_gap) < 1:
            raise ProblemError("planner.mip_gap", "must be in [0, 1)")
        if self.order not in ORDERS:
            raise ProblemError("planner.order", f"must be one of {', '.join(ORDERS)}")
        if self.corner_cutting not in CORNER_CUTTING:
            raise ProblemError("planner.corner_cutting", f"must be one of {', '.join(CORNER_CUTTING)}")
        if finite("planner.separation", self.separation) < 0:
            raise ProblemError("planner.separation", "must be >= 0")
        if finite("planner.clearance", self.clearance) < 0:
            raise ProblemError("planner.clearance", "must be >= 0")
        for f in ("takeoff_steps", "landing_steps"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ProblemError(f"planner.{f}", "must be an integer >= 0")
        if finite("planner.horizon_factor", self.horizon_factor) < 1:
            raise ProblemError("planner.horizon_factor", "must be >= 1")


@dataclass(frozen=True, kw_only=True)
class Problem:
    home: Home
    vehicle: Vehicle = field(default_factory=Vehicle)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    uavs: tuple[Uav, ...]
    waypoints: tuple[Waypoint, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    bounds: Bounds | None = None
    launch: LaunchModel = field(default_factory=LaunchModel)
    wind: Wind = CALM

    def __post_init__(self) -> None:
        if self.wind.speed >= self.vehicle.v_max:
            raise ProblemError("wind.speed", f"{self.wind.speed:g} m/s is not below vehicle.v_max "
                               f"{self.vehicle.v_max:g} m/s: the vehicle could not fly into it")
        if self.home.heading is not None:
            check_heading("home.heading", self.home.heading)
        object.__setattr__(self, "uavs", tuple(self.uavs))
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not self.uavs:
            raise ProblemError("uav", "at least one UAV is needed")
        names = [u.name for u in self.uavs]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise ProblemError(f"uav[{i}].name", f"'{n}' is used twice")
        if self.bounds is not None:
            for i, u in enumerate(self.uavs):
                if not self.bounds.contains(u.start[:2]):
                    raise ProblemError(f"uav[{i}].start", "lies outside the area bounds")
            for i, w in enumerate(self.waypoints):
                if not self.bounds.contains(w.at):
                    raise ProblemError(f"waypoint[{i}].at", "lies outside the area bounds")

    @property
    def ground_speed_max(self) -> float:
        """Fastest the vehicle moves over the ground: its polygon's top airspeed with the wind behind."""
        return self.vehicle.v_max_outer + self.wind.speed

    def check_starts_apart(self) -> None:
        """ProblemError if two UAVs start inside each other's separation: that breaks it at step 0,
        so no trajectory plan can be safe, and it is refused with both names rather than planned
        as an unsafe plan. (Search patterns from a shared base hold to stagger their departures.)"""
        d = self.planner.separation
        for i, u in enumerate(self.uavs):
            for j, other in enumerate(self.uavs[:i]):
                dx, dy = abs(u.start[0] - other.start[0]), abs(u.start[1] - other.start[1])
                if d > 0 and max(dx, dy) < d:
                    raise ProblemError(
                        f"uav[{i}].start",
                        f"is {math.hypot(dx, dy):.1f} m from the start of {other.name!r} (uav[{j}]), inside "
                        f"the planner's separation of {d:g} m: two UAVs cannot start there together; give "
                        f"each its own start, at least {d:g} m apart north or east")

    def tolerance(self, waypoint: Waypoint) -> float:
        return self.planner.waypoint_tolerance if waypoint.tolerance is None else waypoint.tolerance

    @property
    def known_obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.known)

    def obstacle_containing(self, p: Vec2, *, known_only: bool = True) -> int | None:
        """Index of the first obstacle whose interior holds p, if any."""
        pt = Point(p)
        for i, o in enumerate(self.obstacles):
            if (o.known or not known_only) and o.shape.contains(pt):
                return i
        return None
