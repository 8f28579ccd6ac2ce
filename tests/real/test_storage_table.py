"""Every entry of gcs/transfer/storage.py's table, checked on the real autopilot.

Each item goes up with distinctive values (fractions, negatives, values past a uint8 or uint16)
through pymavlink alone and is read back the same way; every field must come back exactly as the
table predicts, and `verify` must pass the pair. So a firmware that stores a field differently
from the table fails here, naming the command and field.
"""

from __future__ import annotations

import pytest

from gcs.transfer.compare import same_direction, verify
from gcs.transfer.storage import (
    ARDUPLANE_PARAMS,
    ARDUPLANE_UNSUPPORTED,
    FENCE_PARAM1,
    FIELDS,
    LOCATION_COMMANDS,
    PX4_GLOBAL_COMMANDS,
    PX4_MISSION_FRAME_COMMANDS,
    Kept,
    f32,
    readback,
    refusal,
    rule,
)
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, RawItem
from tests.real.autopilots import HOME
from tests.real.raw import RawLink

LAT, LON = int((HOME[0] + 0.004) * 1e7), int((HOME[1] + 0.003) * 1e7)
VALUES = [  # param1..4, z: fractions, negatives, past a byte, past a uint16
    (7.7, 300.25, -5.5, -3.3, 114.8),
    (-2.5, 70000.0, 260.9, 0.4, 1234.56),
    (1.5, 12.0, 30.0, 45.0, 80.5),  # ordinary values
]
MISSION_ACCEPTED, MISSION_UNSUPPORTED = 0, 3
HOME_ITEM = RawItem(seq=0, frame=0, command=16, x=int(HOME[0] * 1e7), y=int(HOME[1] * 1e7))


def _item(command: int, values: tuple[float, ...], seq: int, frame: int = 6, **kw: object) -> RawItem:
    p1, p2, p3, p4, z = values
    if command not in LOCATION_COMMANDS:
        frame = 2  # MAV_FRAME_MISSION: PX4 refuses a DO_ command in a global frame
    if command == 177:
        p1 = 1.0  # a jump target that exists; the repeat count varies
    return RawItem(seq=seq, frame=frame, command=command, param1=p1, param2=p2, param3=p3,
                   param4=p4, x=LAT, y=LON, z=z, **kw)


def _mismatches(sent: RawItem, got: RawItem, autopilot: str) -> list[str]:
    want = readback(sent, autopilot)
    out = []
    for name in FIELDS:
        w, g = getattr(want, name), getattr(got, name)
        if isinstance(w, float):
            w = f32(w)
        if rule(autopilot, sent, name).kept is Kept.DEGREES and same_direction(w, g):
            continue
        if w != g:
            out.append(f"cmd {sent.command} {name}: sent {getattr(sent, name)!r}, table says {w!r}, "
                       f"read {g!r}")
    return out


def _roundtrip(link: RawLink, items: list[RawItem], mission_type: int = 0) -> list[RawItem]:
    assert link.upload(items, mission_type) == MISSION_ACCEPTED, [i.command for i in items]
    return link.download_expecting([i.command for i in items], mission_type)


@pytest.mark.parametrize("values", VALUES, ids=["fractions", "past-uint", "ordinary"])
def test_arduplane_mission_items_read_back_as_the_table_says(ardu, values):
    problems = []
    with RawLink(ardu.connect_url) as link:
        for command in sorted(ARDUPLANE_PARAMS):
            # a DO_JUMP needs a target that exists and is not home
            sent = [HOME_ITEM, _item(16, values, 1), _item(command, values, 2)]
            got = _roundtrip(link, sent)
            problems += _mismatches(sent[2], got[2], "ardupilot")
            assert verify(sent, got, autopilot="ardupilot").verified, command
    assert problems == []


def test_arduplane_refuses_what_the_table_lists_as_unsupported(ardu):
    with RawLink(ardu.connect_url) as link:
        for command in sorted(ARDUPLANE_UNSUPPORTED):
            sent = [HOME_ITEM, _item(command, VALUES[0], 1)]
            assert link.upload(sent) == MISSION_UNSUPPORTED, command


def test_arduplane_frames_collapse_to_their_float_twins(ardu):
    with RawLink(ardu.connect_url) as link:
        for frame in (0, 3, 5, 6, 10, 11):
            sent = [HOME_ITEM, _item(16, VALUES[0], 1, frame=frame)]
            got = _roundtrip(link, sent)
            assert _mismatches(sent[1], got[1], "ardupilot") == [], frame
    assert LOCATION_COMMANDS >= {16, 21, 22}


