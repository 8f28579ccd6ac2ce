from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from shapely.geometry import shape

from missions.convert import ConvertOptions, plan_to_missions
from missions.fence_rally import plan_fence_and_rally
from missions.formats import geojson, kml
from planning.geodesy import LocalFrame
from tests.missions.plans import HOME, path_along, plan_of, square

PLAN = plan_of(path_along([(0, 0), (200, 130), (400, 0), (900, 0)], arrival=True),
               obstacles=[square(200, 0, 60)])
AREA = [(-100.0, -300.0), (1000.0, -300.0), (1000.0, 300.0), (-100.0, 300.0)]
FRAME = LocalFrame(HOME.lat, HOME.lon, HOME.alt)


def _exports(**options):
    m = plan_to_missions(PLAN, options=ConvertOptions(**options))
    ms = m.mission_set(plan_fence_and_rally(PLAN, home=HOME, area=AREA))
    kwargs = dict(home=HOME, plan=PLAN, missions={"uav1": ms}, sample_maps={"uav1": m.sample_of_seq},
                  search_area=AREA)
    return m, ms, json.loads(geojson.dump(**kwargs)), kml.dump(**kwargs)


def _signed_area(ring):
    x, y = np.array(ring).T[:2]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_geojson_has_every_feature_kind_with_lon_lat_order_and_ccw_rings():
    m, ms, doc, _ = _exports()
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    for kind in ("path", "route", "mission_item", "obstacle", "area", "fence_inclusion", "fence_exclusion",
                 "rally"):
        assert kind in kinds, kind
    for f in doc["features"]:
        geom = f["geometry"]
        assert shape(geom).is_valid
        if geom["type"] == "Polygon":
            ring = geom["coordinates"][0]
            assert ring[0] == ring[-1] and _signed_area(ring) > 0  # closed, counter-clockwise (RFC 7946)
    path = next(f for f in doc["features"] if f["properties"]["kind"] == "path")
    lon, lat, alt = path["geometry"]["coordinates"][5]
    assert 10.0 < lon < 11.0 and 63.0 < lat < 64.0 and alt == HOME.alt + PLAN.altitude
    n, e = FRAME.point_to_local(lat, lon)
    s = PLAN.uavs[0].samples[5]
    assert np.hypot(n - s.x, e - s.y) < 0.01  # written at 1e-7 degrees, MISSION_ITEM_INT's resolution


def test_geojson_mission_items_are_the_items_on_the_wire():
    m, ms, doc, _ = _exports()
    points = [f for f in doc["features"] if f["properties"]["kind"] == "mission_item"]
    by_seq = {f["properties"]["seq"]: f for f in points}
    for item in ms.mission:
        if item.seq not in by_seq:
            continue
        lon, lat, alt = by_seq[item.seq]["geometry"]["coordinates"]
        assert (round(lon * 1e7), round(lat * 1e7)) == (item.y, item.x)
        expected = item.z if item.frame == 0 else HOME.alt + item.z
        assert alt == expected
        assert by_seq[item.seq]["properties"]["plan_sample"] == m.sample_of_seq[item.seq]
    obstacle = next(f for f in doc["features"] if f["properties"]["kind"] == "obstacle")
    ring = obstacle["geometry"]["coordinates"][0][:-1]
    n, e = FRAME.to_local([p[1] for p in ring], [p[0] for p in ring])
    back = np.column_stack([n, e])
    true = np.array(PLAN.obstacles[0].polygon)
    # same corners (the ring may start elsewhere and run the other way: it is CCW in lon/lat)
    assert all(np.min(np.hypot(*(true - p).T)) < 0.01 for p in back) and len(back) == len(true)


def test_terrain_items_carry_no_absolute_altitude():
    _, _, doc, text = _exports(terrain=True)
    items = [f for f in doc["features"]
             if f["properties"]["kind"] == "mission_item" and f["properties"]["frame"] == 11]
    assert items and all(len(f["geometry"]["coordinates"]) == 2 for f in items)
    assert all(f["properties"]["alt_datum"] == "above terrain" for f in items)
    assert "relativeToGround" in text


@pytest.mark.parametrize("terrain", [False, True])
def test_kml_is_kml_22_with_an_explicit_altitude_mode_on_every_geometry(terrain):
    _, ms, doc, text = _exports(terrain=terrain)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.fromstring(text)
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    geometries = root.findall(".//k:Point", ns) + root.findall(".//k:LineString", ns) + root.findall(
        ".//k:Polygon", ns)
    assert len(geometries) == len(doc["features"])
    for g in geometries:
        mode = g.find("k:altitudeMode", ns)
        assert mode is not None and mode.text in ("absolute", "relativeToGround", "clampToGround")
    for ring in root.findall(".//k:LinearRing/k:coordinates", ns):
        pts = [tuple(map(float, c.split(","))) for c in ring.text.split()]
        assert pts[0] == pts[-1] and _signed_area(pts) > 0
    folders = [f.find("k:name", ns).text for f in root.findall(".//k:Folder", ns)]
    # the plan's path arrives at a base, which becomes a rally point
    assert "Planned paths" in folders and "Geofence" in folders and "Rally points" in folders
    placemarks = root.findall(".//k:Placemark", ns)
    assert sum(p.find("k:name", ns).text.startswith("uav1 #") for p in placemarks) == sum(
        1 for i in ms.mission if i.x or i.y)


def test_independent_readers_accept_our_geojson_and_kml():
    import fastkml  # test extras (pyproject): readers nobody here wrote
    import geojson as geojson_lib

    m, ms, doc, text = _exports()
    parsed = geojson_lib.loads(json.dumps(doc))
    assert parsed.is_valid, parsed.errors()
    kml_doc = next(iter(fastkml.kml.KML.from_string(text.encode()).features))
    folders = {f.name: list(f.features) for f in kml_doc.features}
    items = folders["Mission items"]
    assert len(items) == sum(1 for i in ms.mission if i.x or i.y)
    first = items[0].geometry  # home, as the reader understands it
    home = ms.mission[0]
    assert (round(first.x * 1e7), round(first.y * 1e7), first.z) == (home.y, home.x, HOME.alt)
    modes = {f.name: {p.kml_geometry.altitude_mode.value for p in f.features} for f in kml_doc.features}
    assert modes["Obstacles"] == {"clampToGround"} and modes["Planned paths"] == {"absolute"}
