from __future__ import annotations

import math

import pytest

from missions.items import MISSION_TYPE_FENCE, MissionItem, RawItem, raw_items_equal
from tests.missions.conftest import sample_mission


def test_every_raw_item_converts_to_a_mission_item_and_back_unchanged():
    raws = sample_mission() + [
        RawItem(seq=7, frame=0, command=5001, param1=4, param2=1, x=1, y=2, mission_type=MISSION_TYPE_FENCE),
        RawItem(seq=8, frame=3, command=16, param3=7.0, x=5, y=6, z=1.0),  # pass radius
        RawItem(seq=9, frame=2, command=178, param1=0, param2=18, param3=-1, param4=3.0),  # reserved slot
        RawItem(seq=10, frame=2, command=177, param1=2, param2=-1),  # DO_JUMP: no layout here
        RawItem(seq=11, frame=2, command=178, param1=0.5, param2=18),  # non-integer speed type
    ]
    back = [MissionItem.from_raw(r).to_raw(r.seq, r.mission_type) for r in raws]
    assert raw_items_equal(back, raws)


def test_named_fields_carry_units_and_none_for_nan():
    waypoint = MissionItem.from_raw(sample_mission()[2])
    assert waypoint.acceptance_radius_m == 12.5
    assert waypoint.yaw_deg is None  # NaN on the wire
    assert waypoint.lat_deg == -33.5012345 and waypoint.lon_deg == -179.9999999
    takeoff = MissionItem.from_raw(sample_mission()[1])
    assert (takeoff.pitch_deg, takeoff.alt_m) == (15.0, 100.0)
    speed = MissionItem.from_raw(sample_mission()[3])
    assert (speed.speed_type, speed.speed_m_s, speed.throttle_pct, speed.lat_deg) == (0, 22.0, -1.0, None)
    # a value in a slot the command leaves empty keeps the item raw rather than dropping it
    odd = MissionItem.from_raw(RawItem(seq=0, frame=2, command=178, param1=0, param2=18, param4=3.0))
    assert odd.params == (0.0, 18.0, 0.0, 3.0) and odd.speed_m_s is None


def test_mission_item_to_raw_writes_nan_for_unset_and_integers_for_degrees():
    item = MissionItem(command=16, lat_deg=67.2800001, lon_deg=14.4, alt_m=120.0, acceptance_radius_m=30.0)
    raw = item.to_raw(3)
    assert (raw.seq, raw.frame, raw.x, raw.y, raw.z, raw.param2) == (3, 6, 672800001, 144000000, 120.0, 30.0)
    assert math.isnan(raw.param1) and math.isnan(raw.param4)
    assert MissionItem.from_raw(raw) == item


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"command": 16, "lat_deg": 1.0, "lon_deg": 2.0, "yaw_deg": math.nan}, "yaw_deg is nan"),
    ({"command": 16, "lat_deg": 1.0}, "both lat_deg and lon_deg"),
    ({"command": 16, "lat_deg": 91.0, "lon_deg": 0.0}, "lat_deg 91.0"),
    ({"command": 16, "lat_deg": 1.0, "lon_deg": 2.0, "speed_m_s": 20.0}, "speed_m_s means nothing"),
])
def test_invalid_items_are_refused_naming_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MissionItem(**kwargs)


def test_keyword_only_and_frozen():
    with pytest.raises(TypeError):
        MissionItem(16)  # type: ignore[misc]
    item = MissionItem(command=20, frame=2)
    with pytest.raises(AttributeError):
        item.command = 21  # type: ignore[misc]
