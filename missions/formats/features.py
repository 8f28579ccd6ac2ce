"""What a map shows of a plan and its missions, as format-neutral features in WGS84.

GeoJSON and KML export both draw these: the planned paths, each UAV's mission items and route,
obstacles (true and as the planner enlarged them), the search or operating area, the geofence and
the rally points. Coordinates are (lon, lat[, alt]); rings are closed and counter-clockwise, as
RFC 7946 and KML ask. Altitudes are AMSL = home altitude + relative altitude; items in a terrain
frame have no absolute altitude and are drawn with alt_mode "terrain".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from missions.commands import (
    GLOBAL_FRAMES,
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_CMD_NAV_FENCE_RETURN_POINT,
    NAV_TO_POSITION,
    command_name,
)
from missions.items import MissionItem, MissionSet, RawItem
from planning.geodesy import LocalFrame
from planning.plan import Plan
from planning.site import Home

ABSOLUTE_FRAMES = frozenset({0, 5})
RELATIVE_FRAMES = frozenset({3, 6})
TERRAIN_FRAMES = frozenset({10, 11})
_POLYGON_VERTEX = (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)

Coord = tuple[float, ...]


@dataclass(frozen=True, kw_only=True)
class Feature:
    kind: str  # path | route | mission_item | obstacle | obstacle_margin | area | fence_* | rally
    name: str
    geometry: str  # Point | LineString | Polygon
    coordinates: Any  # Point: Coord; LineString: [Coord]; Polygon: [ring [Coord]]
    alt_mode: str = "absolute"  # absolute (AMSL) | terrain (above ground) | ground (clamped)
    properties: dict[str, Any] = field(default_factory=dict)


def collect(*, home: Home, plan: Plan | None = None, missions: Mapping[str, MissionSet] | None = None,
            sample_maps: Mapping[str, Sequence[int | None]] | None = None,
            search_area: Sequence[tuple[float, float]] | None = None) -> list[Feature]:
    """Every feature of a plan and its missions (missions keyed by UAV name)."""
    frame = LocalFrame(home.lat, home.lon, home.alt)
    out: list[Feature] = []
    if plan is not None:
        for u in plan.uavs:
            if len(u.samples) < 2:
                continue
            lat, lon = frame.to_geodetic([s.x for s in u.samples], [s.y for s in u.samples])
            alt = home.alt + plan.altitude
            out.append(Feature(kind="path", name=f"{u.name} planned path", geometry="LineString",
                               coordinates=[(_deg(b), _deg(a), alt) for a, b in zip(lat, lon, strict=True)],
                               properties={"uav": u.name, "dt_s": plan.dt, "samples": len(u.samples),
                                           "status": plan.status}))
        for i, o in enumerate(plan.obstacles):
            out.append(_local_polygon(frame, o.polygon, kind="obstacle", name=f"obstacle {i}"))
            if tuple(map(tuple, o.planned_polygon)) != tuple(map(tuple, o.polygon)):
                out.append(_local_polygon(frame, o.planned_polygon, kind="obstacle_margin",
                                          name=f"obstacle {i} as planned (with margin)"))
    if search_area is not None:
        out.append(_local_polygon(frame, search_area, kind="area", name="search area"))
    for uav, ms in (missions or {}).items():
        samples = (sample_maps or {}).get(uav)
        out.extend(_mission_features(home, uav, ms.mission, samples))
        out.extend(_fence_features(uav, ms.fence))
        for item in ms.rally:
            out.append(Feature(kind="rally", name=f"{uav} rally point {item.seq}", geometry="Point",
                               coordinates=_coord(home, item), alt_mode=_alt_mode(item.frame),
                               properties={"uav": uav, "seq": item.seq, "alt_m": item.z,
                                           "frame": item.frame}))
    return out


def ccw_ring(lonlat: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Closed ring, counter-clockwise in (lon, lat) as RFC 7946 asks for exterior rings."""
    ring = orient(Polygon(lonlat), sign=1.0).exterior.coords
    return [(float(x), float(y)) for x, y in ring]