def _fence(values: tuple[float, ...]) -> list[RawItem]:
    _, p2, p3, p4, z = values
    out = []
    for i, (dlat, dlon) in enumerate([(0, 0), (0, 60000), (40000, 60000), (40000, 0)]):
        out.append(RawItem(seq=i, frame=6, command=5001, param1=4.0, param2=p2, param3=p3, param4=p4,
                           x=LAT + dlat, y=LON + dlon, z=z, mission_type=MISSION_TYPE_FENCE))
    out.append(RawItem(seq=4, frame=6, command=5003, param1=150.7, param2=p2, x=LAT, y=LON, z=z,
                       mission_type=MISSION_TYPE_FENCE))
    out.append(RawItem(seq=5, frame=6, command=5000, param1=3.3, x=LAT + 20000, y=LON + 30000, z=z,
                       mission_type=MISSION_TYPE_FENCE))
    return out


def test_fence_and_rally_read_back_as_the_table_says(vehicle):
    problems = []
    with RawLink(vehicle.connect_url) as link:
        for values in VALUES:
            fence = _fence(values)
            got = _roundtrip(link, fence, MISSION_TYPE_FENCE)
            for sent, read in zip(fence, got, strict=True):
                problems += _mismatches(sent, read, vehicle.autopilot)
            assert verify(fence, got, autopilot=vehicle.autopilot).verified
            rally = [RawItem(seq=i, frame=3, command=5100, param1=values[0], param2=values[1],
                             x=LAT + 1000 * i, y=LON, z=values[4] - 34.0, mission_type=MISSION_TYPE_RALLY)
                     for i in range(2)]
            got = _roundtrip(link, rally, MISSION_TYPE_RALLY)
            for sent, read in zip(rally, got, strict=True):
                problems += _mismatches(sent, read, vehicle.autopilot)
            assert verify(rally, got, autopilot=vehicle.autopilot).verified
        link.clear(MISSION_TYPE_FENCE)
        link.clear(MISSION_TYPE_RALLY)
    assert set(FENCE_PARAM1) >= {5000, 5001, 5003}
    assert problems == []


@pytest.mark.parametrize("values", VALUES, ids=["fractions", "past-uint", "ordinary"])
def test_px4_mission_items_read_back_as_the_table_says(px4_vehicle, values):
    problems = []
    with RawLink(px4_vehicle.connect_url) as link:
        for command in sorted(ARDUPLANE_PARAMS):
            sent = [_item(16, values, 0), _item(command, values, 1)]
            if refusal("px4", sent[1]) is not None:
                continue
            got = _roundtrip(link, sent)
            for s, g in zip(sent, got, strict=True):
                problems += _mismatches(s, g, "px4")
            assert verify(sent, got, autopilot="px4").verified, command
    assert problems == []


def test_px4_answers_position_items_in_int_frames(px4_vehicle):
    with RawLink(px4_vehicle.connect_url) as link:
        for command in (16, 22, 21):
            for frame in (0, 3, 5, 6):
                sent = [_item(command, VALUES[2], 0, frame=frame)]
                got = _roundtrip(link, sent)
                assert _mismatches(sent[0], got[0], "px4") == [], (command, frame)
                assert got[0].frame == {0: 5, 3: 6}.get(frame, frame)


def test_px4_takes_exactly_the_commands_and_frames_refusal_allows(px4_vehicle):
    """DO_LAND_START in MAV_FRAME_MISSION (how QGroundControl sends a fixed-wing landing) must pass
    our pre-upload check, DO_LAND_START with a position must not, and so on for every command."""
    commands = sorted(set(ARDUPLANE_PARAMS) | PX4_GLOBAL_COMMANDS | PX4_MISSION_FRAME_COMMANDS
                      | {18, 30, 181, 183, 207})
    wrong = []
    with RawLink(px4_vehicle.connect_url) as link:
        for command in commands:
            for frame, p1 in ((2, 0.0), (6, 0.0), (2, 3.0), (6, 1.0)):
                if p1 and command not in (80, 201):
                    continue  # only DO_SET_ROI's param1 decides
                item = RawItem(seq=0, frame=frame, command=command, param1=p1, x=LAT, y=LON, z=50.0)
                accepted = link.upload([item]) == MISSION_ACCEPTED
                if accepted != (refusal("px4", item) is None):
                    wrong.append((command, frame, p1, "accepted" if accepted else "refused"))
        for frame in (1, 10, 11):
            item = RawItem(seq=0, frame=frame, command=16, x=LAT, y=LON, z=50.0)
            assert link.upload([item]) != MISSION_ACCEPTED and refusal("px4", item) is not None, frame
    assert wrong == [], wrong
