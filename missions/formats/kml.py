"""KML 2.2 export: the same features as the GeoJSON export, every geometry with its altitudeMode.

Absolute altitudes are metres AMSL (KML's `absolute` is above sea level), terrain-frame items use
`relativeToGround`, and areas (obstacles, search area, fence) are `clampToGround`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

from missions.formats.features import Feature, collect
from missions.items import MissionSet
from planning.plan import Plan
from planning.site import Home

NS = "http://www.opengis.net/kml/2.2"
ALTITUDE_MODES = {"absolute": "absolute", "terrain": "relativeToGround", "ground": "clampToGround"}
_FOLDERS = (
    ("path", "Planned paths"), ("route", "Mission routes"), ("mission_item", "Mission items"),
    ("obstacle", "Obstacles"), ("obstacle_margin", "Obstacles as planned (with margin)"),
    ("area", "Search area"), ("fence", "Geofence"), ("rally", "Rally points"),
)
_STYLES = {"path": "ff00a5ff", "route": "ffff0000", "obstacle": "ff0000ff", "obstacle_margin": "800000ff",
           "area": "ff00ff00", "fence": "ff00ffff"}


def dump(*, home: Home, plan: Plan | None = None, missions: Mapping[str, MissionSet] | None = None,
         sample_maps: Mapping[str, Sequence[int | None]] | None = None,
         search_area: Sequence[tuple[float, float]] | None = None, name: str = "uav-gcs mission") -> str:
    features = collect(home=home, plan=plan, missions=missions, sample_maps=sample_maps,
                       search_area=search_area)
    ET.register_namespace("", NS)
    root = ET.Element(f"{{{NS}}}kml")
    doc = ET.SubElement(root, _k("Document"))
    ET.SubElement(doc, _k("name")).text = name
    for kind, colour in _STYLES.items():
        style = ET.SubElement(doc, _k("Style"), id=kind)
        line = ET.SubElement(style, _k("LineStyle"))
        ET.SubElement(line, _k("color")).text = colour
        ET.SubElement(line, _k("width")).text = "2"
        poly = ET.SubElement(style, _k("PolyStyle"))
        ET.SubElement(poly, _k("color")).text = "40" + colour[2:]
    for group, title in _FOLDERS:
        members = [f for f in features if _group(f.kind) == group]
        if not members:
            continue
        folder = ET.SubElement(doc, _k("Folder"))
        ET.SubElement(folder, _k("name")).text = title
        for f in members:
            folder.append(_placemark(f))
    ET.indent(root, space=" ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _k(tag: str) -> str:
    return f"{{{NS}}}{tag}"


def _group(kind: str) -> str:
    return "fence" if kind.startswith("fence") else kind


def _placemark(f: Feature) -> ET.Element:
    mark = ET.Element(_k("Placemark"))
    ET.SubElement(mark, _k("name")).text = f.name
    if _group(f.kind) in _STYLES:
        ET.SubElement(mark, _k("styleUrl")).text = f"#{_group(f.kind)}"
    if f.properties:
        data = ET.SubElement(mark, _k("ExtendedData"))
        for key, value in f.properties.items():
            entry = ET.SubElement(data, _k("Data"), name=key)
            ET.SubElement(entry, _k("value")).text = str(value)
    mode = ALTITUDE_MODES[f.alt_mode]
    if f.geometry == "Point":
        geom = ET.SubElement(mark, _k("Point"))
        ET.SubElement(geom, _k("altitudeMode")).text = mode
        ET.SubElement(geom, _k("coordinates")).text = _coords([f.coordinates])
    elif f.geometry == "LineString":
        geom = ET.SubElement(mark, _k("LineString"))
        ET.SubElement(geom, _k("altitudeMode")).text = mode
        ET.SubElement(geom, _k("coordinates")).text = _coords(f.coordinates)
    else:
        geom = ET.SubElement(mark, _k("Polygon"))
        ET.SubElement(geom, _k("altitudeMode")).text = mode
        outer = ET.SubElement(ET.SubElement(geom, _k("outerBoundaryIs")), _k("LinearRing"))
        ET.SubElement(outer, _k("coordinates")).text = _coords(f.coordinates[0])
    return mark


def _coords(points: Sequence[Sequence[float]]) -> str:
    return " ".join(",".join(repr(float(v)) for v in p) for p in points)
