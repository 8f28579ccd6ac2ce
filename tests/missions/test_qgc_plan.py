from __future__ import annotations

import json
import math

import numpy as np
import pytest

from missions.formats import qgc_plan, read_mission_file, write_mission_file
from missions.formats.errors import MissionFileError
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionSet, RawItem, raw_items_equal
from tests.missions.conftest import plan_mission


def _fence_and_rally() -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    def vertex(seq, command, n, lat, lon):
        return RawItem(seq=seq, frame=0, command=command, autocontinue=0, param1=n, x=lat, y=lon,
                       mission_type=MISSION_TYPE_FENCE)
    fence = (
        vertex(0, 5001, 4, 672700000, 143900000), vertex(1, 5001, 4, 672700000, 144200000),
        vertex(2, 5001, 4, 672900000, 144200000), vertex(3, 5001, 4, 672900000, 143900000),
        vertex(4, 5002, 3, 672800123, 144000000), vertex(5, 5002, 3, 672800123, 144010000),
        vertex(6, 5002, 3, 672810000, 144005000),
        RawItem(seq=7, frame=0, command=5004, autocontinue=0, param1=35.5, x=672750000, y=144100000,
                mission_type=MISSION_TYPE_FENCE),
    )
    rally = (RawItem(seq=0, frame=3, command=5100, autocontinue=0, x=672810000, y=-144010000, z=80.0,
                     mission_type=MISSION_TYPE_RALLY),
             RawItem(seq=1, frame=3, command=5100, autocontinue=0, x=-1, y=1, z=60.25,
                     mission_type=MISSION_TYPE_RALLY))
    return fence, rally


def _mission_set() -> MissionSet:
    fence, rally = _fence_and_rally()
    return MissionSet(mission=tuple(plan_mission()), fence=fence, rally=rally)


def _same_set(a: MissionSet, b: MissionSet) -> bool:
    return all(raw_items_equal(getattr(a, k), getattr(b, k)) for k in ("mission", "fence", "rally"))


def test_round_trip_is_exact_for_mission_fence_and_rally():
    ms = _mission_set()
    text = qgc_plan.dump(ms, cruise_speed_m_s=18.0, hover_speed_m_s=5.0)
    assert _same_set(qgc_plan.parse(text), ms)
    doc = qgc_plan.parse_document(text)
    assert (doc.firmware_type, doc.vehicle_type, doc.cruise_speed_m_s) == (3, 1, 18.0)
    assert doc.home == (67.2800001, 14.4000009, 13.37)


def test_file_has_qgc_layout_with_null_for_unset_params():
    doc = json.loads(qgc_plan.dump(_mission_set()))
    assert (doc["fileType"], doc["version"], doc["mission"]["version"]) == ("Plan", 1, 2)
    items = doc["mission"]["items"]
    assert len(items) == len(plan_mission()) - 1  # home lives in plannedHomePosition
    assert items[1]["params"][3] is None and items[1]["type"] == "SimpleItem"
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
    assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True, False]
    assert doc["geoFence"]["circles"][0] == {"circle": {"center": [67.275, 14.41], "radius": 35.5},
                                             "inclusion": False, "version": 1}


def test_write_and_read_by_suffix(tmp_path):
    ms = _mission_set()
    written = write_mission_file(tmp_path / "m.plan", ms, cruise_speed_m_s=20.0)
    assert [p.name for p in written] == ["m.plan"]
    assert _same_set(read_mission_file(tmp_path / "m.plan"), ms)


def _f32(v: float) -> float:
    return float(np.float32(v))


def test_mavsdk_imports_our_plan_as_the_same_items(mavsdk_mission_raw):
    ms = _mission_set()
    imported = mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(qgc_plan.dump(ms))
    for ours, theirs in ((ms.mission, imported.mission_items), (ms.fence, imported.geofence_items),
                         (ms.rally, imported.rally_items)):
        assert len(theirs) == len(ours)
        for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            # MAVSDK writes home as MAV_FRAME_GLOBAL_INT (same datum as our GLOBAL) and marks the first
            # item of each list current; neither is stored in a .plan.
            frame = 0 if (a is ms.mission[0] and b.frame == 5) else b.frame
            assert (b.seq, frame, b.command, b.autocontinue, b.x, b.y, b.mission_type) == (
                a.seq, a.frame, a.command, a.autocontinue, a.x, a.y, a.mission_type), k
            for name in ("param1", "param2", "param3", "param4", "z"):
                u, v = getattr(a, name), getattr(b, name)
                assert (math.isnan(u) and math.isnan(v)) or _f32(u) == v, (k, name)  # float32 on the wire


