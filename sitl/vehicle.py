"""A fixed-wing point mass that flies missions: the truth the simulator reports and logs.

Flat-earth local frame: x north, y east (metres from home), altitude in metres AMSL. The aircraft
flies at an airspeed between its limits, turns at the rate its bank limit allows
(omega = g tan(phi) / V), climbs and sinks at bounded rates, and follows straight legs between
waypoints with a look-ahead guidance law (like ArduPlane's L1 controller). `step(dt)` advances it by
simulated seconds, so tests drive it directly without any clock.

Mission execution follows ArduPlane: a waypoint is reached inside its acceptance radius (param2, or
`Airframe.waypoint_radius`) or when the aircraft passes the line through it perpendicular to the
leg; DO_ commands between nav commands run when the next nav command is loaded; at the end of the
mission ArduPlane changes to RTL (PX4 holds in a loiter). Starting AUTO on the ground rolls along
the heading, lifts off and takes off towards the first item even without a NAV_TAKEOFF (real
ArduPlane would wait; the demo should fly); a NAV_TAKEOFF climbs straight ahead, as steeply as
the real plane does (tests/real/test_launch.py holds the two together).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import pymap3d

from missions.items import RawItem
from planning.problem import G, bank_turn_rate

CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME = 16, 17, 18, 19
CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_LOITER_TO_ALT = 20, 21, 22, 31
CMD_DO_JUMP, CMD_DO_CHANGE_SPEED = 177, 178
NAV_LAST = 95  # MAV_CMD_NAV_LAST: ids up to this are navigation commands
RELATIVE_FRAMES = (3, 6, 10, 11)
LAND_SLOPE = 0.1  # about 6 degrees
LAND_FLARE_M = 30.0
MODES = {"MANUAL": 0, "AUTO": 10, "RTL": 11, "LOITER": 12, "GUIDED": 15}

MISSION_NO_MISSION, MISSION_NOT_STARTED, MISSION_ACTIVE, MISSION_PAUSED, MISSION_COMPLETE = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class Airframe:
    cruise_airspeed: float = 22.0
    min_airspeed: float = 12.0
    max_airspeed: float = 32.0
    max_bank_deg: float = 45.0
    max_climb: float = 5.0
    # NAV_TAKEOFF climbs at full throttle: ArduPlane 4.7 SITL (plane.parm) climbed about 9 m/s at
    # 25 m/s over the ground, 0.37-0.41 m up per m along; 8 m/s at cruise gives 0.39
    takeoff_climb: float = 8.0
    takeoff_roll_m: float = 45.0  # ground run before lift-off, steadily up to cruise (real: 45-49 m)
    max_sink: float = 4.0
    accel: float = 2.0
    waypoint_radius: float = 30.0
    loiter_radius: float = 60.0
    lookahead: float = 40.0
    rtl_alt_rel: float = 100.0
    takeoff_alt_rel: float = 50.0


@dataclass
class VehicleState:
    """The true state; angles in radians, heading clockwise from north."""

    x: float = 0.0
    y: float = 0.0
    alt: float = 0.0
    heading: float = 0.0
    airspeed: float = 0.0
    climb: float = 0.0
    bank: float = 0.0
    on_ground: bool = True
    armed: bool = False
    mode: str = "MANUAL"
    current_seq: int = 0
    mission_state: int = MISSION_NO_MISSION
    time_s: float = 0.0


@dataclass
class _Target:
    seq: int
    command: int
    x: float
    y: float
    alt: float
    radius: float
    param1: float = 0.0
    ccw: bool = False
    start: tuple[float, float] | None = None
    loiter_time: float = 0.0
    loiter_angle: float = 0.0
    last_bearing: float | None = None


@dataclass
class _Loiter:
    x: float
    y: float
    alt: float
    radius: float
    ccw: bool = False


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Vehicle:
    home: tuple[float, float, float]
    mission: Callable[[], list[RawItem]] = list
    airframe: Airframe = field(default_factory=Airframe)
    first_item: int = 1  # ArduPilot: 0 is home; PX4: 0 is the first item
    end_in_rtl: bool = True
    state: VehicleState = field(default_factory=VehicleState)

    def __post_init__(self) -> None:
        self.state.alt = self.home[2]
        self.state.current_seq = self.first_item if self.first_item else 0
        self._target: _Target | None = None
        self._loiter: _Loiter | None = None
        self._guided: _Loiter | None = None
        self._speed = self.airframe.cruise_airspeed
        self._rolled = 0.0  # m of take-off run so far
        self._jumps: dict[int, int] = {}
        self._events: list[dict] = []
        self.mission_changed()

    # ----- geodesy at the edge -----
    def local_to_global(self, x: float, y: float, alt: float) -> tuple[float, float, float]:
        lat, lon, h = pymap3d.ned2geodetic(x, y, 0.0, self.home[0], self.home[1], 0.0)
        return float(lat), float(lon), alt

    def global_to_local(self, lat: float, lon: float) -> tuple[float, float]:
        n, e, _ = pymap3d.geodetic2ned(lat, lon, 0.0, self.home[0], self.home[1], 0.0)
        return float(n), float(e)

    def position(self) -> tuple[float, float, float]:
        return self.local_to_global(self.state.x, self.state.y, self.state.alt)

    def drain_events(self) -> list[dict]:
        events, self._events = self._events, []
        return events

    def _event(self, name: str, **data: object) -> None:
        self._events.append({"event": name, **data})

    # ----- commands -----
    def arm(self) -> bool:
        if not self.state.armed:
            self.state.armed = True
            self._event("arm", armed=True)
        return True

    def disarm(self, force: bool = False) -> bool:
        if self.state.armed and not self.state.on_ground and not force:
            return False  # refuse to disarm in flight, as ArduPlane does without force
        if self.state.armed:
            self.state.armed = False
            self._event("arm", armed=False, forced=force)
        return True

    def set_mode(self, mode: str) -> bool:
        if mode not in MODES:
            return False
        if mode == "AUTO" and self._mission_len() <= self.first_item:
            return False
        previous = self.state.mode
        self.state.mode = mode
        if mode == "AUTO":
            if self.state.mission_state == MISSION_COMPLETE or self._target is None:
                start = (
                    self.state.current_seq
                    if self.state.mission_state != MISSION_COMPLETE
                    else self.first_item
                )
                self._load(max(start, self.first_item))
            self.state.mission_state = MISSION_ACTIVE if self._target else self.state.mission_state
        elif previous == "AUTO" and self.state.mission_state == MISSION_ACTIVE:
            self.state.mission_state = MISSION_PAUSED
        s = self.state
        if mode == "LOITER":
            self._loiter = _Loiter(s.x, s.y, s.alt, self.airframe.loiter_radius)
        elif mode == "RTL":
            rtl_alt = max(s.alt, self.home[2] + self.airframe.rtl_alt_rel) if not s.on_ground else s.alt
            self._loiter = _Loiter(0.0, 0.0, rtl_alt, self.airframe.loiter_radius)
        elif mode == "GUIDED" and self._guided is None:
            self._guided = _Loiter(s.x, s.y, s.alt, self.airframe.loiter_radius)
        if previous != mode:
            self._event("mode", mode=mode, previous=previous)
        return True

    def set_guided_target(self, lat: float, lon: float, alt: float) -> None:
        x, y = self.global_to_local(lat, lon)
        self._guided = _Loiter(x, y, alt, self.airframe.loiter_radius)

    def set_current(self, seq: int) -> bool:
        if not self.first_item <= seq < self._mission_len():
            if not (seq == 0 and self._mission_len() > self.first_item):
                return False
            seq = self.first_item
        self._jumps.clear()
        self.state.current_seq = seq
        if self.state.mode == "AUTO":
            self._load(seq)
            self.state.mission_state = MISSION_ACTIVE if self._target else MISSION_COMPLETE
        else:
            self._target = None
            if self.state.mission_state == MISSION_COMPLETE:
                self.state.mission_state = MISSION_NOT_STARTED
        self._event("current", seq=seq)
        return True

    def mission_changed(self) -> None:
        """The stored mission was written. Like AP_Mission, the nav command being flown is cached and
        stays the target until reached; only then is the (new) stored list read again."""
        has_items = self._mission_len() > self.first_item
        if self.state.mission_state == MISSION_ACTIVE and self._target is not None:
            return
        if not has_items:
            self.state.mission_state = MISSION_NO_MISSION
        elif self.state.mission_state == MISSION_NO_MISSION:
            self.state.mission_state = MISSION_NOT_STARTED

    def _mission_len(self) -> int:
        return len(self.mission())

    # ----- mission sequencing -----
    def _item_alt(self, item: RawItem) -> float:
        return item.z + self.home[2] if item.frame in RELATIVE_FRAMES else item.z

    def _load(self, seq: int) -> None:
        """Run DO commands from seq on, and make the next nav command the target."""
        items = self.mission()
        guard = 0
        while seq < len(items) and guard < 1000:
            guard += 1
            item = items[seq]
            if item.command == CMD_DO_JUMP:
                done = self._jumps.get(seq, 0)
                repeat = int(item.param2)
                if (repeat < 0 or done < repeat) and self.first_item <= int(item.param1) < len(items):
                    self._jumps[seq] = done + 1
                    seq = int(item.param1)
                else:
                    seq += 1
                continue
            if item.command == CMD_DO_CHANGE_SPEED and item.param2 > 0:
                self._speed = min(max(item.param2, self.airframe.min_airspeed), self.airframe.max_airspeed)
            if item.command <= NAV_LAST:
                self._start_nav(seq, item)
                return
            seq += 1
        self._target = None
        self._mission_complete()

    def _start_nav(self, seq: int, item: RawItem) -> None:
        s, af = self.state, self.airframe
        self.state.current_seq = seq
        if item.command == CMD_RTL:
            self._target = None
            self.set_mode("RTL")
            return
        if item.x == 0 and item.y == 0:
            x, y = s.x, s.y
        else:
            x, y = self.global_to_local(item.x / 1e7, item.y / 1e7)
        alt = self._item_alt(item)
        if item.command == CMD_TAKEOFF and item.frame in RELATIVE_FRAMES:
            alt = item.z + self.home[2]
        radius = af.waypoint_radius
        ccw = False
        if item.command == CMD_WAYPOINT and item.param2 > 0:
            radius = item.param2
        elif item.command in (CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME):
            radius = abs(item.param3) if abs(item.param3) > 1 else af.loiter_radius
            ccw = item.param3 < 0
        elif item.command == CMD_LOITER_TO_ALT:
            radius = abs(item.param2) if abs(item.param2) > 1 else af.loiter_radius
            ccw = item.param2 < 0
        self._target = _Target(
            seq=seq,
            command=item.command,
            x=x,
            y=y,
            alt=alt,
            radius=radius,
            param1=item.param1,
            ccw=ccw,
            start=(s.x, s.y),
        )

    def _reached(self, target: _Target) -> None:
        self._event("item_reached", seq=target.seq)
        self._load(target.seq + 1)

    def _mission_complete(self) -> None:
        self.state.mission_state = MISSION_COMPLETE
        self._event("mission_complete", seq=self.state.current_seq)
        if self.state.mode == "AUTO" and not self.state.on_ground:
            if self.end_in_rtl:
                self.set_mode("RTL")
            else:
                self.set_mode("LOITER")

    # ----- flight -----
    def step(self, dt: float) -> None:
        """Advance by dt simulated seconds (in sub-steps of at most 50 ms)."""
        while dt > 1e-9:
            h = min(dt, 0.05)
            self._step(h)
            dt -= h

    def _step(self, dt: float) -> None:
        s, af = self.state, self.airframe
        s.time_s += dt
        if not s.armed or (s.on_ground and not self._wants_takeoff()):
            s.airspeed = 0.0 if s.on_ground else s.airspeed
            s.climb = 0.0
            if not s.on_ground:
                self._fly(dt, s.heading, s.alt, af.cruise_airspeed)
            return
        if s.on_ground and self._roll(dt):
            return
        course, alt, speed = self._guidance(dt)
        if s.on_ground:
            s.on_ground = False
            self._event("takeoff")
        self._fly(dt, course, alt, speed)
        if s.mode == "AUTO" and self._target is not None:
            self._check_reached(self._target, dt)

    def _roll(self, dt: float) -> bool:
        """The take-off run along the heading, wheels on the ground; True while it lasts."""
        s, af = self.state, self.airframe
        accel = af.cruise_airspeed ** 2 / (2.0 * max(af.takeoff_roll_m, 1e-6))
        s.airspeed = min(s.airspeed + accel * dt, af.cruise_airspeed)
        step = s.airspeed * dt
        s.x += step * math.cos(s.heading)
        s.y += step * math.sin(s.heading)
        self._rolled += step
        return self._rolled < af.takeoff_roll_m

    def _wants_takeoff(self) -> bool:
        return self.state.mode == "AUTO" and self._target is not None

    def _guidance(self, dt: float) -> tuple[float, float, float]:
        s, af = self.state, self.airframe
        if s.mode == "AUTO" and self._target is not None:
            t = self._target
            if t.command in (CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME, CMD_LOITER_TO_ALT):
                return self._circle(_Loiter(t.x, t.y, t.alt, t.radius, t.ccw)), t.alt, self._speed
            if t.command == CMD_TAKEOFF:
                return s.heading, t.alt, self._speed
            if t.command == CMD_LAND:  # a glide slope to the touchdown point, never climbing for it
                slope = t.alt + max(0.0, math.hypot(t.x - s.x, t.y - s.y) - LAND_FLARE_M) * LAND_SLOPE
                return self._track(t), min(max(s.alt, t.alt), slope), self._speed
            return self._track(t), t.alt, self._speed
        if s.mode in ("LOITER", "RTL") and self._loiter is not None:
            lo = self._loiter
            if s.mode == "RTL" and math.hypot(lo.x - s.x, lo.y - s.y) > lo.radius * 1.5:
                return math.atan2(lo.y - s.y, lo.x - s.x), lo.alt, af.cruise_airspeed
            return self._circle(lo), lo.alt, af.cruise_airspeed
        if s.mode == "GUIDED" and self._guided is not None:
            g = self._guided
            if math.hypot(g.x - s.x, g.y - s.y) > g.radius * 1.5:
                return math.atan2(g.y - s.y, g.x - s.x), g.alt, af.cruise_airspeed
            return self._circle(g), g.alt, af.cruise_airspeed
        return s.heading, s.alt, af.cruise_airspeed  # MANUAL: wings level

    def _track(self, t: _Target) -> float:
        """Course towards a look-ahead point on the leg from where the leg started to the target."""
        s = self.state
        sx, sy = t.start if t.start else (s.x, s.y)
        lx, ly = t.x - sx, t.y - sy
        leg = math.hypot(lx, ly)
        if leg < 1.0:
            return math.atan2(t.y - s.y, t.x - s.x)
        ux, uy = lx / leg, ly / leg
        along = (s.x - sx) * ux + (s.y - sy) * uy
        ahead = min(along + self.airframe.lookahead, leg)
        px, py = sx + ux * ahead, sy + uy * ahead
        if math.hypot(px - s.x, py - s.y) < 1.0:
            px, py = t.x, t.y
        return math.atan2(py - s.y, px - s.x)

    def _circle(self, lo: _Loiter) -> float:
        s = self.state
        dx, dy = s.x - lo.x, s.y - lo.y
        dist = math.hypot(dx, dy)
        if dist < 1.0:
            return s.heading
        radial = math.atan2(dy, dx)
        direction = -1.0 if lo.ccw else 1.0
        # Tangent plus a correction that pulls the aircraft onto the circle.
        correction = math.atan2(dist - lo.radius, lo.radius * 0.5)
        return radial + direction * (math.pi / 2 + correction)

    def _fly(self, dt: float, course: float, alt: float, speed: float) -> None:
        s, af = self.state, self.airframe
        speed = min(max(speed, af.min_airspeed), af.max_airspeed)
        if s.airspeed < af.min_airspeed:
            s.airspeed = af.min_airspeed  # launched
        dv = speed - s.airspeed
        s.airspeed += max(-af.accel * dt, min(af.accel * dt, dv))
        max_rate = bank_turn_rate(s.airspeed, af.max_bank_deg)
        error = _wrap(course - s.heading)
        rate = max(-max_rate, min(max_rate, error / max(dt, 1.0)))
        s.heading = _wrap(s.heading + rate * dt)
        s.bank = math.atan(s.airspeed * rate / G)
        taking_off = s.mode == "AUTO" and self._target is not None and self._target.command == CMD_TAKEOFF
        if taking_off:  # full throttle until the altitude, as ArduPlane (not easing in)
            climb = max(0.0, min(af.takeoff_climb, (alt - s.alt) / dt))
        else:
            climb = max(-af.max_sink, min(af.max_climb, (alt - s.alt) / 2.0))
        s.climb = climb
        s.alt = alt if taking_off and climb * dt >= alt - s.alt else s.alt + climb * dt  # on it, exactly
        horizontal = math.sqrt(max(s.airspeed**2 - climb**2, 0.0))
        s.x += horizontal * math.cos(s.heading) * dt
        s.y += horizontal * math.sin(s.heading) * dt

    def _check_reached(self, t: _Target, dt: float) -> None:
        s = self.state
        dist = math.hypot(t.x - s.x, t.y - s.y)
        if t.command == CMD_TAKEOFF:
            if s.alt >= t.alt - 0.01:
                self._reached(t)
        elif t.command == CMD_LAND:
            if s.alt <= self.home[2] + 0.5 and dist < max(t.radius, 50.0):
                self._land()
        elif t.command == CMD_LOITER_UNLIM:
            return
        elif t.command in (CMD_LOITER_TIME, CMD_LOITER_TURNS, CMD_LOITER_TO_ALT):
            if dist > t.radius * 1.3:
                return
            bearing = math.atan2(s.y - t.y, s.x - t.x)
            if t.last_bearing is not None:
                t.loiter_angle += abs(_wrap(bearing - t.last_bearing))
            t.last_bearing = bearing
            t.loiter_time += dt
            done = {
                CMD_LOITER_TIME: t.loiter_time >= t.param1,
                CMD_LOITER_TURNS: t.loiter_angle >= 2 * math.pi * max(t.param1, 0.0),
                CMD_LOITER_TO_ALT: abs(s.alt - t.alt) < 2.0,
            }[t.command]
            if done:
                self._reached(t)
        else:
            passed = False
            if t.start is not None:
                lx, ly = t.x - t.start[0], t.y - t.start[1]
                leg = math.hypot(lx, ly)
                if leg > 1.0:
                    passed = ((s.x - t.x) * lx + (s.y - t.y) * ly) / leg > 0.0
            if dist <= t.radius or passed:
                self._reached(t)

    def _land(self) -> None:
        s = self.state
        s.on_ground = True
        s.airspeed = 0.0
        s.climb = 0.0
        s.alt = self.home[2]
        self._rolled = 0.0
        self._event("landed", seq=self._target.seq if self._target else s.current_seq)
        target = self._target
        self._target = None
        if target is not None:
            self._event("item_reached", seq=target.seq)
        self.state.mission_state = MISSION_COMPLETE
        self._event("mission_complete", seq=s.current_seq)
        self.state.armed = False
        self._event("arm", armed=False)
