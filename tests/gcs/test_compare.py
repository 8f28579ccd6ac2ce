import math
from dataclasses import replace

import pytest

from gcs.transfer.compare import compare, describe, describe_ignored, verify
from gcs.transfer.storage import readback
from missions.items import RawItem

WP = RawItem(seq=1, frame=6, command=16, param1=3.0, param2=2.4, param3=7.6, param4=math.nan,
             x=473977420, y=85455940, z=50.127)
HOME = RawItem(seq=0, frame=0, command=16, x=1, y=2, z=3)
# What ArduPlane gives back for WP: frame 6 -> 3, radii truncated to whole metres, hold time and yaw
# not kept, altitude in whole centimetres.
WP_READ = replace(WP, frame=3, param1=0.0, param2=2.0, param3=7.0, param4=0.0, z=50.12)


def test_identical_is_verified_on_px4():
    assert compare([HOME, WP], [HOME, WP], autopilot="px4") == []


def test_what_ardupilot_does_is_accepted():
    vehicle_home = replace(HOME, x=999, y=888, z=488.0)
    assert compare([HOME, WP], [vehicle_home, WP_READ], autopilot="ardupilot") == []
    assert compare([], [vehicle_home], autopilot="ardupilot") == []  # empty mission keeps home


def test_ardupilot_changes_are_not_accepted_from_px4():
    diffs = compare([HOME, WP], [HOME, WP_READ], autopilot="px4")
    assert {d.field for d in diffs} == {"frame", "param1", "param2", "param3", "param4", "z"}
    assert compare([HOME, WP], [replace(HOME, x=5), WP], autopilot="px4")[0].field == "x"


@pytest.mark.parametrize("field, bad", [
    ("x", replace(WP_READ, x=WP.x + 1)),
    ("z", replace(WP_READ, z=50.14)),  # more than the centimetre ArduPilot's storage can take
    ("command", replace(WP_READ, command=17)),
    ("frame", replace(WP_READ, frame=10)),
    ("param2", replace(WP_READ, param2=3.0)),  # a whole metre, but not what 2.4 becomes
    ("param1", replace(WP_READ, param1=2.0)),  # neither sent nor what plane keeps (nothing)
    ("autocontinue", replace(WP_READ, autocontinue=0)),
])
def test_anything_else_is_a_difference(field, bad):
    diffs = compare([HOME, WP], [HOME, bad], autopilot="ardupilot")
    assert [d.field for d in diffs] == [field]


def test_ardupilot_storage_per_command():
    speed = RawItem(seq=2, frame=2, command=178, param1=1.7, param2=18.5, param3=-1.0, x=5, y=6, z=7.0)
    assert readback(speed) == replace(speed, frame=0, param1=1.0, param3=-1.0, x=0, y=0, z=0.0)
    jump = RawItem(seq=3, frame=2, command=177, param1=1.0, param2=-1.0)
    assert readback(jump) == replace(jump, frame=0)
    loiter = RawItem(seq=4, frame=3, command=17, param3=-60.5, x=1, y=2, z=100.0)
    assert readback(loiter).param3 == -60.0
    fence = RawItem(seq=0, frame=5, command=5001, param1=4.0, x=1, y=2, z=12.0, mission_type=1)
    assert readback(fence) == replace(fence, frame=0, z=0.0, autocontinue=0)
    rally = RawItem(seq=0, frame=6, command=5100, x=1, y=2, z=80.9, mission_type=2)
    assert readback(rally) == replace(rally, frame=3, z=80.0, autocontinue=0)
    unknown = RawItem(seq=5, frame=3, command=31000, param1=1.5)
    assert readback(unknown) == unknown


def test_ardupilot_altitude_is_centimetres_in_float32():
    # Seen on ArduPlane 4.7: 114.8 reads back as 11480 cm * 0.01f, not as float32(114.8).
    assert readback(replace(WP, z=114.8)).z == 114.79999542236328
    assert readback(replace(WP, z=1234.56)).z == 1234.5599365234375
    assert compare([HOME, replace(WP, z=114.8)], [HOME, replace(WP_READ, z=114.79999542236328)],
                   autopilot="ardupilot") == []


def test_fields_the_firmware_drops_are_told_not_failed():
    takeoff = RawItem(seq=1, frame=6, command=22, param1=15.0, x=1, y=2, z=100.0)
    check = verify([HOME, takeoff], [HOME, replace(takeoff, param1=0.0)], autopilot="px4")
    assert check.verified
    assert [(i.command, i.field) for i in check.ignored] == [(22, "param1")]
    assert describe_ignored(check.ignored, "px4") == [
        "PX4 does not store the pitch (param1) of NAV_TAKEOFF: item 1 read back 0 where 15 was sent; "
        "the rest of the item is verified."]
    # A value that is neither the one sent nor the one the firmware keeps is still a difference.
    assert not verify([HOME, takeoff], [HOME, replace(takeoff, param1=7.0)], autopilot="px4").verified
    # Stored as sent is always accepted, even where the table expects the firmware to drop it.
    assert verify([HOME, takeoff], [HOME, takeoff], autopilot="px4").ignored == []


def test_fence_and_rally_autocontinue_mean_nothing():
    vertex = RawItem(seq=0, frame=5, command=5001, param1=3.0, x=1, y=2, mission_type=1, autocontinue=1)
    for autopilot in ("ardupilot", "px4"):
        assert verify([vertex], [replace(vertex, autocontinue=0, frame=0)], autopilot=autopilot).verified \
            or autopilot == "px4"
    assert not verify([vertex], [replace(vertex, x=3)], autopilot="ardupilot").verified


def test_float32_rounding_and_nan():
    a = replace(WP, param4=0.1)
    b = replace(WP, param4=0.10000000149011612)  # float32(0.1)
    assert compare([HOME, a], [HOME, b], autopilot="px4") == []
    assert compare([HOME, WP], [HOME, WP], autopilot="px4") == []  # NaN == NaN for unset params
    assert compare([HOME, WP], [HOME, replace(WP, param4=0.0)], autopilot="px4")[0].field == "param4"


def test_count_and_description():
    diffs = compare([HOME, WP], [HOME], autopilot="ardupilot")
    assert describe(diffs) == "the item count: sent 2, read back 1"


def test_restore_nudge_makes_ardupilot_store_its_own_readback_exactly():
    from gcs.transfer.storage import for_restore

    for z in (80.67, 80.66999816894531, -12.35, 0.0, 123.45):
        stored_once = readback(replace(WP, z=z))
        again = readback(for_restore(stored_once))
        assert again.z == stored_once.z, z
    first = readback(replace(WP, z=2.675))  # stored as 2.67 (float32 2.6699998...)
    assert readback(first).z != first.z  # sent again as read, it would become 2.66: the drift
    assert readback(for_restore(first)).z == first.z