QGC_WRITTEN = """{
    "fileType": "Plan",
    "geoFence": {"circles": [], "polygons": [], "version": 2},
    "groundStation": "QGroundControl",
    "mission": {
        "cruiseSpeed": 15,
        "firmwareType": 3,
        "globalPlanAltitudeMode": 1,
        "hoverSpeed": 5,
        "items": [
            {
                "AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 1,
                "autoContinue": true, "command": 22, "doJumpId": 1, "frame": 3,
                "params": [15, 0, 0, null, 47.3985099, 8.5451002, 50], "type": "SimpleItem"
            },
            {
                "autoContinue": true, "command": 178, "doJumpId": 2, "frame": 2,
                "params": [1, 12, -1, 0, 0, 0, 0], "type": "SimpleItem"
            }
        ],
        "plannedHomePosition": [47.3977419, 8.5455939, 487.989],
        "vehicleType": 1,
        "version": 2
    },
    "rallyPoints": {"points": [[47.39, 8.54, 30]], "version": 2},
    "version": 1
}"""


def test_reads_a_file_as_qgroundcontrol_writes_it():
    ms = qgc_plan.parse(QGC_WRITTEN)
    home, takeoff, speed = ms.mission
    assert (home.seq, home.command, home.x, home.z) == (0, 16, 473977419, 487.989)
    assert (takeoff.seq, takeoff.command, takeoff.param1) == (1, 22, 15.0)
    assert (takeoff.x, takeoff.y) == (473985099, 85451002)
    assert math.isnan(takeoff.param4)
    assert (speed.frame, speed.param2, speed.x) == (2, 12.0, 0)
    assert ms.rally[0].z == 30.0 and ms.fence == ()


def _bad(path_value: list, replace: object | None = None, *, delete: bool = False) -> str:
    doc = json.loads(QGC_WRITTEN)
    target = doc
    for key in path_value[:-1]:
        target = target[key]
    if delete:
        del target[path_value[-1]]
    else:
        target[path_value[-1]] = replace
    return json.dumps(doc, indent=4)


@pytest.mark.parametrize(("text", "field", "line"), [
    (_bad(["fileType"], "Mission"), "fileType", 1),
    (_bad(["version"], 2), "version", 1),
    (_bad(["mission", "version"], 1), "mission.version", 9),
    (_bad(["mission", "items", 1, "command"], 9999), "mission.items[1].command", 34),
    (_bad(["mission", "items", 1, "frame"], 99), "mission.items[1].frame", 34),
    (_bad(["mission", "items", 0, "params", 4], 95.0), "mission.items[0].params[4]", 15),
    (_bad(["mission", "items", 0, "params", 5], "8.5"), "mission.items[0].params[5]", 15),
    (_bad(["mission", "items", 0, "params"], [1, 2, 3]), "mission.items[0].params", 15),
    (_bad(["mission", "items", 0, "autoContinue"], 1), "mission.items[0].autoContinue", 15),
    (_bad(["mission", "items", 0, "command"], delete=True), "mission.items[0].command", 15),
    (_bad(["mission", "plannedHomePosition"], [47.3, 8.5]), "mission.plannedHomePosition", 51),
    (_bad(["rallyPoints", "points", 0], [47.39, 200.0, 30]), "rallyPoints.points[0]", 61),
    (_bad(["geoFence", "polygons"], [{"inclusion": True, "polygon": [[1, 2], [3, 4]], "version": 1}]),
     "geoFence.polygons[0].polygon", 6),
    ('{"fileType": "Plan",\n "version": 1,\n "mission": {"version": 2,\n "firmwareType": NaN}}',
     "mission.firmwareType", 3),
    ('{"fileType": "Plan",\n "version": 1,\n "mission": [', "json", 3),
])
def test_malformed_plans_name_line_and_field(text, field, line):
    with pytest.raises(MissionFileError) as info:
        qgc_plan.parse(text)
    assert (info.value.field, info.value.line) == (field, line), str(info.value)


