"""Files as other tools write them, and files broken in every way we could think of.

Each broken file must give a MissionFileError naming its line and field, never another exception
and never part of a mission; each file other tools write must read as they meant it.
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest

from missions.formats import qgc_plan, wpl
from missions.formats.errors import MissionFileError
from missions.items import MissionItem, MissionSet, RawItem, raw_items_equal
from tests.missions.conftest import plan_mission, sample_mission

DATA = Path(__file__).parent / "data"
HOME = "0\t1\t0\t16\t0\t0\t0\t0\t67.2800001\t14.4000009\t13.37\t1"


def _error(parse, text: str) -> MissionFileError:
    with pytest.raises(MissionFileError) as info:
        parse(text)
    return info.value


# --- regressions: values too large for MISSION_ITEM_INT once scaled --------------------------------

@pytest.mark.parametrize("lat", ["1e308", "-1e300", "3e5"])
def test_a_local_frame_position_beyond_int32_is_refused_not_overflowed(lat):
    # frame 1 (LOCAL_NED) scales x/y by 1e4: 1e308 * 1e4 is inf, which round() cannot take
    err = _error(wpl.parse, f"QGC WPL 110\n{HOME}\n1\t0\t1\t16\t0\t0\t0\t0\t{lat}\t0\t10\t1\n")
    assert (err.line, err.field) == (3, "LAT"), str(err)


@pytest.mark.parametrize("value", [1e308, -1e300, 3e5])
def test_a_plan_position_beyond_int32_is_refused_not_overflowed(value):
    doc = json.loads(qgc_plan.dump(MissionSet(mission=tuple(plan_mission()))))
    doc["mission"]["items"][0]["frame"] = 1
    doc["mission"]["items"][0]["params"][4] = value
    err = _error(qgc_plan.parse, json.dumps(doc, indent=4))
    assert err.field == "mission.items[0].params[4]" and err.line is not None, str(err)


@pytest.mark.parametrize(("column", "field"), [(4, "PARAM1"), (7, "PARAM4"), (10, "ALT")])
@pytest.mark.parametrize("value", ["1e39", "-1e308"])
def test_a_waypoints_value_too_large_for_float32_names_line_and_field(column, field, value):
    cells = "1\t0\t3\t16\t0\t0\t0\t0\t67.281\t14.4\t50\t1".split("\t")
    cells[column] = value
    err = _error(wpl.parse, f"QGC WPL 110\n{HOME}\n" + "\t".join(cells) + "\n")
    assert (err.line, err.field) == (3, field) and "float32" in str(err), str(err)


@pytest.mark.parametrize("index", [0, 3, 6])
def test_a_plan_param_too_large_for_float32_names_its_field(index):
    doc = json.loads(qgc_plan.dump(MissionSet(mission=tuple(plan_mission()))))
    doc["mission"]["items"][0]["params"][index] = 1e308
    err = _error(qgc_plan.parse, json.dumps(doc, indent=4))
    assert err.field == f"mission.items[0].params[{index}]" and err.line is not None, str(err)
    assert "float32" in str(err)


@pytest.mark.parametrize("text", ["1_000", "\u0661", "0x10", "1e", "--1", "1,5"])
def test_numbers_are_read_as_c_reads_them(text):
    # Python's float() takes "1_000" and Arabic-Indic digits; Mission Planner and MAVProxy do not.
    err = _error(wpl.parse, f"QGC WPL 110\n{HOME}\n1\t0\t3\t16\t{text}\t0\t0\t0\t67.3\t14.4\t100\t1\n")
    assert (err.line, err.field) == (3, "PARAM1"), str(err)
    err = _error(wpl.parse, f"QGC WPL 110\n{HOME}\n{text}\t0\t3\t16\t0\t0\t0\t0\t67.3\t14.4\t100\t1\n")
    assert (err.line, err.field) == (3, "INDEX"), str(err)


# --- files as Mission Planner, MAVProxy and QGroundControl write them --------------------------------

MISSION_PLANNER = (
    "QGC WPL 110\r\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t-35.36326218\t149.16523147\t584.09000000\t1\r\n"
    "1\t0\t3\t22\t15.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.36123456\t149.16512345\t"
    "60.000000\t1 \r\n"
    "2\t0\t3\t16\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.35987654\t149.16698765\t100.000000\t1\t\r\n"
    "3\t0\t0\t16\t0\t0\t0\t0\t-35.35912345\t149.16712345\t650.5\t1\r\n"
    "4\t0\t3\t20\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.000000\t1\r\n"
)


def test_a_mission_planner_file_reads_as_written():
    items = wpl.parse(MISSION_PLANNER)
    assert [(i.seq, i.frame, i.command) for i in items] == [(0, 0, 16), (1, 3, 22), (2, 3, 16), (3, 0, 16),
                                                            (4, 3, 20)]
    # 8 decimals: the 8th is below MISSION_ITEM_INT's 1e-7 degree and rounds to it
    assert (items[1].x, items[1].y) == (-353612346, 1491651234)
    assert (items[0].z, items[1].param1, items[3].z) == (584.09, 15.0, 650.5)  # frame 0: AMSL, kept as such
    assert raw_items_equal(wpl.parse(wpl.dump(items)), items)


def test_a_qgroundcontrol_survey_reads_as_mavsdk_reads_it(mavsdk_mission_raw):
    text = (DATA / "qgc_survey.plan").read_text()
    ms = qgc_plan.parse(text)
    assert [i.command for i in ms.mission] == [16, 22, 16, 178, 16, 206, 16, 16, 16, 206, 20]
    assert [i.command for i in ms.fence] == [5001] * 4 + [5004] and len(ms.rally) == 1
    theirs = mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(text)
    for ours, got in ((ms.mission, theirs.mission_items), (ms.fence, theirs.geofence_items),
                      (ms.rally, theirs.rally_items)):
        assert len(got) == len(ours)
        for a, b in zip(ours, got, strict=True):
            frame = 0 if (a.seq == 0 and a.command == 16 and b.frame == 5) else b.frame  # home: GLOBAL_INT
            assert (b.seq, frame, b.command, b.x, b.y, b.mission_type) == (
                a.seq, a.frame, a.command, a.x, a.y, a.mission_type)
            for name in ("param1", "param2", "param3", "param4"):
                u, v = getattr(a, name), getattr(b, name)
                assert (math.isnan(u) and math.isnan(v)) or math.isclose(u, v, rel_tol=1e-6), name
    again = qgc_plan.parse(qgc_plan.dump(ms, cruise_speed_m_s=15.0))  # flattened, then exact
    assert all(raw_items_equal(getattr(again, k), getattr(ms, k)) for k in ("mission", "fence", "rally"))


@pytest.mark.parametrize("complex_item", [
    {"type": "ComplexItem", "complexItemType": "fwLandingPattern", "version": 2,
     "landCoordinate": [47.39, 8.54, 0], "landingApproachCoordinate": [47.40, 8.54, 40],
     "loiterRadius": 75, "loiterClockwise": True, "altitudesAreRelative": True},
    {"type": "ComplexItem", "complexItemType": "StructureScan", "version": 3, "Altitude": 30},
    {"type": "ComplexItem", "complexItemType": "survey", "version": 5,
     "TransectStyleComplexItem": {"Items": [], "version": 1}},
])
def test_complex_items_qgc_expands_on_load_are_refused_with_a_sentence(complex_item):
    doc = json.loads((DATA / "qgc_survey.plan").read_text())
    doc["mission"]["items"].insert(2, complex_item)
    err = _error(qgc_plan.parse, json.dumps(doc, indent=4))
    kind = complex_item["complexItemType"]
    assert err.field == "mission.items[2].complexItemType" and err.line is not None
    assert f"complex item '{kind}' at mission.items[2] is not supported" in str(err)
    assert "gcs download" in str(err)


def test_older_qgc_files_with_coordinate_and_version_1_fence_read_as_qgc_reads_them():
    # the layout of QGroundControl's own test file SectionTest.plan: params 5-7 as "coordinate",
    # empty version-1 geoFence and rallyPoints
    text = json.dumps({
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "geoFence": {"polygon": [], "version": 1}, "rallyPoints": {"points": [], "version": 1},
        "mission": {"cruiseSpeed": 15, "firmwareType": 12, "hoverSpeed": 5, "vehicleType": 2, "version": 2,
                    "plannedHomePosition": [47.633389756176875, -122.09076300000001, 20],
                    "items": [
                        {"autoContinue": True, "command": 22, "coordinate": [47.63311996, -122.090763, 20],
                         "doJumpId": 1, "frame": 3, "params": [0, 0, 0, None], "type": "SimpleItem"},
                        {"autoContinue": True, "command": 205, "coordinate": [0, 0, 2], "doJumpId": 2,
                         "frame": 2, "params": [0, 0, 0, 0], "type": "SimpleItem"}]}}, indent=4)
    ms = qgc_plan.parse(text)
    takeoff, mount = ms.mission
    assert (takeoff.command, takeoff.x, takeoff.y, takeoff.z) == (22, 476331200, -1220907630, 20.0)
    assert math.isnan(takeoff.param4) and (mount.command, mount.z) == (205, 2.0)
    assert ms.fence == () and ms.rally == ()
    doc = json.loads(text)
    doc["geoFence"]["polygon"] = [[47.6, -122.0], [47.7, -122.0], [47.7, -122.1]]
    err = _error(qgc_plan.parse, json.dumps(doc, indent=4))
    assert err.field == "geoFence.version" and "current QGroundControl" in str(err)


def test_a_fence_polygon_must_say_whether_it_is_inclusion():
    doc = json.loads((DATA / "qgc_survey.plan").read_text())
    del doc["geoFence"]["polygons"][0]["inclusion"]
    err = _error(qgc_plan.parse, json.dumps(doc, indent=4))
    assert (err.field, err.message) == ("geoFence.polygons[0].inclusion", "missing")


# --- seeded corruption: every broken file gives the typed error with line and field ------------------

def _corrupt_wpl(rng: random.Random, text: str) -> str:
    lines = text.split("\n")
    k = rng.randrange(1, len(lines) - 1)
    cols = lines[k].split("\t")
    c = rng.randrange(len(cols))
    op = rng.randrange(6)
    if op == 0:
        del cols[c]
    elif op == 1:
        cols[c] = rng.choice(["x", "", "1_0", "1e", "0x1", "--2"])
    elif op == 2:
        cols[c] = rng.choice(["1e308", "1e400", "-inf", "99999999999", "2147483648"])
    elif op == 3:
        cols[c] = "nan" if c >= 8 else "NaN"
    elif op == 4:
        cols.insert(c, "0")
    else:
        return text[:rng.randrange(len(text))] + "\tx"
    lines[k] = "\t".join(cols)
    return "\n".join(lines)


def _corrupt_plan(rng: random.Random, text: str) -> str:
    doc = json.loads(text)
    paths = []

    def walk(node, path):
        paths.append(path)
        if isinstance(node, dict | list):
            children = node.items() if isinstance(node, dict) else enumerate(node)
        else:
            children = []
        for key, value in children:
            walk(value, (*path, key))
    walk(doc, ())
    path = rng.choice(paths[1:])
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if rng.random() < 0.3:
        del parent[path[-1]]
    else:
        parent[path[-1]] = rng.choice([None, "x", True, [], {}, [0, 0], 2**70, 1e308, -1, 95.0, 9999,
                                       [None] * 7])
    return json.dumps(doc, indent=2)


def _fence_and_rally() -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    fence = tuple(RawItem(seq=k, frame=0, command=5002, autocontinue=0, param1=3.0, x=672800000 + 1000 * k,
                          y=144000000 + 500 * (k % 2), mission_type=1) for k in range(3))
    fence += (RawItem(seq=3, frame=0, command=5003, autocontinue=0, param1=800.0, x=672800000, y=144000000,
                      mission_type=1),)
    rally = (RawItem(seq=0, frame=3, command=5100, autocontinue=0, x=672810000, y=144010000, z=80.0,
                     mission_type=2),)
    return fence, rally


@pytest.mark.parametrize("seed", range(4))
def test_corrupted_files_raise_the_typed_error_with_line_and_field(seed):
    rng = random.Random(seed)
    fence, rally = _fence_and_rally()
    wpl_text = wpl.dump(sample_mission())
    plan_text = qgc_plan.dump(MissionSet(mission=tuple(plan_mission()), fence=fence, rally=rally))
    for _ in range(60):
        cases = ((wpl.parse, _corrupt_wpl(rng, wpl_text)), (qgc_plan.parse, _corrupt_plan(rng, plan_text)))
        for parse, text in cases:
            try:
                got = parse(text)
            except MissionFileError as exc:
                assert exc.line is not None and exc.field, (str(exc), text)
                continue
            # a corruption that still reads (e.g. a changed param) must still give valid items
            items = got if isinstance(got, list) else [*got.mission, *got.fence, *got.rally]
            for item in items:
                assert math.isfinite(item.z) and -2**31 <= item.x < 2**31 and -2**31 <= item.y < 2**31
                MissionItem.from_raw(item)


def test_a_plan_nested_a_hundred_thousand_deep_is_a_sentence_not_a_recursion_error():
    err = _error(qgc_plan.parse, "[" * 100_000 + "]" * 100_000)
    assert err.field == "json" and "nested too deeply" in str(err)
