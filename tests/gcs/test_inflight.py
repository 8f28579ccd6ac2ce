"""The re-planned mission keeps the slots the vehicle is flying (in-place storage)."""

from gcs.flight.inflight import keep_flown_prefix
from missions.items import MissionSet, RawItem


def items(n: int, base: int, first_seq: int = 0) -> tuple[RawItem, ...]:
    return tuple(RawItem(seq=first_seq + i, frame=3, command=16, x=base + i, y=base + i, z=50.0)
                 for i in range(n))


def test_items_up_to_the_current_one_are_kept_and_the_new_route_follows():
    old = MissionSet(mission=items(8, 1000))
    new = MissionSet(mission=items(5, 2000))  # seq 0 is home, 1..4 the new route
    merged, index_map = keep_flown_prefix(old, 3, new, {1: 10, 2: 11, 4: 13})
    assert merged.mission[:4] == old.mission[:4]  # home and items 1-3 (3 is being flown): as they were
    assert [i.seq for i in merged.mission] == list(range(8))
    assert [i.x for i in merged.mission[4:]] == [2001, 2002, 2003, 2004]
    assert index_map == {4: 10, 5: 11, 7: 13}


def test_before_any_item_is_flown_the_new_mission_goes_as_it_is():
    old = MissionSet(mission=items(8, 1000))
    new = MissionSet(mission=items(5, 2000))
    assert keep_flown_prefix(old, 0, new, {1: 3}) == (new, {1: 3})
    assert keep_flown_prefix(MissionSet(), 5, new, {1: 3}) == (new, {1: 3})