def test_dump_refuses_what_a_plan_cannot_hold():
    ms = _mission_set()
    bad_home = MissionSet(mission=(RawItem(**{**vars(ms.mission[0]), "param1": 3.0}),) + ms.mission[1:])
    with pytest.raises(ValueError, match="home"):
        qgc_plan.dump(bad_home)
    short_polygon = MissionSet(mission=ms.mission, fence=ms.fence[:3])
    with pytest.raises(ValueError, match="polygon"):
        qgc_plan.dump(short_polygon)
    px4 = tuple(RawItem(**{**vars(i), "seq": i.seq - 1}) for i in ms.mission[1:])
    with pytest.raises(ValueError, match="plannedHomePosition"):
        qgc_plan.dump(MissionSet(mission=px4), firmware_type=12)


def test_px4_missions_have_no_home_item():
    ms = _mission_set()
    px4 = tuple(RawItem(**{**vars(i), "seq": i.seq - 1}) for i in ms.mission[1:])
    text = qgc_plan.dump(MissionSet(mission=px4), firmware_type=12, home=(67.28, 14.4, 5.0))
    assert raw_items_equal(qgc_plan.parse(text).mission, px4)


def test_survey_complex_items_are_read_as_their_simple_items():
    doc = json.loads(QGC_WRITTEN)
    survey = {"type": "ComplexItem", "complexItemType": "survey", "version": 5,
              "TransectStyleComplexItem": {"Items": [
                  {"type": "SimpleItem", "autoContinue": True, "command": 16, "doJumpId": 3, "frame": 3,
                   "params": [0, 0, 0, None, 47.4, 8.55, 60]},
                  {"type": "SimpleItem", "autoContinue": True, "command": 16, "doJumpId": 4, "frame": 3,
                   "params": [0, 0, 0, None, 47.41, 8.55, 60]}]}}
    doc["mission"]["items"].append(survey)
    ms = qgc_plan.parse(json.dumps(doc))
    assert [i.seq for i in ms.mission] == [0, 1, 2, 3, 4]
    assert [(i.command, i.x) for i in ms.mission[3:]] == [(16, 474000000), (16, 474100000)]
    doc["mission"]["items"][-1]["TransectStyleComplexItem"]["Items"][1]["command"] = 7777
    with pytest.raises(MissionFileError) as info:
        qgc_plan.parse(json.dumps(doc, indent=1))
    assert info.value.field == "mission.items[2].TransectStyleComplexItem.Items[1].command"


def test_for_autopilot_moves_home_in_or_out_and_needs_one_for_ardupilot():
    ms = _mission_set()
    ardupilot = qgc_plan.parse_document(qgc_plan.dump(ms))
    same, note = qgc_plan.for_autopilot(ardupilot, "ardupilot")
    assert note is None and _same_set(same, ms)
    px4, note = qgc_plan.for_autopilot(ardupilot, "px4")
    assert "not sent to PX4" in note and raw_items_equal(
        px4.mission, [RawItem(**{**vars(i), "seq": i.seq - 1}) for i in ms.mission[1:]])
    px4_file = qgc_plan.dump(px4, firmware_type=12, home=ardupilot.home)
    back, note = qgc_plan.for_autopilot(qgc_plan.parse_document(px4_file), "ardupilot")
    assert "plannedHomePosition goes first" in note and _same_set(back, ms)
    doc = json.loads(qgc_plan.dump(px4, firmware_type=12, home=ardupilot.home))
    del doc["mission"]["plannedHomePosition"]
    with pytest.raises(MissionFileError, match="plannedHomePosition"):
        qgc_plan.for_autopilot(qgc_plan.parse_document(json.dumps(doc)), "ardupilot")


def test_fence_and_rally_as_a_vehicle_reads_them_back_are_written_in_qgc_form():
    # ArduPilot reads fence and rally items back with autocontinue 1, and *_INT frames are their
    # float twins' datum: a downloaded fence must still make a .plan, and read back as QGC writes it.
    fence, rally = _fence_and_rally()
    downloaded = MissionSet(
        mission=tuple(plan_mission()),
        fence=tuple(RawItem(**{**vars(i), "autocontinue": 1, "frame": 5}) for i in fence),
        rally=tuple(RawItem(**{**vars(i), "autocontinue": 1, "frame": 6}) for i in rally))
    back = qgc_plan.parse(qgc_plan.dump(downloaded))
    assert raw_items_equal(back.fence, fence) and raw_items_equal(back.rally, rally)
    odd = (RawItem(**{**vars(fence[-1]), "seq": 0, "param2": 1.0}),)  # a circle with a param2
    with pytest.raises(ValueError, match="fence item 0 carries values a .plan cannot hold"):
        qgc_plan.dump(MissionSet(mission=downloaded.mission, fence=odd))
