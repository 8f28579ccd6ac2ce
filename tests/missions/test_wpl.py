from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil, mavwp
from pymavlink.dialects.v20 import ardupilotmega as mav20

from missions.formats import read_mission_file, wpl, write_mission_file
from missions.formats.errors import MissionFileError
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionSet, RawItem
from tests.missions.conftest import same_items, sample_mission

HOME = "0\t1\t0\t16\t0\t0\t0\t0\t67.2800001\t14.4000009\t13.37\t1"
WP = "1\t0\t3\t16\t0\t5\t0\t0\t67.29\t14.41\t100\t1"


def test_round_trip_is_exact_to_the_integer():
    items = sample_mission()
    text = wpl.dump(items)
    assert same_items(wpl.parse(text), items)
    assert "67.2800001\t14.4000009" in text
    assert "-33.5012345\t-179.9999999" in text


def test_dump_writes_twelve_tab_separated_columns_under_the_header():
    lines = wpl.dump(sample_mission()).splitlines()
    assert lines[0] == "QGC WPL 110"
    assert all(len(line.split("\t")) == 12 for line in lines[1:])


def test_pymavlink_mavwp_reads_our_file_as_the_same_items(tmp_path):
    items = sample_mission()
    path = tmp_path / "m.waypoints"
    write_mission_file(path, MissionSet(mission=tuple(items)))
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(items)
    for ours, theirs in zip(items, loader.wpoints, strict=True):
        assert (theirs.seq, theirs.frame, theirs.command, theirs.current, theirs.autocontinue) == (
            ours.seq, ours.frame, ours.command, ours.current, ours.autocontinue)
        for k in range(1, 5):
            a, b = getattr(ours, f"param{k}"), getattr(theirs, f"param{k}")
            assert (math.isnan(a) and math.isnan(b)) or a == b
        assert round(theirs.x * 1e7) == ours.x and round(theirs.y * 1e7) == ours.y
        assert theirs.z == ours.z


def test_we_read_what_pymavlink_writes(tmp_path):
    loader = mavwp.MAVWPLoader()
    for seq, (lat, lon) in enumerate([(67.28, 14.4), (67.2912345, 14.41)]):
        loader.add(mavutil.mavlink.MAVLink_mission_item_message(
            0, 0, seq, 3, 16, 0, 1, 0, 2.5, 0, 0, lat, lon, 100.0))
    path = tmp_path / "theirs.waypoints"
    loader.save(str(path))
    items = read_mission_file(path).mission
    # pymavlink writes %f, six decimals: 67.2912345 comes back as 67.291235 (~5 cm off), which is
    # why our writer does not.
    assert [(i.x, i.y, i.z, i.param2) for i in items] == [
        (672800000, 144000000, 100.0, 2.5), (672912350, 144100000, 100.0, 2.5)]


def test_fence_and_rally_go_to_side_files_that_pymavlink_reads_as_fence(tmp_path, monkeypatch):
    fence = tuple(RawItem(seq=k, frame=0, command=5002, param1=3, x=672800000 + k * 1000, y=144000000,
                          mission_type=MISSION_TYPE_FENCE) for k in range(3))
    rally = (RawItem(seq=0, frame=3, command=5100, x=672810000, y=144010000, z=80.0,
                     mission_type=MISSION_TYPE_RALLY),)
    ms = MissionSet(mission=tuple(sample_mission()), fence=fence, rally=rally)
    written = write_mission_file(tmp_path / "m.waypoints", ms)
    assert [p.name for p in written] == ["m.waypoints", "m.fence.waypoints", "m.rally.waypoints"]
    back = read_mission_file(tmp_path / "m.waypoints")
    assert same_items(back.mission, ms.mission) and back.fence == fence and back.rally == rally
    # pymavlink's fence loader only works in MAVLink 2 mode; switch it for this test alone.
    monkeypatch.setenv("MAVLINK20", "1")
    monkeypatch.setattr(mavutil, "mavlink", mav20)
    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(tmp_path / "m.fence.waypoints"))
    assert [(w.command, w.mission_type, round(w.x * 1e7)) for w in loader.wpoints] == [
        (5002, 1, i.x) for i in fence]


def test_a_set_written_without_a_fence_removes_the_side_file_of_an_earlier_one(tmp_path):
    fence = tuple(RawItem(seq=k, frame=0, command=5002, param1=3, x=672800000 + k * 1000, y=144000000,
                          mission_type=MISSION_TYPE_FENCE) for k in range(3))
    path = tmp_path / "m.waypoints"
    write_mission_file(path, MissionSet(mission=tuple(sample_mission()), fence=fence))
    assert (tmp_path / "m.fence.waypoints").exists()
    assert write_mission_file(path, MissionSet(mission=tuple(sample_mission()))) == [path]
    assert not (tmp_path / "m.fence.waypoints").exists()
    assert read_mission_file(path).fence == ()  # the old fence does not join the new mission
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.waypoints"]  # nothing parked is left


