"""A fixed-wing's take-off in AUTO as the first leg of its plan: a ground roll and a straight climb
along the launch heading, then the planned path from where the climb ends.

A plane takes off the way it points: ArduPlane's NAV_TAKEOFF holds the course it rolled on until
the take-off altitude, whatever the item's position; PX4 climbs along the line to the take-off
item's position, which the mission puts on that same line. So the climb-out is not the planner's
to shape. What it can choose is how high the take-off goes, which sets where the first turn
starts: the highest take-off altitude whose climb-out clears every known obstacle, and from
whose end the rest of the plan is feasible.

Measured on ArduPlane 4.7 SITL with its plane.parm (see LaunchModel's defaults): lift-off after
45-49 m, then 97, 165 and 304 m of ground track in all to 20, 50 and 100 m; under 0.2 m off the
line. Pure: problems in, plans out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Collection
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Point

from planning.plan import Plan, Sample, UavPath
from planning.problem import LaunchModel, Obstacle, Problem, ProblemError, Uav, Vec2

HEADING_STEP_DEG = 5.0  # the headings tried when the given one is blocked, for the refusal's hint
ALTITUDE_TRIES = 8  # take-off altitudes tried between the mission's and the lowest allowed


@dataclass(frozen=True, kw_only=True)
class Launch:
    """One UAV's planned climb-out: the plan's samples 0..steps fly it."""

    uav: str
    heading_deg: float  # degrees true
    altitude: float  # m above home where the take-off ends and the first turn may start
    start: Vec2
    end: Vec2
    steps: int

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)

    def to_dict(self) -> dict[str, object]:
        return {"uav": self.uav, "heading_deg": self.heading_deg, "altitude_m": self.altitude,
                "start": list(self.start), "end": list(self.end),
                "length_m": round(self.length, 1), "steps": self.steps}


def launch_lines(plan: Plan, only: Collection[str] | None = None) -> list[str]:
    """One sentence per planned take-off (of the UAVs named in `only`), for the operator."""
    return [f"{e['uav']}: takes off along {e['heading_deg']:03.0f} deg to {e['altitude_m']:g} m, "
            f"{e['length_m']:.0f} m of climb-out before its first turn"
            for e in plan.extra.get("launch", ())
            if isinstance(e, dict) and (only is None or e["uav"] in only)]


class LaunchError(ProblemError):
    """No take-off along the given heading clears the obstacles; the message says which and what would."""


def on_ground(uav: Uav, problem: Problem) -> bool:
    """Starts slower through the air than the minimum airspeed: at rest, it has to take off first.
    (In wind a plane flying upwind can be slower than that over the ground.)"""
    wn, we = problem.wind.velocity
    return math.hypot(uav.start[2] - wn, uav.start[3] - we) < problem.vehicle.v_min


def heading_of(uav: Uav, problem: Problem) -> float | None:
    return uav.heading if uav.heading is not None else problem.home.heading


def wind_parts(problem: Problem, heading_deg: float) -> tuple[float, float]:
    """(tailwind, crosswind to the right) m/s along a heading."""
    h = math.radians(heading_deg)
    wn, we = problem.wind.velocity
    return wn * math.cos(h) + we * math.sin(h), -wn * math.sin(h) + we * math.cos(h)


def climb_length(problem: Problem, model: LaunchModel, altitude: float, heading_deg: float) -> float:
    return model.length(altitude, wind_parts(problem, heading_deg)[0])


def corridor(problem: Problem, model: LaunchModel, heading_deg: float) -> float:
    """Half-width kept clear either side of the climb-out: its own, and what the wind may drift it."""
    return model.lateral + model.drift(wind_parts(problem, heading_deg)[1])


def _line(problem: Problem, model: LaunchModel, start: Vec2, heading_deg: float,
          altitude: float) -> LineString:
    return climb_out(start, heading_deg, climb_length(problem, model, altitude, heading_deg))


def climb_out(start: Vec2, heading_deg: float, length: float) -> LineString:
    h = math.radians(heading_deg)
    return LineString([start, (start[0] + length * math.cos(h), start[1] + length * math.sin(h))])


def blocking_obstacle(problem: Problem, line: LineString, lateral: float) -> int | None:
    """The first known obstacle whose interior the climb-out (widened by `lateral` and the
    planner's clearance) reaches, or -1 when it leaves the area bounds; None when clear."""
    corridor = line.buffer(lateral + problem.planner.clearance, cap_style="flat")
    for i, o in enumerate(problem.obstacles):
        if o.known and corridor.intersection(o.shape).area > 1e-6:
            return i
    b = problem.bounds
    if b is not None and not all(b.contains(p) for p in line.coords):
        return -1
    return None


def clear_headings(problem: Problem, start: Vec2, altitude: float, model: LaunchModel) -> list[float]:
    """Every HEADING_STEP_DEG heading whose climb-out to `altitude` is clear."""
    return [h for h in np.arange(0.0, 360.0, HEADING_STEP_DEG)
            if blocking_obstacle(problem, _line(problem, model, start, float(h), altitude),
                                 corridor(problem, model, float(h))) is None]


def turn_radius(problem: Problem, model: LaunchModel) -> float:
    """Of the planner's model at the speed the climb-out ends with: where its first turn can go."""
    v = problem.vehicle
    return launch_speed(problem, model) ** 2 / (v.f_max / v.mass)


def launch_speed(problem: Problem, model: LaunchModel) -> float:
    """The climb speed, within the planner's speed limits (inside its M-sided polygon)."""
    v = problem.vehicle
    return min(max(model.climb_speed, v.v_min * 1.02), 0.98 * v.v_max_inner)


def room_to_turn(problem: Problem, line: LineString, heading_deg: float, model: LaunchModel) -> bool:
    """A quarter turn to the left or the right at the model's turn radius from the climb-out's
    end stays clear: the plan from there can at least turn away from what lies ahead."""
    r = turn_radius(problem, model)
    x1, y1 = line.coords[-1]
    h = math.radians(heading_deg)
    fwd, right = (math.cos(h), math.sin(h)), (-math.sin(h), math.cos(h))
    theta = np.linspace(0.0, math.pi / 2, 12)
    for side in (1.0, -1.0):
        pts = [(x1 + r * (math.sin(t) * fwd[0] + side * (1 - math.cos(t)) * right[0]),
                y1 + r * (math.sin(t) * fwd[1] + side * (1 - math.cos(t)) * right[1])) for t in theta]
        if blocking_obstacle(problem, LineString(pts), corridor(problem, model, heading_deg)) is None:
            return True
    return False


def launch_altitudes(problem: Problem, uav: Uav, heading_deg: float, model: LaunchModel) -> list[float]:
    """Take-off altitudes to try, best first: the highest whose climb-out is clear and leaves room
    to turn, then the lowest clear one (the most room). LaunchError when no climb-out is clear."""
    top = problem.vehicle.altitude
    if model.altitude is not None:  # the operator's: only that one
        low = model.altitude
        tries = [low]
    else:
        low = min(model.min_altitude, top)
        tries = sorted({round(float(a), 1) for a in np.linspace(top, low, ALTITUDE_TRIES)}, reverse=True)
    start = (uav.start[0], uav.start[1])
    lines = {a: _line(problem, model, start, heading_deg, a) for a in tries}
    width = corridor(problem, model, heading_deg)
    clear = [a for a in tries if blocking_obstacle(problem, lines[a], width) is None]
    if clear:
        roomy = [a for a in clear if room_to_turn(problem, lines[a], heading_deg, model)]
        return list(dict.fromkeys([*roomy[:1], clear[-1]]))
    hit = blocking_obstacle(problem, lines[low], width)
    what = ("leaves the operating area" if hit == -1 else
            f"crosses {_name(problem.obstacles[hit], hit)}")  # type: ignore[index]
    headings = clear_headings(problem, start, low, model)
    near = sorted(headings, key=lambda h: abs((h - heading_deg + 180.0) % 360.0 - 180.0))[:2]
    hint = (f"headings that clear it: {' or '.join(f'{h:03.0f} deg' for h in near)}" if near
            else "no heading clears it from this start")
    raise LaunchError(f"uav '{uav.name}'.heading",
                      f"the take-off along {heading_deg:03.0f} deg {what} even at the "
                      f"{'given' if model.altitude is not None else 'lowest'} take-off altitude ({low:g} m, "
                      f"{climb_length(problem, model, low, heading_deg):.0f} m of climb-out); {hint}. Turn "
                      "the vehicle (or its runway) before arming, or move its start")


def _name(o: Obstacle, i: int) -> str:
    return f"obstacle '{o.name}'" if o.name else f"obstacle[{i}]"


def make_launch(problem: Problem, uav: Uav, heading_deg: float, altitude: float,
                model: LaunchModel) -> tuple[Launch, Uav]:
    """The launch to `altitude`, and the UAV starting airborne where it ends: along the heading
    over the ground at the climb airspeed (within the planner's speed limits) in the wind."""
    tail, cross = wind_parts(problem, heading_deg)
    air = launch_speed(problem, model)
    speed = tail + math.sqrt(max(air * air - cross * cross, 1.0))  # the wind triangle: ground speed
    start = (uav.start[0], uav.start[1])
    length = climb_length(problem, model, altitude, heading_deg)
    (_, _), end = climb_out(start, heading_deg, length).coords
    dt = problem.planner.dt
    steps = max(1, math.ceil(max(model.duration(altitude), length / speed) / dt - 1e-9))
    h = math.radians(heading_deg)
    airborne = dataclasses.replace(uav, start=(end[0], end[1], speed * math.cos(h), speed * math.sin(h)))
    return Launch(uav=uav.name, heading_deg=heading_deg, altitude=altitude,
                  start=start, end=(float(end[0]), float(end[1])), steps=steps), airborne


def climb_samples(launch: Launch, speed: float, dt: float) -> list[Sample]:
    """Samples 0..steps-1 of the climb-out (the planned path's first sample is its end): at rest,
    then a steady acceleration to `speed`, reaching the end at steps * dt with that speed."""
    total = launch.steps * dt
    length = launch.length
    accel_time, wait = max(2.0 * (total - length / speed), 0.0), 0.0  # >= 0: steps were sized so
    if accel_time > total:  # a short climb-out in a whole number of steps: it waits, then rolls
        accel_time = 2.0 * length / speed
        wait = total - accel_time
    hx, hy = math.cos(math.radians(launch.heading_deg)), math.sin(math.radians(launch.heading_deg))
    out = []
    for k in range(launch.steps):
        t = max(k * dt - wait, 0.0)
        if t < accel_time:
            a = speed / accel_time
            s, v = 0.5 * a * t * t, a * t
        else:
            s, v = 0.5 * speed * accel_time + speed * (t - accel_time), speed
        s = min(s, length)
        out.append(Sample(t=k * dt, x=launch.start[0] + s * hx, y=launch.start[1] + s * hy,
                          vx=v * hx, vy=v * hy))
    return out


def with_climb_out(path: UavPath, launch: Launch, dt: float) -> UavPath:
    """The planned path (from the climb-out's end) behind its climb-out samples."""
    first = path.samples[0]
    speed = math.hypot(first.vx, first.vy)
    shift = launch.steps
    samples = (*climb_samples(launch, speed, dt),
               *(dataclasses.replace(s, t=s.t + shift * dt) for s in path.samples))
    visits = tuple(dataclasses.replace(v, index=v.index + shift) for v in path.visits)
    arrival = None if path.arrival_index is None else path.arrival_index + shift
    return dataclasses.replace(path, samples=samples, visits=visits, arrival_index=arrival)


def launches_needed(problem: Problem) -> list[tuple[int, float]]:
    """(uav index, heading) of every UAV that starts on the ground with a known heading."""
    return [(i, h) for i, u in enumerate(problem.uavs)
            if on_ground(u, problem) and (h := heading_of(u, problem)) is not None]


def plan_with_launch(problem: Problem, solver: Callable[[Problem], Plan],
                     verify: Callable[[Problem, Plan], Plan]) -> Plan:
    """Solve `problem` with every UAV on the ground launched first: the climb-out to the highest
    clear take-off altitude; when the plan from its end is infeasible, once more from the lowest
    clear one. `verify` re-checks the whole plan, climb-out included, against `problem`."""
    needed = launches_needed(problem)
    if not needed:
        return solver(problem)
    model = problem.launch
    options = {i: launch_altitudes(problem, problem.uavs[i], h, model) for i, h in needed}
    _refuse_shared_runway(problem, needed)
    plan: Plan | None = None
    for attempt in range(max(len(a) for a in options.values())):
        uavs = list(problem.uavs)
        launches: dict[str, Launch] = {}
        for i, h in needed:
            altitude = options[i][min(attempt, len(options[i]) - 1)]
            launches[uavs[i].name], uavs[i] = make_launch(problem, uavs[i], h, altitude, model)
        plan = solver(dataclasses.replace(problem, uavs=tuple(uavs)))
        if plan.status.usable and plan.uavs:
            break
    assert plan is not None
    extra = dict(plan.extra)
    extra["launch"] = [launches[n].to_dict() for n in (u.name for u in problem.uavs) if n in launches]
    if not plan.uavs:
        if "infeasible_reason" in extra:
            where = "; ".join(f"{n}'s {la.length:.0f} m along {la.heading_deg:03.0f} deg to {la.altitude:g} m"
                              for n, la in launches.items())
            extra["infeasible_reason"] = (
                f"{extra['infeasible_reason']}, planning from where the take-off's climb-out ends "
                f"({where}); a launch heading with more room, or the vehicle's real turn (vehicle.f_max), "
                "may leave a way")
        return dataclasses.replace(plan, extra=extra)
    paths = tuple(with_climb_out(p, launches[p.name], plan.dt) if p.name in launches else p
                  for p in plan.uavs)
    return verify(problem, dataclasses.replace(plan, uavs=paths, extra=extra))


def _refuse_shared_runway(problem: Problem, needed: list[tuple[int, float]]) -> None:
    """Two take-offs from one place would need one to wait for the other's climb-out, which the
    planner does not sequence yet."""
    sep = max(problem.planner.separation, 1.0)
    for a, (i, _) in enumerate(needed):
        for j, _ in needed[a + 1:]:
            pi, pj = problem.uavs[i].start[:2], problem.uavs[j].start[:2]
            if Point(pi).distance(Point(pj)) < sep:
                raise ProblemError(
                    f"uav[{j}].start", f"'{problem.uavs[j].name}' takes off from where "
                    f"'{problem.uavs[i].name}' does ({pj[0]:.0f}, {pj[1]:.0f}); planned take-offs one "
                    "after another from one runway are not built yet: give each UAV its own start, or "
                    "leave out the launch heading to plan them airborne from there")
