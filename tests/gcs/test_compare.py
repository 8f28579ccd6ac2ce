import math
from dataclasses import replace

from gcs.transfer.compare import compare, describe
from missions.items import RawItem

WP = RawItem(seq=1, frame=6, command=16, param2=2.4, param3=7.6, x=473977420, y=85455940, z=50.1)
HOME = RawItem(seq=0, frame=0, command=16, x=1, y=2, z=3)


def test_identical_is_verified_everywhere():
    for autopilot in ("ardupilot", "px4"):
        assert compare([HOME, WP], [HOME, WP], autopilot=autopilot) == []


def test_ardupilot_changes_are_accepted():
    vehicle_home = replace(HOME, x=999, y=888, z=488.0)
    readback = replace(WP, frame=3, param2=2.0, param3=8.0)
    assert compare([HOME, WP], [vehicle_home, readback], autopilot="ardupilot") == []


def test_ardupilot_changes_are_not_accepted_from_px4():
    readback = replace(WP, frame=3, param2=2.0)
    diffs = compare([HOME, WP], [HOME, readback], autopilot="px4")
    assert {d.field for d in diffs} == {"frame", "param2"}
    assert compare([HOME, WP], [replace(HOME, x=5), WP], autopilot="px4")[0].field == "x"


def test_anything_else_is_a_difference():
    cases = {
        "x": replace(WP, x=WP.x + 1),
        "z": replace(WP, z=50.2),
        "command": replace(WP, command=17),
        "frame": replace(WP, frame=10),
        "param2": replace(WP, param2=4.0),  # rounding, but not of 2.4
        "param1": replace(WP, param1=1.0),
    }
    for field, bad in cases.items():
        diffs = compare([HOME, WP], [HOME, bad], autopilot="ardupilot")
        assert [d.field for d in diffs] == [field], field
    loiter = replace(WP, command=17)
    diffs = compare([HOME, loiter], [HOME, replace(loiter, param2=2.0)], autopilot="ardupilot")
    assert diffs[0].field == "param2"


def test_float32_rounding_and_nan():
    a = replace(WP, param4=0.1)
    b = replace(WP, param4=0.10000000149011612)  # float32(0.1)
    assert compare([HOME, a], [HOME, b], autopilot="px4") == []
    nan = replace(WP, param4=math.nan)
    assert compare([HOME, nan], [HOME, nan], autopilot="px4") == []
    assert compare([HOME, nan], [HOME, replace(WP, param4=0.0)], autopilot="px4")[0].field == "param4"


def test_count_and_description():
    diffs = compare([HOME, WP], [HOME], autopilot="ardupilot")
    assert describe(diffs) == "the item count: sent 2, read back 1"