def _local_polygon(frame: LocalFrame, corners: Sequence[Sequence[float]], *, kind: str, name: str) -> Feature:
    lat, lon = frame.to_geodetic([p[0] for p in corners], [p[1] for p in corners])
    ring = ccw_ring([(_deg(b), _deg(a)) for a, b in zip(lat, lon, strict=True)])
    return Feature(kind=kind, name=name, geometry="Polygon", coordinates=[ring], alt_mode="ground")


def _deg(value: float) -> float:
    """Degrees to 1e-7 (1 cm), MISSION_ITEM_INT's resolution: more digits only inflate the file."""
    return round(float(value), 7)


def _alt_mode(frame: int) -> str:
    return "terrain" if frame in TERRAIN_FRAMES else "absolute"


def _coord(home: Home, item: RawItem) -> Coord:
    lon, lat = item.lon_deg, item.lat_deg
    if item.frame in RELATIVE_FRAMES:
        return (lon, lat, home.alt + item.z)
    return (lon, lat, item.z)  # AMSL, or above terrain (alt_mode says which)


def _mission_features(home: Home, uav: str, items: Sequence[RawItem],
                      samples: Sequence[int | None] | None) -> list[Feature]:
    out: list[Feature] = []
    route: list[Coord] = []
    route_terrain = False
    for item in items:
        if item.frame not in GLOBAL_FRAMES or (item.x == 0 and item.y == 0):
            continue
        props: dict[str, Any] = {"uav": uav, "seq": item.seq, "command": item.command,
                                 "command_name": command_name(item.command), "frame": item.frame}
        named = MissionItem.from_raw(item)
        props.update({k: v for k, v in vars(named).items()
                      if v is not None and k not in ("command", "frame", "lat_deg", "lon_deg", "current")})
        if samples is not None and item.seq < len(samples):
            props["plan_sample"] = samples[item.seq]
        coord = _coord(home, item)
        out.append(Feature(kind="mission_item", name=f"{uav} #{item.seq} {command_name(item.command)}",
                           geometry="Point", coordinates=coord, alt_mode=_alt_mode(item.frame),
                           properties=props))
        if item.command in NAV_TO_POSITION:
            route.append(coord)
            route_terrain |= item.frame in TERRAIN_FRAMES
    if len(route) >= 2:
        out.append(Feature(kind="route", name=f"{uav} mission route", geometry="LineString",
                           coordinates=route,
                           alt_mode="terrain" if route_terrain else "absolute",
                           properties={"uav": uav, "items": len(items)}))
    return out


def _fence_features(uav: str, fence: Sequence[RawItem]) -> list[Feature]:
    out: list[Feature] = []
    k = 0
    while k < len(fence):
        item = fence[k]
        if item.command in _POLYGON_VERTEX:
            count = max(int(item.param1), 1)
            vertices = fence[k:k + count]
            inclusion = item.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            if len(vertices) >= 3:
                out.append(Feature(
                    kind="fence_inclusion" if inclusion else "fence_exclusion",
                    name=f"{uav} fence {'inclusion' if inclusion else 'exclusion'} polygon at item {k}",
                    geometry="Polygon", coordinates=[ccw_ring([(v.lon_deg, v.lat_deg) for v in vertices])],
                    alt_mode="ground", properties={"uav": uav, "first_seq": k, "vertices": count}))
            k += count
            continue
        if item.command in (MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
            inclusion = item.command == MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
            out.append(Feature(kind="fence_circle_inclusion" if inclusion else "fence_circle_exclusion",
                               name=f"{uav} fence circle {k}", geometry="Point",
                               coordinates=(item.lon_deg, item.lat_deg), alt_mode="ground",
                               properties={"uav": uav, "seq": k, "radius_m": item.param1}))
        elif item.command == MAV_CMD_NAV_FENCE_RETURN_POINT:
            out.append(Feature(kind="fence_return", name=f"{uav} fence breach return point", geometry="Point",
                               coordinates=(item.lon_deg, item.lat_deg), alt_mode="ground",
                               properties={"uav": uav, "seq": k}))
        k += 1
    return out

