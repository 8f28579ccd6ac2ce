"""Where a vehicle holds when no re-plan is verified in time: a loiter circle clear of every
obstacle that it can fly into at once, or RTL when the way home is clear (pure geometry)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from gcs.contacts import Contact
from planning.fixed_wing import XY, Polygon


@dataclass(frozen=True, kw_only=True)
class Hold:
    kind: str  # "loiter" (DO_REPOSITION to `centre`) | "rtl"
    centre: XY
    ccw: bool  # loiter direction (counter-clockwise seen from above)
    clearance_m: float  # of the circle (or the way home) from the nearest obstacle
    clear: bool  # clearance at least the margin
    why: str


@dataclass(kw_only=True)
class HoldState:
    """A hold of ours in force: the circle (or RTL) flown, the contact it was commanded for, and
    the vehicle time it was commanded or last re-planned from (re-plans from it come no sooner
    than retry_after_s apart)."""

    hold: Hold
    contact: Contact
    last_try_s: float


def _arc(pos: XY, heading: XY, side: float, turn_radius: float, angle: float) -> list[XY]:
    """Points of a turn from `pos` on `heading` by `angle` radians to the right (side 1) or left."""
    hx, hy = heading
    cx, cy = pos[0] - side * hy * turn_radius, pos[1] + side * hx * turn_radius
    a0 = math.atan2(pos[1] - cy, pos[0] - cx)
    n = max(2, math.ceil(angle / 0.2))
    # x north, y east: a right turn (heading growing clockwise) sweeps atan2(y, x) upwards.
    return [(cx + turn_radius * math.cos(a0 + side * angle * i / n),
             cy + turn_radius * math.sin(a0 + side * angle * i / n)) for i in range(n + 1)]


def choose_hold(pos: XY, velocity: XY, polygons: Sequence[Polygon], *, radius: float, margin: float,
                turn_radius: float, ccw: bool = False, home: XY = (0.0, 0.0)) -> Hold:
    """Where to hold. First the circle tangent to the track at `pos` on the side the autopilot
    circles (the vehicle is on it at once and only turns), then circles reached by a hard turn
    (`turn_radius`) and a straight run, behind the vehicle and to its sides, then RTL if the way
    home and the circle there are clear; failing all, the candidate with the most clearance, marked
    not clear. `ccw`: the autopilot can be told to circle counter-clockwise (ArduPlane's
    DO_REPOSITION yaw param), so the tangent circle on the left counts too."""
    polys = [ShapelyPolygon(p) for p in polygons]

    def clearance(geom: object) -> float:
        return min((g.distance(geom) if not g.intersects(geom) else -g.exterior.distance(geom)
                    for g in polys), default=math.inf)

    speed = math.hypot(*velocity)
    hx, hy = (velocity[0] / speed, velocity[1] / speed) if speed > 0.5 else (1.0, 0.0)
    cands: list[tuple[str, XY, bool, object]] = []
    for side in (1.0, -1.0) if ccw else (1.0,):  # right of the track: a clockwise circle
        c = (pos[0] - side * hy * radius, pos[1] + side * hx * radius)
        cands.append(("tangent " + ("right" if side > 0 else "left"), c, side < 0,
                      Point(c).buffer(radius).exterior))

    def after_turn(deg: int, k: float, what: str) -> None:
        """The circle `k` radii on from a hard turn of `deg` (+: right; 0: none), with the way there."""
        side, a = math.copysign(1.0, deg or 1), math.radians(abs(deg))
        arc = _arc(pos, (hx, hy), side, turn_radius, a) if deg else [pos]
        dx, dy = hx * math.cos(a) - side * hy * math.sin(a), hy * math.cos(a) + side * hx * math.sin(a)
        end = arc[-1]
        c = (end[0] + dx * k * radius, end[1] + dy * k * radius)
        way = LineString([*arc, (c[0] - dx * radius, c[1] - dy * radius)])
        cands.append((what, c, False, Point(c).buffer(radius).exterior.union(way)))

    for deg in (90, -90, 135, -135, 180, -180):
        for k in (2.5, 4.0):
            after_turn(deg, k, f"turn {deg:+d} deg")
    # Farther out, for a crowded field: straight on or after a turn, a longer run.
    for deg in (0, 45, -45, 90, -90, 135, -135, 180):
        for k in (6.0, 10.0):
            after_turn(deg, k, f"{'straight on' if not deg else f'turn {deg:+d} deg'}, {k:.0f} radii out")
    scored = [(clearance(g), what, c, turn) for what, c, turn, g in cands]
    good = [s for s in scored if s[0] >= margin]
    if good:
        pick = good[0]
        return Hold(kind="loiter", centre=pick[2], ccw=pick[3], clearance_m=pick[0], clear=True,
                    why=f"a {radius:.0f}-m loiter ({pick[1]}) clear of every obstacle by {pick[0]:.0f} m")
    bx, by = home[0] - pos[0], home[1] - pos[1]
    turn = math.atan2(hx * by - hy * bx, hx * bx + hy * by)  # heading change towards home, + right
    arc = _arc(pos, (hx, hy), math.copysign(1.0, turn), turn_radius, abs(turn))
    way_home = Point(home).buffer(radius).exterior.union(LineString([*arc, home]))
    home_clear = clearance(way_home)
    if home_clear >= margin:
        return Hold(kind="rtl", centre=home, ccw=False, clearance_m=home_clear, clear=True,
                    why=f"no loiter nearby is clear; the straight way home is clear by {home_clear:.0f} m")
    best = max(scored, key=lambda s: s[0])
    return Hold(kind="loiter", centre=best[2], ccw=best[3], clearance_m=best[0], clear=False,
                why=f"no clear hold exists nearby; the best loiter ({best[1]}) comes within "
                    f"{max(best[0], 0.0):.0f} m of an obstacle")
