"""A mission as the autopilot will fly it: the track planning.tracking predicts for its waypoints,
and how close that track comes to the plan's true obstacles.

The plan's safety check certifies the straight lines between samples; ArduPlane's L1 guidance
swings wide of every corner. This check runs on what is uploaded (the thinned waypoints with their
acceptance radii and speeds), from where the mission starts flying them: the climb-out's end for a
take-off, the first sample for a vehicle already airborne.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from missions.commands import MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT
from missions.items import RawItem
from planning.geodesy import LocalFrame
from planning.plan import Plan
from planning.tracking import Guidance, Leg, fly

# What the model missed on flights it was not fitted to (real ArduPlane 4.7: p95 14 m, worst 18 m
# off the flown track): the predicted track must keep this far from every true obstacle.
MODEL_ERROR_M = 18.0


@dataclass(frozen=True)
class AsFlown:
    uav: str
    track: np.ndarray  # (n, 2) north, east
    clearance_m: float  # least distance from the predicted track to a true obstacle (inf: none)
    entry: tuple[int, float] | None  # (obstacle index, metres inside) where the track enters one

    def shortfall(self, required: float = MODEL_ERROR_M) -> float:
        """Metres of clearance the predicted track lacks for `required` (an entry counts its depth)."""
        have = -self.entry[1] if self.entry is not None else self.clearance_m
        return max(0.0, required - have)

    def sentence(self) -> str:
        if self.entry is not None:
            index, depth = self.entry
            return (f"As its autopilot's guidance flies it, {self.uav}'s mission would enter obstacle "
                    f"{index} by {depth:.1f} m (L1 tracking swings wide of the plan's corners)")
        if math.isinf(self.clearance_m):
            return f"As its autopilot's guidance flies it, {self.uav}'s mission meets no obstacle"
        return (f"As its autopilot's guidance flies it, {self.uav}'s mission keeps {self.clearance_m:.1f} m "
                f"from every obstacle (the prediction is good to about {MODEL_ERROR_M:g} m)")


def as_flown(plan: Plan, uav: str, mission: Sequence[RawItem], guidance: Guidance | None = None) -> AsFlown:
    """The predicted track of `mission` (items as uploaded, seq order) and its clearance."""
    path = next(p for p in plan.uavs if p.name == uav)
    start, heading, speed, origin = _start(plan, uav)
    legs = mission_legs(plan, mission)
    wx, wy = plan.wind
    if speed is None:
        s0 = path.samples[0]
        speed = float(np.hypot(s0.vx - wx, s0.vy - wy)) or 15.0
    track = fly(legs, start, heading, speed, guidance, origin=origin, wind=plan.wind).points
    clearance, entry = clearance_of(track, [o.polygon for o in plan.obstacles])
    return AsFlown(uav, track, clearance, entry)


def mission_legs(plan: Plan, mission: Sequence[RawItem], from_seq: int = 0) -> list[Leg]:
    """The waypoints of `mission` (items as uploaded, seq order) the autopilot flies after any
    take-off, up to the first loiter, RTL or landing, each with its acceptance radius and the
    airspeed commanded before it; those before item `from_seq` left out (already flown)."""
    frame = LocalFrame(plan.home.lat, plan.home.lon, plan.home.alt)
    legs: list[Leg] = []
    target: float | None = None
    after_takeoff = not any(it.command == MAV_CMD_NAV_TAKEOFF for it in mission)
    for it in mission:
        if it.command == MAV_CMD_NAV_TAKEOFF:
            after_takeoff = True
        elif it.command == MAV_CMD_DO_CHANGE_SPEED and it.param2 > 0:
            target = float(it.param2)
        elif it.command == MAV_CMD_NAV_WAYPOINT and after_takeoff and it.seq > 0:
            if it.seq >= from_seq:
                legs.append(Leg(frame.point_to_local(it.x / 1e7, it.y / 1e7), float(it.param2), target))
                target = None
        elif it.seq > 0 and it.command != MAV_CMD_NAV_WAYPOINT and after_takeoff and legs:
            break  # a loiter, RTL or landing: the prediction ends at the last waypoint before it
    return legs


def _start(plan: Plan, uav: str) -> tuple[tuple[float, float], float, float | None, tuple[float, float]]:
    """(position, heading deg, speed, where the first leg starts) where the waypoints begin."""
    samples = next(p for p in plan.uavs if p.name == uav).samples
    for entry in plan.extra.get("launch", ()):
        if isinstance(entry, dict) and entry.get("uav") == uav:
            end = (float(entry["end"][0]), float(entry["end"][1]))
            at = samples[min(int(entry["steps"]), len(samples) - 1)]
            air = math.hypot(at.vx - plan.wind[0], at.vy - plan.wind[1])
            return end, float(entry["heading_deg"]), air or None, end
    s = samples[0]
    ax, ay = s.vx - plan.wind[0], s.vy - plan.wind[1]  # the nose points along the airspeed
    heading = math.degrees(math.atan2(ay, ax)) if math.hypot(ax, ay) > 0.5 else 0.0
    return (s.x, s.y), heading, math.hypot(ax, ay) or None, (s.x, s.y)


def clearance_of(track: np.ndarray, polygons: Sequence[Sequence[tuple[float, float]]],
                 ) -> tuple[float, tuple[int, float] | None]:
    """(least distance from the track to a polygon, (polygon index, metres inside) of the deepest
    entry or None)."""
    if len(track) < 2 or not polygons:
        return math.inf, None
    line = LineString(track)
    best, entry = math.inf, None
    for i, corners in enumerate(polygons):
        poly = Polygon(corners)
        inside = line.intersection(poly)
        if not inside.is_empty and inside.length > 1e-6:
            # how deep: the farthest predicted point inside from the outline
            depths = [poly.exterior.distance(_point(p)) for p in track if poly.contains(_point(p))]
            depth = max(depths, default=0.0)
            if entry is None or depth > entry[1]:
                entry = (i, depth)
            best = 0.0
        else:
            best = min(best, line.distance(poly))
    return best, entry


def _point(p: np.ndarray) -> Point:
    return Point(float(p[0]), float(p[1]))
