"""Values that cannot go out in their MAVLink wire type are refused before anything is sent."""

from __future__ import annotations

import math

import pytest

from gcs.transfer.results import TransferError
from gcs.transfer.validate import validate_items
from missions.items import MISSION_TYPE_MISSION, RawItem


def _with(**kw: float) -> list[RawItem]:
    values = {"z": 50.0, **kw}
    return [RawItem(seq=0, frame=0, command=16, x=1, y=2),
            RawItem(seq=1, frame=3, command=16, x=673000000, y=144000000, **values)]


@pytest.mark.parametrize(("field", "value"), [("z", 1e39), ("z", 1e308), ("param1", -1e39),
                                              ("param4", math.inf), ("z", -math.inf)])
def test_a_value_past_float32_is_refused_naming_item_and_field(field, value):
    with pytest.raises(TransferError) as caught:
        validate_items(_with(**{field: value}), MISSION_TYPE_MISSION)
    message = str(caught.value)
    assert message.startswith(f"Item 1: {field} = ") and "float32" in message
    assert "Nothing was sent" in message


def test_nan_params_and_the_largest_float32_pass():
    validate_items(_with(param1=math.nan, param2=3.4028234663852886e38, z=-3.4e38), MISSION_TYPE_MISSION)
