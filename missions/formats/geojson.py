"""GeoJSON export (RFC 7946): plan paths, mission items and route, obstacles, search area, fence, rally.

Positions are [lon, lat] or [lon, lat, alt]; exterior rings are closed and counter-clockwise.
Altitude is metres AMSL (home altitude + relative altitude), the datum the plan's home is given
in; RFC 7946 names the WGS84 ellipsoid, which differs from mean sea level by the local geoid
height, so `properties.alt_datum` says which one the numbers are. Items in a terrain frame get
no third coordinate, their height above ground is in `properties.alt_m`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from missions.formats.features import Feature, collect
from missions.items import MissionSet
from planning.plan import Plan
from planning.site import Home


def dump(*, home: Home, plan: Plan | None = None, missions: Mapping[str, MissionSet] | None = None,
         sample_maps: Mapping[str, Sequence[int | None]] | None = None,
         search_area: Sequence[tuple[float, float]] | None = None) -> str:
    features = collect(home=home, plan=plan, missions=missions, sample_maps=sample_maps,
                       search_area=search_area)
    doc = {
        "type": "FeatureCollection",
        "features": [_feature(f) for f in features],
    }
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def _feature(f: Feature) -> dict[str, Any]:
    coords: Any = f.coordinates
    if f.alt_mode == "terrain":
        coords = _drop_alt(coords, f.geometry)
    props = {"kind": f.kind, "name": f.name, **f.properties}
    if f.alt_mode != "ground":
        props["alt_datum"] = "above terrain" if f.alt_mode == "terrain" else "AMSL"
    return {"type": "Feature", "geometry": {"type": f.geometry, "coordinates": _lists(coords)},
            "properties": props}


def _drop_alt(coords: Any, geometry: str) -> Any:
    if geometry == "Point":
        return coords[:2]
    if geometry == "LineString":
        return [c[:2] for c in coords]
    return [[c[:2] for c in ring] for ring in coords]


def _lists(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_lists(v) for v in value]
    return value
