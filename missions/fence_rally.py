"""The geofence and rally points that make the autopilot enforce what the planner avoided.

Plain polygons in local metres in, FENCE and RALLY items out: each obstacle an exclusion polygon,
the operating (or search) area an inclusion polygon, every base a rally point and the first one
the fence's breach return point. `plan_fence_and_rally` takes them from a Plan: its true obstacle
polygons (not the planner's enlarged ones: a plan may cut into its margin between samples, never
into the obstacle, so the vehicle never breaches a fence by flying the plan) and, unless given,
the places where its paths end at rest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import shapely
from shapely.geometry import LineString, Point, Polygon

from missions.commands import (
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_CMD_NAV_FENCE_RETURN_POINT,
    MAV_CMD_NAV_RALLY_POINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
)
from missions.convert import ConversionError, ends_at_rest
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionSet, RawItem
from planning.geodesy import LocalFrame, deg_to_e7
from planning.plan import Plan, UavPath
from planning.site import Home

XY = tuple[float, float]


def plan_fence_and_rally(plan: Plan, *, home: Home | LocalFrame, area: Sequence[XY] | None = None,
                         bases: Sequence[XY] | None = None, rally_altitude_m: float = 100.0,
                         return_point: bool = True) -> MissionSet:
    """fence_and_rally for `plan`: its true obstacles, its paths (checked inside the area) and,
    unless `bases` is given, the places where its paths end at rest."""
    if bases is None:
        bases = [(u.samples[-1].x, u.samples[-1].y) for u in plan.uavs if ends_at_rest(u)]
    return fence_and_rally([o.polygon for o in plan.obstacles], home=home, area=area, bases=bases,
                           rally_altitude_m=rally_altitude_m, return_point=return_point, paths=plan.uavs)


def fence_and_rally(polygons: Sequence[Sequence[XY]], *, home: Home | LocalFrame,
                    area: Sequence[XY] | None = None, bases: Sequence[XY] = (),
                    rally_altitude_m: float = 100.0, return_point: bool = True,
                    paths: Sequence[UavPath] = ()) -> MissionSet:
    """Exclusion polygons for `polygons`, an inclusion polygon for `area`, rally points at
    `bases`; ConversionError when one of `paths` or a base leaves the area."""
    frame = home if isinstance(home, LocalFrame) else LocalFrame(home.lat, home.lon, home.alt)
    bases = list(bases)
    fence: list[RawItem] = []

    def polygon_items(corners: Sequence[XY], command: int, what: str) -> None:
        ring = _ring(corners, what)
        lat, lon = frame.to_geodetic([p[0] for p in ring], [p[1] for p in ring])
        for a, b in zip(lat, lon, strict=True):
            fence.append(RawItem(seq=len(fence), frame=MAV_FRAME_GLOBAL, command=command, autocontinue=0,
                                 param1=float(len(ring)), x=deg_to_e7(a), y=deg_to_e7(b),
                                 mission_type=MISSION_TYPE_FENCE))

    if area is not None:
        inclusion = Polygon(_ring(area, "area"))
        for u in paths:
            track = LineString([(s.x, s.y) for s in u.samples]) if len(u.samples) > 1 else None
            if track is not None and not inclusion.buffer(1e-6).covers(track):
                raise ConversionError(f"UAV {u.name!r}'s planned path leaves the inclusion area; the "
                                      "vehicle would breach its fence flying the plan")
        for i, b in enumerate(bases):
            if not inclusion.covers(Point(b)):
                raise ConversionError(f"base {i} at {tuple(b)} lies outside the inclusion area; the vehicle "
                                      "would breach its own fence going home")
        polygon_items(area, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, "area")
    for i, corners in enumerate(polygons):
        polygon_items(corners, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, f"obstacle {i}")
    if return_point and bases and fence:
        a, b = frame.point_to_geodetic(*bases[0])
        fence.append(RawItem(seq=len(fence), frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_FENCE_RETURN_POINT,
                             autocontinue=0, x=deg_to_e7(a), y=deg_to_e7(b), z=0.0,
                             mission_type=MISSION_TYPE_FENCE))
    rally = []
    for k, base in enumerate(bases):
        a, b = frame.point_to_geodetic(*base)
        rally.append(RawItem(seq=k, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, command=MAV_CMD_NAV_RALLY_POINT,
                             autocontinue=0, x=deg_to_e7(a), y=deg_to_e7(b), z=float(rally_altitude_m),
                             mission_type=MISSION_TYPE_RALLY))
    return MissionSet(fence=tuple(fence), rally=tuple(rally))


def operating_area(plan: Plan, *, areas: Sequence[Sequence[XY]] = (), bases: Sequence[XY] = (),
                   margin_m: float = 100.0) -> list[XY]:
    """A 4-corner inclusion fence around everything the plan flies, the given areas and the bases.

    For plans with no operating bounds of their own (a search plan's area cannot be the fence
    itself: the vehicles fly to it from their bases and turn outside it at the ends of lanes). The
    smallest rotated rectangle around the convex hull grown by `margin_m`: every planned sample is
    at least that far inside, and 4 vertices fit any autopilot's fence storage.
    """
    if not (math.isfinite(margin_m) and margin_m > 0):
        raise ConversionError(f"the fence margin must be a positive number of metres, not {margin_m}")
    points = [(s.x, s.y) for u in plan.uavs for s in u.samples]
    points += [(float(p[0]), float(p[1])) for area in areas for p in area]
    points += [(float(b[0]), float(b[1])) for b in bases]
    if not points:
        raise ConversionError("the plan has no paths, areas or bases to put an operating area around")
    grown = shapely.MultiPoint(points).convex_hull.buffer(margin_m)
    box = shapely.minimum_rotated_rectangle(grown)
    corners = [(float(x), float(y)) for x, y in box.exterior.coords[:-1]]
    return corners


def _ring(corners: Sequence[XY], what: str) -> list[XY]:
    pts = [(float(p[0]), float(p[1])) for p in corners]
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts = pts[:-1]
    shape = Polygon(pts) if len(pts) >= 3 else None
    if shape is None or not shape.is_valid or shape.area <= 0:
        raise ConversionError(f"{what}: a fence polygon needs 3 or more corners and must not cross itself")
    return pts
