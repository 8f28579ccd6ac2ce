"""The pre-upload check refuses what the autopilot would refuse, and only that.

Both tables (gcs/transfer/storage.py's `refusal` and sitl's Px4Store) are checked against real PX4
in tests/real; here they are held to each other and the operator's message is checked.
"""

from __future__ import annotations

import pytest

from gcs.transfer.results import TransferError
from gcs.transfer.storage import PX4_GLOBAL_COMMANDS, PX4_MISSION_FRAME_COMMANDS, refusal
from gcs.transfer.validate import validate_items
from missions.items import MISSION_TYPE_MISSION, RawItem
from sitl.mission_store import Px4Store

LAT, LON = 473977420, 85455940


def _item(command: int, frame: int, seq: int = 0, param1: float = 0.0) -> RawItem:
    return RawItem(seq=seq, frame=frame, command=command, param1=param1, x=LAT, y=LON, z=50.0)


def test_a_qgc_fixed_wing_landing_pattern_passes_for_px4():
    # DO_LAND_START in MAV_FRAME_MISSION, then the approach and the landing, as QGC writes it
    items = [_item(22, 3), _item(16, 3, 1), _item(189, 2, 2), _item(16, 3, 3), _item(21, 3, 4)]
    validate_items(items, MISSION_TYPE_MISSION, autopilot="px4")


@pytest.mark.parametrize(("item", "said"), [
    (_item(189, 6, 1), "MAV_CMD_DO_LAND_START (189) in frame 6, only in MAV_FRAME_MISSION (2)"),
    (_item(178, 3, 1), "MAV_CMD_DO_CHANGE_SPEED (178) in frame 3, only in MAV_FRAME_MISSION (2)"),
    (_item(18, 3, 1), "MAV_CMD_NAV_LOITER_TURNS (18) in a mission"),
    (_item(16, 10, 1), "(16) in frame 10 (only 0, 2, 3, 5 and 6)"),
    (_item(201, 6, 1, param1=1.0), "with ROI mode (param1) 1 in frame 6"),
])
def test_px4_refusals_name_the_item_and_why(item, said):
    with pytest.raises(TransferError) as caught:
        validate_items([_item(16, 3), item], MISSION_TYPE_MISSION, autopilot="px4")
    message = str(caught.value)
    assert message.startswith("Item 1: PX4 does not support") and said in message
    assert "Nothing was sent" in message


def test_arduplane_keeps_its_own_list():
    validate_items([_item(16, 0), _item(189, 2, 1)], MISSION_TYPE_MISSION, autopilot="ardupilot")
    with pytest.raises(TransferError, match=r"Item 1: ArduPlane does not support .*\(176\) in a mission"):
        validate_items([_item(16, 0), _item(176, 2, 1)], MISSION_TYPE_MISSION, autopilot="ardupilot")


def test_sitl_px4_store_refuses_exactly_what_the_pre_upload_check_refuses():
    store = Px4Store()
    disagree = []
    for command in sorted(PX4_GLOBAL_COMMANDS | PX4_MISSION_FRAME_COMMANDS | {18, 30, 176, 181, 5001, 5100}):
        for frame in (0, 1, 2, 3, 5, 6, 10, 11):
            for param1 in (0.0, 1.0, 3.0):
                item = _item(command, frame, param1=param1)
                ours = store.convert(item)[0] == 0
                if ours != (refusal("px4", item) is None):
                    disagree.append((command, frame, param1, ours))
    assert disagree == []