def test_a_failed_write_puts_the_earlier_side_file_back(tmp_path, monkeypatch):
    import missions.formats as formats

    fence = tuple(RawItem(seq=k, frame=0, command=5002, param1=3, x=672800000 + k * 1000, y=144000000,
                          mission_type=MISSION_TYPE_FENCE) for k in range(3))
    path = tmp_path / "m.waypoints"
    write_mission_file(path, MissionSet(mission=tuple(sample_mission()), fence=fence))
    before = {p.name: p.read_text() for p in tmp_path.iterdir()}
    real_replace = formats.os.replace

    def failing(src, dst):
        if str(dst) == str(path):
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(formats.os, "replace", failing)
    with pytest.raises(OSError):
        write_mission_file(path, MissionSet(mission=tuple(sample_mission()[:2])))
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == before  # the old set, whole


def _error(text: str) -> MissionFileError:
    with pytest.raises(MissionFileError) as info:
        wpl.parse(text)
    return info.value


@pytest.mark.parametrize(("body", "line", "field"), [
    ("QGC WPL 100\n" + HOME, 1, "header"),
    ("", 1, "header"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.rsplit("\t", 1)[0], 3, "AUTOCONTINUE"),
    ("QGC WPL 110\n" + HOME + "\n" + WP + "\t7", 3, "columns"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("67.29", "67,29"), 3, "LAT"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("\t5\t", "\tfive\t"), 3, "PARAM2"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("\t16\t", "\t9999\t"), 3, "COMMAND"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("67.29", "95.0"), 3, "LAT"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("14.41", "-180.5"), 3, "LON"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("67.29", "nan"), 3, "LAT"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("\t100\t", "\tNaN\t"), 3, "ALT"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("\t5\t", "\tinf\t"), 3, "PARAM2"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("1\t0\t3", "4\t0\t3", 1), 3, "INDEX"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("1\t0\t3", "1\t0\t42", 1), 3, "COORD_FRAME"),
    ("QGC WPL 110\n" + HOME + "\n" + WP.replace("1\t0\t3", "1\t2\t3", 1), 3, "CURRENT_WP"),
    ("QGC WPL 110\n" + HOME + "\n# comment\n\n" + WP.replace("\t16\t", "\t5001\t"), 5, "COMMAND"),
])
def test_malformed_files_name_line_and_field(body, line, field):
    err = _error(body)
    assert (err.line, err.field) == (line, field), str(err)
    assert f"line {line}" in str(err)


def test_a_bad_file_on_disk_raises_with_its_path_and_loses_nothing(tmp_path):
    path = tmp_path / "bad.waypoints"
    path.write_text("QGC WPL 110\n" + HOME + "\n" + WP.replace("67.29", "95.0") + "\n")
    with pytest.raises(MissionFileError, match=r"bad\.waypoints, line 3, field LAT"):
        read_mission_file(path)
    assert path.read_text().count("\n") == 3


def test_nan_params_mean_unset_and_survive_a_round_trip():
    items = wpl.parse("QGC WPL 110\n" + HOME + "\n" + WP.replace("\t5\t0\t0\t", "\t5\t0\tnan\t"))
    assert math.isnan(items[1].param4)
    assert "nan" in wpl.dump(items)


def test_mission_planner_line_endings_and_old_home_command():
    items = wpl.parse("QGC WPL 110\r\n" + HOME.replace("\t16\t", "\t0\t") + "\r\n" + WP + "\r\n")
    assert [i.command for i in items] == [16, 16]
    assert items[0].x == 672800001


def test_dump_refuses_out_of_sequence_items():
    with pytest.raises(ValueError, match="seq"):
        wpl.dump([RawItem(seq=1, frame=3, command=16)])


def test_mavsdk_imports_our_waypoints_file_as_the_same_items(mavsdk_mission_raw):
    items = sample_mission()
    imported = mavsdk_mission_raw.import_mission_planner_mission_from_string(wpl.dump(items))
    got = imported.mission_items
    # MAVSDK 4.1, talking to ArduPilot, puts a home copied from the first line in front of the file's
    # own home line (mission_import.cpp) and renumbers current; everything else must be ours.
    assert len(got) == len(items) + 1
    assert (got[0].x, got[0].y, got[0].command) == (items[0].x, items[0].y, 16)
    for ours, theirs in zip(items, got[1:], strict=True):
        assert (theirs.seq - 1, theirs.frame, theirs.command, theirs.autocontinue, theirs.x, theirs.y) == (
            ours.seq, ours.frame, ours.command, ours.autocontinue, ours.x, ours.y)
        for name in ("param1", "param2", "param3", "param4", "z"):
            a, b = getattr(ours, name), getattr(theirs, name)
            assert (math.isnan(a) and math.isnan(b)) or float(np.float32(a)) == b, name


def test_a_first_line_that_cannot_be_home_is_named():
    items = sample_mission()
    assert wpl.not_a_home_line(items) is None and wpl.not_a_home_line([]) is None
    px4_layout = [RawItem(**{**vars(i), "seq": i.seq - 1}) for i in items[1:]]  # starts with the takeoff
    assert "line 2 holds MAV_CMD_NAV_TAKEOFF in frame 3" in wpl.not_a_home_line(px4_layout)
    relative = [RawItem(**{**vars(items[2]), "seq": 0})]  # a waypoint above home is not home
    assert "frame 3" in wpl.not_a_home_line(relative)
