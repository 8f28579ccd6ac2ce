"""What a vehicle says about itself before a plan is made for it: on the ground or flying, where,
and which way it points; and the problem that follows from it.

A plane on the ground takes off the way it points, so a scenario without a launch heading takes
the vehicle's; a plane already flying is planned from where it is, at its speed, with no
take-off (planning/launch.py plans the climb-out of the first kind).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from gcs.flight.vehicle_events import Heading, Heartbeat, PositionFix, WindEstimate, event_of
from planning.fixed_wing import predict_on_circle
from planning.launch import on_ground
from planning.problem import CALM, Problem, Wind

AIRBORNE_ALT_M = 5.0  # above home: flying, not rolling
HEADING_DISAGREES_DEG = 15.0
START_DISAGREES_M = 50.0
WIND_DISAGREES_MS = 3.0  # between the scenario's wind and the vehicle's estimate (ArduPlane: 7.2 for 8)
WIND_CALM_MS = 1.0  # an estimate below this is taken as calm air
CIRCLING_DPS = 3.0  # turning at least this steadily, a vehicle circles (a lap within 2 minutes)
TURN_SPAN_S = 2.0  # vehicle seconds of track a flying vehicle's turn rate is measured over
TRACK_SPEED_MS = 2.0  # over the ground: slower, its track is not worth the name


@dataclass(frozen=True, kw_only=True)
class VehicleState:
    armed: bool
    lat: float | None = None  # deg
    lon: float | None = None
    relative_alt: float | None = None  # m above home
    vn: float = 0.0  # m/s north
    ve: float = 0.0
    heading_deg: float | None = None  # degrees true, where the nose points
    wind: tuple[float, float] | None = None  # (m/s, degrees true it blows from): ArduPilot's WIND
    turn_rate_dps: float = 0.0  # of its track over the ground, degrees per vehicle second (+: right)
    clock_rate: float = 1.0  # vehicle seconds per wall second (a SITL's speed-up)

    @property
    def airborne(self) -> bool:
        return self.armed and self.relative_alt is not None and self.relative_alt > AIRBORNE_ALT_M


class StateReader:
    """Collects a VehicleState from the messages passing by."""

    def __init__(self) -> None:
        self.armed: bool | None = None
        self.position: tuple[float, float, float, float, float] | None = None  # lat, lon, alt, vn, ve
        self.heading: float | None = None
        self.wind: tuple[float, float] | None = None
        self.fixes: list[tuple[float, float, float]] = []  # (wall s, vehicle s, track deg) while moving

    def feed(self, msg: Any, wall_s: float = 0.0) -> None:
        match event_of(msg):
            case Heartbeat(armed=armed):
                self.armed = armed
            case PositionFix() as fix:
                self.position = (fix.lat, fix.lon, fix.relative_alt_m, fix.vn, fix.ve)
                if self.heading is None and fix.heading_deg is not None:
                    self.heading = fix.heading_deg
                if math.hypot(fix.vn, fix.ve) > TRACK_SPEED_MS:
                    track = math.degrees(math.atan2(fix.ve, fix.vn))
                    self.fixes.append((wall_s, fix.vehicle_time_s, track))
            case Heading(degrees=degrees, from_hud=from_hud):
                # the attitude's yaw wins; the HUD's rounded heading only stands in for it
                if not from_hud or self.heading is None:
                    self.heading = degrees
            case WindEstimate(speed=speed, from_deg=from_deg):
                self.wind = (speed, from_deg)

    @property
    def complete(self) -> bool:
        if self.armed is None or self.position is None or self.heading is None:
            return False
        if not (self.armed and self.position[2] > AIRBORNE_ALT_M):
            return True
        # flying, the wind estimate matters too (ArduPilot streams it as often as the position),
        # and how fast it turns: TURN_SPAN_S of track
        return self.wind is not None and self._span() >= TURN_SPAN_S

    def _span(self) -> float:
        return self.fixes[-1][1] - self.fixes[0][1] if len(self.fixes) > 1 else 0.0

    def _turn_and_rate(self) -> tuple[float, float]:
        if self._span() <= 0:
            return 0.0, 1.0
        turned = 0.0
        for (_, _, a), (_, _, b) in zip(self.fixes, self.fixes[1:], strict=False):
            turned += (b - a + 180.0) % 360.0 - 180.0
        (w0, v0, _), (w1, v1, _) = self.fixes[0], self.fixes[-1]
        rate = (v1 - v0) / (w1 - w0) if w1 - w0 > 0.05 else 1.0
        return turned / (v1 - v0), max(rate, 0.1)

    def state(self) -> VehicleState | None:
        if self.armed is None:
            return None
        lat = lon = alt = None
        vn = ve = 0.0
        if self.position is not None:
            lat, lon, alt, vn, ve = self.position
        turn, rate = self._turn_and_rate()
        return VehicleState(armed=self.armed, lat=lat, lon=lon, relative_alt=alt, vn=vn, ve=ve,
                            heading_deg=self.heading, wind=self.wind, turn_rate_dps=turn, clock_rate=rate)


def read_state(recv: Callable[[float], Any | None], clock: Callable[[], float], *, within_s: float = 3.0,
               on_message: Callable[[Any], None] | None = None) -> VehicleState | None:
    """Listen up to `within_s` for the armed flag, a position fix and a heading (None: not one
    heartbeat heard); what was missing stays None in the state."""
    reader = StateReader()
    end = clock() + within_s
    while not reader.complete and (left := end - clock()) > 0:
        msg = recv(min(left, 0.2))
        if msg is None:
            continue
        reader.feed(msg, clock())
        if on_message is not None:
            on_message(msg)
    return reader.state()


@dataclass(frozen=True, kw_only=True)
class Prepared:
    """The problem as the vehicles found it, and what was learnt on the way (one sentence each)."""

    problem: Problem
    airborne: frozenset[str]  # UAVs planned from their flight: their missions have no take-off
    notes: tuple[str, ...]
    # per UAV planned from its flight: metres it flies per wall second (ground speed x clock rate),
    # so that a latency guessed wrong is known in metres of start
    pace: Mapping[str, float] = dataclasses.field(default_factory=dict)


def with_vehicle_states(problem: Problem, states: Mapping[int, VehicleState | None],
                        to_local: Callable[[float, float], tuple[float, float]], *,
                        wind_given: bool = True, lead_wall_s: float = 0.0,
                        circles: Mapping[int, tuple[float, float]] | None = None,
                        circle_phase_deg: float = 0.0) -> Prepared:
    """Each UAV's start as its vehicle reports it: flying, from where it flies; on the ground,
    with the vehicle's heading when the scenario gives none (and a note where the two disagree,
    or where it does not stand at the scenario's start). A flying vehicle's wind estimate is
    planned with when the scenario has no [wind] (`wind_given`), and compared with it when it has.
    A flying vehicle keeps flying while the plan is made and sent: it is planned from where it
    will be `lead_wall_s` wall seconds on (at its clock rate): round the loiter centre it was put
    on (`circles`, per UAV index), and `circle_phase_deg` further round it, else turning as it
    turns now."""
    uavs = list(problem.uavs)
    airborne: set[str] = set()
    notes: list[str] = []
    pace: dict[str, float] = {}
    wind = problem.wind
    for i, state in states.items():
        if state is None or not state.airborne or state.wind is None:
            continue  # on the ground an estimate is not made from flight
        speed, from_deg = state.wind
        name = problem.uavs[i].name
        said = f"{name}: its vehicle estimates the wind at {speed:.1f} m/s from {from_deg:03.0f} deg"
        if not speed < problem.vehicle.v_max:
            notes.append(f"{said}, not below the planner's v_max {problem.vehicle.v_max:g} m/s; "
                         "not planned with")
            continue
        measured = CALM if speed < WIND_CALM_MS else Wind(speed=round(speed, 1),
                                                          from_deg=round(from_deg, 1) % 360.0)
        if not wind_given and wind == CALM and measured != CALM:
            wind = measured
            notes.append(f"{said}; planned with it (the scenario has no [wind])")
        elif wind_given and math.dist(measured.velocity, problem.wind.velocity) > WIND_DISAGREES_MS:
            notes.append(f"{said}, the scenario says {problem.wind.describe()}; "
                         "planned with the scenario's")
    if wind != problem.wind:
        problem = dataclasses.replace(problem, wind=wind)
    for i, state in states.items():
        u = uavs[i]
        if state is None:
            notes.append(f"{u.name}: its vehicle sent no state, so the scenario's start is planned as given")
            continue
        here = to_local(state.lat, state.lon) if state.lat is not None and state.lon is not None else None
        if state.airborne and here is not None:
            lead_s = lead_wall_s * state.clock_rate
            if circles and i in circles:
                # round the circle the airspeed holds, not the ground speed: in wind that is fast
                # on the downwind side and slow on the upwind one
                r = math.dist(here, circles[i])
                round_s = math.radians(circle_phase_deg) * r / max(math.hypot(state.vn, state.ve), 1.0)
                ahead = predict_on_circle(here, (state.vn, state.ve), circles[i], lead_s + round_s)
                air = math.hypot(state.vn - wind.velocity[0], state.ve - wind.velocity[1])
                start = (ahead[0], ahead[1], *over_ground(ahead[2:], air, wind.velocity))
            else:
                start = predict_turning((here[0], here[1], state.vn, state.ve), state.turn_rate_dps, lead_s)
            uavs[i] = dataclasses.replace(u, start=start)
            airborne.add(u.name)
            speed = math.hypot(state.vn, state.ve)
            if abs(state.turn_rate_dps) < CIRCLING_DPS:  # one circling comes by its start each lap
                pace[u.name] = speed * state.clock_rate
            if circles and i in circles:
                ahead = (f"; planned from ({start[0]:.0f}, {start[1]:.0f}) m on its loiter, where it will be "
                         f"{lead_s + round_s:.0f} s on")
            elif lead_s > 0:
                ahead = (f"; planned from where it will be {lead_s:.0f} s on, ({start[0]:.0f}, "
                         f"{start[1]:.0f}) m, turning {state.turn_rate_dps:+.0f} deg/s as now")
            else:
                ahead = ": planned from there"
            notes.append(f"{u.name}: flying at ({here[0]:.0f}, {here[1]:.0f}) m, {speed:.1f} m/s, "
                         f"{state.relative_alt:.0f} m up{ahead}, with no take-off")
            continue
        if here is not None and math.dist(here, u.start[:2]) > START_DISAGREES_M:
            notes.append(f"{u.name}: its vehicle stands {math.dist(here, u.start[:2]):.0f} m from the "
                         f"scenario's start ({u.start[0]:.0f}, {u.start[1]:.0f}); the plan starts where "
                         "the scenario says")
        if not on_ground(u, problem) or state.heading_deg is None:
            continue
        given = u.heading if u.heading is not None else problem.home.heading
        if given is None:
            uavs[i] = dataclasses.replace(u, heading=round(state.heading_deg, 1) % 360.0)  # 359.97 is 000
            notes.append(f"{u.name}: takes off along its vehicle's heading, {state.heading_deg:03.0f} deg")
        elif abs((state.heading_deg - given + 180.0) % 360.0 - 180.0) > HEADING_DISAGREES_DEG:
            notes.append(f"{u.name}: the scenario's launch heading is {given:03.0f} deg but its vehicle "
                         f"points {state.heading_deg:03.0f} deg; it takes off the way it points, so turn "
                         "it (or leave the heading out of the scenario) before arming")
    return Prepared(problem=dataclasses.replace(problem, uavs=tuple(uavs)),
                    airborne=frozenset(airborne), notes=tuple(notes), pace=pace)


def predict_turning(state: tuple[float, float, float, float], turn_rate_dps: float,
                    seconds: float) -> tuple[float, float, float, float]:
    """(north, east, vn, ve) after `seconds` at constant ground speed and turn rate (+: right):
    a circle for a vehicle circling, a straight line for one that is not."""
    x, y, vn, ve = state
    w = math.radians(turn_rate_dps)
    if seconds <= 0:
        return state
    if abs(w) < 1e-4:
        return (x + vn * seconds, y + ve * seconds, vn, ve)
    a = w * seconds
    c, s = math.cos(a), math.sin(a)
    # the velocity turns by a; the position integrates it: (sin a, 1 - cos a) / w in the velocity's frame
    dn = (vn * s - ve * (1.0 - c)) / w
    de = (ve * s + vn * (1.0 - c)) / w
    return (x + dn, y + de, vn * c - ve * s, ve * c + vn * s)


def over_ground(direction: tuple[float, float], airspeed: float,
                wind: tuple[float, float]) -> tuple[float, float]:
    """The ground velocity along `direction` of a vehicle flying `airspeed` in `wind` (the wind
    triangle; along the wind alone when it is stronger than the airspeed across the track)."""
    n = math.hypot(*direction)
    if n < 1e-9:
        return (wind[0], wind[1])
    tx, ty = direction[0] / n, direction[1] / n
    along = wind[0] * tx + wind[1] * ty
    across = -wind[0] * ty + wind[1] * tx
    speed = along + math.sqrt(max(airspeed * airspeed - across * across, 0.0))
    return (speed * tx, speed * ty)
