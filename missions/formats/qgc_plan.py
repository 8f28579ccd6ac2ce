"""QGroundControl `.plan` files (fileType "Plan", version 1): mission, geofence and rally points.

Layout as QGC writes it (docs "Plan File Format", MissionItem.cc, GeoFenceController): mission
version 2 with firmwareType, vehicleType, cruiseSpeed, hoverSpeed, plannedHomePosition
[lat, lon, alt AMSL] and SimpleItems whose `params` are param1..param7; geoFence version 2 with
polygons (vertices [lat, lon], `inclusion`) and circles; rallyPoints version 2 ([lat, lon, alt]).

Conventions, chosen to agree with QGC and MAVSDK's importer (mission_import.cpp):
- a null param1..param4 is NaN in RawItem terms, MAVLink's "unset"; we write NaN as null;
- for ArduPilot (firmwareType 3) seq 0 is home and lives in plannedHomePosition, not in items;
  read back it is NAV_WAYPOINT in MAV_FRAME_GLOBAL (AMSL) with zero params;
- fence vertices are MAV_FRAME_GLOBAL, param1 the vertex count; circles param1 the radius; rally
  points MAV_FRAME_GLOBAL_RELATIVE_ALT; fence and rally items have autocontinue 0; the fence reads
  back as polygons, then circles, then the breach return point (dump takes the *_INT twin frames
  and either autocontinue for fence and rally items, which change nothing the vehicle does);
- `current` is transfer state, not part of a plan: every item reads back with current 0.
Anything else a RawItem holds that the file cannot carry makes dump() refuse rather than drop it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from missions.commands import (
    GLOBAL_FRAMES,
    KNOWN_COMMANDS,
    KNOWN_FRAMES,
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_CMD_NAV_FENCE_RETURN_POINT,
    MAV_CMD_NAV_RALLY_POINT,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    NAV_TO_POSITION,
    xy_scale,
)
from missions.formats._json_lines import BadConstant, LinedDict, LinedList, loads_with_lines
from missions.formats.errors import MissionFileError
from missions.items import (
    FLOAT32_MAX,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionSet,
    RawItem,
)
from planning.geodesy import deg_to_e7

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_FIXED_WING = 1
_INT32 = 2**31


@dataclass(frozen=True, kw_only=True)
class QgcPlan:
    mission_set: MissionSet
    firmware_type: int
    vehicle_type: int
    cruise_speed_m_s: float | None
    hover_speed_m_s: float | None
    home: tuple[float, float, float] | None  # lat_deg, lon_deg, alt_m AMSL


def parse(text: str) -> MissionSet:
    """Mission, fence and rally of a .plan file; MissionFileError names line and field."""
    return parse_document(text).mission_set


def parse_document(text: str) -> QgcPlan:
    try:
        root = loads_with_lines(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"not JSON: {exc.msg}", line=exc.lineno, field="json") from None
    except RecursionError:
        # a .plan is four levels deep; tens of thousands of nested brackets are not one
        raise MissionFileError("nested too deeply to be a .plan file", line=1, field="json") from None
    top = _Obj(root, "")
    if top.get("fileType", str) != "Plan":
        raise top.error("fileType", 'must be "Plan"')
    if top.get("version", int) != 1:
        raise top.error("version", "only .plan version 1 is known")
    mission = top.obj("mission")
    if mission.get("version", int) != 2:
        raise mission.error("version", "only mission version 2 is known")
    firmware = mission.get("firmwareType", int)
    vehicle = mission.get("vehicleType", int, default=MAV_TYPE_FIXED_WING)
    cruise = mission.get("cruiseSpeed", float, default=None)
    hover = mission.get("hoverSpeed", float, default=None)
    home = None
    if "plannedHomePosition" in mission.data:
        (lat, lon, alt), at = mission.numbers_at("plannedHomePosition", 3)
        _check_lat_lon(at, "plannedHomePosition", lat, lon)
        home = (lat, lon, alt)

    items: list[RawItem] = []
    if firmware == MAV_AUTOPILOT_ARDUPILOTMEGA:
        if home is None:
            raise mission.error("plannedHomePosition", "ArduPilot missions need a home (seq 0)")
        items.append(RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT,
                             x=deg_to_e7(home[0]), y=deg_to_e7(home[1]), z=home[2]))
    for k, entry in enumerate(mission.list("items")):
        item = _Obj(entry, f"mission.items[{k}]", parent=mission)
        kind = item.get("type", str)
        if kind == "SimpleItem":
            items.append(_simple_item(item, len(items)))
        elif kind == "ComplexItem":
            transect = _flattened(item)
            for j, sub in enumerate(transect.list("Items")):
                items.append(_simple_item(_Obj(sub, f"{transect.path}.Items[{j}]", parent=transect),
                                          len(items)))
        else:
            raise item.error("type", f"{kind!r} is neither SimpleItem nor ComplexItem")

    fence: list[RawItem] = []
    if "geoFence" in top.data:
        fence = _fence(top.obj("geoFence"))
    rally: list[RawItem] = []
    if "rallyPoints" in top.data:
        points = top.obj("rallyPoints")
        version = points.get("version", int)
        if version != 2 and not (version == 1 and not points.data.get("points")):
            raise points.error("version", f"only rallyPoints version 2 is known, not {version}")
        for k in range(len(points.list("points")) if version == 2 else 0):
            (lat, lon, alt), at = points.numbers_at("points", 3, index=k)
            _check_lat_lon(at, f"points[{k}]", lat, lon)
            rally.append(RawItem(seq=k, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, command=MAV_CMD_NAV_RALLY_POINT,
                                 autocontinue=0, x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt,
                                 mission_type=MISSION_TYPE_RALLY))
    return QgcPlan(mission_set=MissionSet(mission=tuple(items), fence=tuple(fence), rally=tuple(rally)),
                   firmware_type=firmware, vehicle_type=vehicle, cruise_speed_m_s=cruise,
                   hover_speed_m_s=hover, home=home)


def for_autopilot(doc: QgcPlan, autopilot: str) -> tuple[MissionSet, str | None]:
    """The plan's mission laid out for the vehicle's autopilot, and a sentence when it had to change.

    A .plan says which layout it holds (firmwareType): ArduPilot's seq 0 is home, PX4's is the first
    item. Sent to the other kind of vehicle as it is, an ArduPilot vehicle would overwrite the first
    real item with its home (and the read-back would still match), a PX4 one would fly to home
    first. QGroundControl converts the same way when it uploads.
    """
    ms = doc.mission_set
    ardupilot_file = doc.firmware_type == MAV_AUTOPILOT_ARDUPILOTMEGA
    if autopilot == "ardupilot" and not ardupilot_file:
        if doc.home is None:
            raise MissionFileError("the plan has no plannedHomePosition, which an ArduPilot vehicle needs as "
                                   "mission item 0", line=1, field="mission.plannedHomePosition")
        lat, lon, alt = doc.home
        home = RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT, x=deg_to_e7(lat),
                       y=deg_to_e7(lon), z=alt)
        mission = (home, *(replace(i, seq=i.seq + 1) for i in ms.mission))
        note = (f"the plan is laid out for firmwareType {doc.firmware_type}; its plannedHomePosition goes "
                "first as ArduPilot's home item")
    elif autopilot == "px4" and ardupilot_file and ms.mission:
        mission = tuple(replace(i, seq=i.seq - 1) for i in ms.mission[1:])
        note = "the plan is laid out for ArduPilot; its home item (seq 0) is not sent to PX4"
    else:
        return ms, None
    return MissionSet(mission=mission, fence=ms.fence, rally=ms.rally), note


def dump(mission_set: MissionSet, *, firmware_type: int = MAV_AUTOPILOT_ARDUPILOTMEGA,
         vehicle_type: int = MAV_TYPE_FIXED_WING, cruise_speed_m_s: float | None = None,
         hover_speed_m_s: float | None = None, home: tuple[float, float, float] | None = None) -> str:
    """The .plan JSON text of mission_set; ValueError if an item holds what the file cannot carry."""
    mission = list(mission_set.mission)
    _check_sequence(mission, MISSION_TYPE_MISSION, "mission")
    if firmware_type == MAV_AUTOPILOT_ARDUPILOTMEGA:
        if not mission:
            raise ValueError("an ArduPilot mission starts with home at seq 0; the mission is empty")
        home_item, mission = mission[0], mission[1:]
        _check_home(home_item)
        home = (home_item.lat_deg, home_item.lon_deg, home_item.z)
    elif home is None:
        raise ValueError("a .plan needs a plannedHomePosition; pass home=(lat, lon, alt)")
    items = [_simple_json(item) for item in mission]
    doc = {
        "fileType": "Plan",
        "geoFence": _fence_json(list(mission_set.fence)),
        "groundStation": "uav-gcs",
        "mission": {
            "cruiseSpeed": cruise_speed_m_s,
            "firmwareType": firmware_type,
            "hoverSpeed": hover_speed_m_s,
            "items": items,
            "plannedHomePosition": list(home),
            "vehicleType": vehicle_type,
            "version": 2,
        },
        "rallyPoints": _rally_json(list(mission_set.rally)),
        "version": 1,
    }
    if cruise_speed_m_s is None:
        del doc["mission"]["cruiseSpeed"]  # type: ignore[attr-defined]
    if hover_speed_m_s is None:
        del doc["mission"]["hoverSpeed"]  # type: ignore[attr-defined]
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


# --- reading -------------------------------------------------------------------------------------

class _Obj:
    """A JSON object with its path and line, for errors that say where."""

    def __init__(self, data: Any, path: str, parent: _Obj | None = None) -> None:
        self.path = path
        self.line = data.line if isinstance(data, LinedDict) else (parent.line if parent else 1)
        if not isinstance(data, dict):
            raise MissionFileError(f"expected an object, found {_kind(data)}", line=self.line,
                                   field=path or "(top level)")
        self.data = data

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> MissionFileError:
        return MissionFileError(message, line=self.line, field=self.field(key))

    _MISSING = object()

    def get(self, key: str, kind: type, default: Any = _MISSING) -> Any:
        if key not in self.data or self.data[key] is None and default is not self._MISSING:
            if default is self._MISSING:
                raise self.error(key, "missing")
            return default
        return self.value(self.data[key], kind, key)

    def value(self, v: Any, kind: type, key: str) -> Any:
        if isinstance(v, BadConstant):
            raise self.error(key, f"{v} is not a JSON number")
        if kind is float and isinstance(v, int | float) and not isinstance(v, bool):
            return float(v)
        if kind is int and isinstance(v, int) and not isinstance(v, bool):
            return v
        if kind is int and isinstance(v, float) and v.is_integer():
            return int(v)
        if kind in (str, bool, list) and isinstance(v, kind) and not isinstance(v, BadConstant):
            return v
        raise self.error(key, f"expected {_KIND_NAMES[kind]}, found {_kind(v)}")

    def obj(self, key: str) -> _Obj:
        if key not in self.data:
            raise self.error(key, "missing")
        return _Obj(self.data[key], self.field(key), parent=self)

    def list(self, key: str) -> list[Any]:
        return self.get(key, list)

    def numbers(self, key: str, count: int, index: int | None = None) -> list[float]:
        return self.numbers_at(key, count, index)[0]

    def numbers_at(self, key: str, count: int, index: int | None = None) -> tuple[list[float], _Obj]:
        """The numbers of an array, and a place for errors about them (the array's own line)."""
        values = self.list(key)
        name = key
        if index is not None:
            values, name = values[index], f"{key}[{index}]"
            if not isinstance(values, list):
                raise self.error(name, f"expected a list of {count} numbers, found {_kind(values)}")
        at = _Obj({}, self.path, parent=self)
        if isinstance(values, LinedList) and values.line is not None:
            at.line = values.line  # errors inside the array name the array's own line
        if len(values) != count:
            raise at.error(name, f"expected {count} numbers, found {len(values)}")
        out = [at.value(v, float, f"{name}[{k}]") for k, v in enumerate(values)]
        for k, v in enumerate(out):
            if not math.isfinite(v):
                raise at.error(f"{name}[{k}]", "not a finite number")
        return out, at


_KIND_NAMES = {int: "an integer", float: "a number", str: "a string", bool: "true or false",
               list: "a list", dict: "an object"}


def _kind(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, BadConstant):
        return str(v)
    return {bool: "true/false", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "an object", LinedDict: "an object"}.get(type(v), type(v).__name__)


def _flattened(item: _Obj) -> _Obj:
    """A complex item's own mission items: survey and corridor scan store them ("Items"), the rest not.

    QGC saves transect-style items (survey, CorridorScan) with their waypoints already expanded;
    structure scans and landing patterns are re-generated by QGC from their settings on load, which
    this reader does not do: it refuses them rather than drop what the vehicle was meant to fly.
    """
    kind = item.data.get("complexItemType")
    name = f"{kind!r}" if isinstance(kind, str) else "without a complexItemType"
    transect = item.data.get("TransectStyleComplexItem")
    items = transect.get("Items") if isinstance(transect, dict) else None
    if not isinstance(items, list) or not items:
        raise MissionFileError(
            f"complex item {name} at {item.path} is not supported: QGroundControl generates its mission "
            "items when it loads the file and the file holds none; upload it from QGroundControl and read "
            "it back with `gcs download`, or replace it with simple items",
            line=item.line, field=item.field("complexItemType"))
    return item.obj("TransectStyleComplexItem")


def _simple_item(item: _Obj, seq: int) -> RawItem:
    if item.get("type", str) != "SimpleItem":
        raise item.error("type", "expected SimpleItem")
    command = item.get("command", int)
    if command not in KNOWN_COMMANDS:
        raise item.error("command", f"unknown MAV_CMD {command}")
    frame = item.get("frame", int)
    if frame not in KNOWN_FRAMES:
        raise item.error("frame", f"unknown MAV_FRAME {frame}")
    autocontinue = item.get("autoContinue", bool)
    params = item.list("params")
    if "coordinate" in item.data and len(params) == 4:
        # Older QGC (and its own test files) store params 5-7 as "coordinate": [lat, lon, alt]; QGC
        # itself appends them to the params when it loads such a file.
        coordinate, _ = item.numbers_at("coordinate", 3)
        params = [*params, *coordinate]
    if len(params) != 7:
        raise item.error("params", f"expected 7 params, found {len(params)}")
    values: list[float] = []
    for k, p in enumerate(params):
        name = f"params[{k}]"
        if p is None:
            if k < 4:
                values.append(math.nan)  # QGC and MAVSDK: null means NaN, MAVLink's "unset"
                continue
            if command in NAV_TO_POSITION:
                raise item.error(name, "null; this command needs a position")
            values.append(0.0)
            continue
        v = item.value(p, float, name)
        if not math.isfinite(v):
            raise item.error(name, "not a finite number")
        if k in (0, 1, 2, 3, 6) and abs(v) > FLOAT32_MAX:  # sent as float32 (4 and 5 as degE7)
            raise item.error(name, f"{v:g} is too large for the float32 MAVLink sends it as")
        values.append(v)
    lat, lon = values[4], values[5]
    if frame in GLOBAL_FRAMES:
        _check_lat_lon(item, "params[4]", lat, lon, lon_field="params[5]")
    scale = xy_scale(frame)
    xy = []
    for name, v in (("params[4]", lat), ("params[5]", lon)):
        scaled = v * scale
        if not (math.isfinite(scaled) and -_INT32 <= round(scaled) < _INT32):
            raise item.error(name, f"{v} does not fit MISSION_ITEM_INT's int32 x/y in frame {frame}")
        xy.append(round(scaled))
    return RawItem(seq=seq, frame=frame, command=command, autocontinue=int(autocontinue),
                   param1=values[0], param2=values[1], param3=values[2], param4=values[3],
                   x=xy[0], y=xy[1], z=values[6])


def _fence(geofence: _Obj) -> list[RawItem]:
    version = geofence.get("version", int)
    if version == 1 and not geofence.data.get("polygon"):
        return []  # an empty fence in the layout older QGC wrote (QGC ignores version 1 fences)
    if version != 2:
        raise geofence.error("version", f"only geoFence version 2 is known, not {version}; open and save the "
                                        "file in a current QGroundControl")
    items: list[RawItem] = []

    def add(command: int, lat: float, lon: float, param1: float = 0.0, z: float = 0.0) -> None:
        items.append(RawItem(seq=len(items), frame=MAV_FRAME_GLOBAL, command=command, autocontinue=0,
                             param1=param1, x=deg_to_e7(lat), y=deg_to_e7(lon), z=z,
                             mission_type=MISSION_TYPE_FENCE))

    for k, entry in enumerate(geofence.get("polygons", list, default=[])):
        polygon = _Obj(entry, f"{geofence.field('polygons')}[{k}]", parent=geofence)
        inclusion = polygon.get("inclusion", bool)  # no default: guessing could turn a no-fly zone inside out
        vertices = polygon.list("polygon")
        if len(vertices) < 3:
            raise polygon.error("polygon", f"a fence polygon needs 3 or more vertices, found {len(vertices)}")
        command = (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion
                   else MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        for j in range(len(vertices)):
            (lat, lon), at = polygon.numbers_at("polygon", 2, index=j)
            _check_lat_lon(at, f"polygon[{j}]", lat, lon)
            add(command, lat, lon, param1=float(len(vertices)))
    for k, entry in enumerate(geofence.get("circles", list, default=[])):
        circle_entry = _Obj(entry, f"{geofence.field('circles')}[{k}]", parent=geofence)
        inclusion = circle_entry.get("inclusion", bool)
        circle = circle_entry.obj("circle")
        (lat, lon), at = circle.numbers_at("center", 2)
        _check_lat_lon(at, "center", lat, lon)
        radius = circle.get("radius", float)
        if not (math.isfinite(radius) and radius > 0):
            raise circle.error("radius", f"{radius} is not a positive radius")
        add(MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            lat, lon, param1=radius)
    if geofence.data.get("breachReturn") is not None:
        point = geofence.list("breachReturn")
        if len(point) not in (2, 3):
            raise geofence.error("breachReturn", f"expected [lat, lon, alt], found {len(point)} numbers")
        values, at = geofence.numbers_at("breachReturn", len(point))
        _check_lat_lon(at, "breachReturn", values[0], values[1])
        add(MAV_CMD_NAV_FENCE_RETURN_POINT, values[0], values[1], z=values[2] if len(values) == 3 else 0.0)
    return items


def _check_lat_lon(obj: _Obj, key: str, lat: float, lon: float, lon_field: str | None = None) -> None:
    if not -90.0 <= lat <= 90.0:
        raise obj.error(key, f"latitude {lat} outside -90..90")
    if not -180.0 <= lon <= 180.0:
        raise obj.error(lon_field or key, f"longitude {lon} outside -180..180")



# --- writing -------------------------------------------------------------------------------------

def _check_sequence(items: Sequence[RawItem], mission_type: int, what: str) -> None:
    for k, item in enumerate(items):
        if item.seq != k:
            raise ValueError(f"{what} item at position {k} has seq {item.seq}; seq must be 0, 1, 2, ...")
        if item.mission_type != mission_type:
            raise ValueError(f"{what} item {k} has mission_type {item.mission_type}, expected {mission_type}")


def _check_home(item: RawItem) -> None:
    if item.command != MAV_CMD_NAV_WAYPOINT or item.frame not in (MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT):
        raise ValueError("ArduPilot's seq 0 must be home: NAV_WAYPOINT in MAV_FRAME_GLOBAL (AMSL)")
    if any(p not in (0.0,) for p in (item.param1, item.param2, item.param3, item.param4)):
        raise ValueError("home (seq 0) carries params a .plan cannot hold")


def _degrees(value: int, frame: int) -> float | int:
    scale = xy_scale(frame)
    return value if scale == 1.0 else value / scale


def _param(value: float, seq: int, k: int) -> float | None:
    if math.isnan(value):
        return None
    if math.isinf(value):
        raise ValueError(f"mission item {seq}: param{k} is infinite")
    return value


def _simple_json(item: RawItem) -> dict[str, Any]:
    if not math.isfinite(item.z):
        raise ValueError(f"mission item {item.seq}: altitude (z) is {item.z}")
    return {
        "autoContinue": bool(item.autocontinue),
        "command": item.command,
        "doJumpId": item.seq,
        "frame": item.frame,
        "params": [
            _param(item.param1, item.seq, 1), _param(item.param2, item.seq, 2),
            _param(item.param3, item.seq, 3), _param(item.param4, item.seq, 4),
            _degrees(item.x, item.frame), _degrees(item.y, item.frame), item.z,
        ],
        "type": "SimpleItem",
    }


_INT_TWIN = {MAV_FRAME_GLOBAL: MAV_FRAME_GLOBAL_INT, MAV_FRAME_GLOBAL_RELATIVE_ALT: 6}


def _canonical(item: RawItem, what: str, *, frame: int, z_free: bool = False) -> None:
    """Refuse a fence or rally item the .plan layout would change.

    Autocontinue means nothing to a fence vertex or rally point (ArduPilot reads them back as 1,
    QGC and MAVSDK write 0) and the *_INT frame names the same datum as its float twin: neither
    is refused, both read back in QGC's form.
    """
    extra = [item.param2, item.param3, item.param4] + ([] if z_free else [item.z])
    if item.frame not in (frame, _INT_TWIN[frame]) or any(v != 0.0 for v in extra):
        raise ValueError(f"{what} item {item.seq} carries values a .plan cannot hold "
                         f"(frame {item.frame}, params 2-4, z)")


_POLYGON_COMMANDS = (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)


def _fence_json(fence: list[RawItem]) -> dict[str, Any]:
    _check_sequence(fence, MISSION_TYPE_FENCE, "fence")
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    breach: list[float] | None = None
    k = 0
    while k < len(fence):
        item = fence[k]
        if item.command in _POLYGON_COMMANDS:
            count = int(item.param1) if math.isfinite(item.param1) else 0
            vertices = fence[k:k + count]
            if count < 3 or count != item.param1 or len(vertices) != count or any(
                    v.command != item.command or v.param1 != item.param1 for v in vertices):
                raise ValueError(f"fence item {k}: polygon of {item.param1} vertices is not followed by "
                                 "that many vertices of the same kind")
            for v in vertices:
                _canonical(v, "fence", frame=MAV_FRAME_GLOBAL)
            polygons.append({
                "inclusion": item.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                "polygon": [[v.lat_deg, v.lon_deg] for v in vertices],
                "version": 1,
            })
            k += count
            continue
        if item.command in (MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
            _canonical(item, "fence", frame=MAV_FRAME_GLOBAL)
            circles.append({
                "circle": {"center": [item.lat_deg, item.lon_deg], "radius": item.param1},
                "inclusion": item.command == MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                "version": 1,
            })
        elif item.command == MAV_CMD_NAV_FENCE_RETURN_POINT and breach is None:
            _canonical(item, "fence", frame=MAV_FRAME_GLOBAL, z_free=True)
            if item.param1 != 0.0:
                raise ValueError(f"fence item {k}: return point param1 cannot be stored in a .plan")
            breach = [item.lat_deg, item.lon_deg, item.z]
        else:
            raise ValueError(f"fence item {k}: command {item.command} has no place in a .plan geoFence")
        k += 1
    doc: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    if breach is not None:
        doc["breachReturn"] = breach
    return doc


def _rally_json(rally: list[RawItem]) -> dict[str, Any]:
    _check_sequence(rally, MISSION_TYPE_RALLY, "rally")
    points = []
    for item in rally:
        if item.command != MAV_CMD_NAV_RALLY_POINT:
            raise ValueError(f"rally item {item.seq}: command {item.command} is not NAV_RALLY_POINT")
        _canonical(item, "rally", frame=MAV_FRAME_GLOBAL_RELATIVE_ALT, z_free=True)
        if item.param1 != 0.0 or not math.isfinite(item.z):
            raise ValueError(f"rally item {item.seq} carries values a .plan cannot hold")
        points.append([item.lat_deg, item.lon_deg, item.z])
    return {"points": points, "version": 2}
