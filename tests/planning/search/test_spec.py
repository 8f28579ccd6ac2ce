import math

import pytest

from planning.search.spec import SearchSpecError, parse_search

RECT = [0.0, 50.0, 850.0, 550.0]


def test_rectangle_and_defaults():
    s = parse_search({"area": RECT, "camera_range": 200.0})
    assert s.pattern == "lawnmower" and s.gamma == 0.8 and s.order == "free"
    assert s.area.area == pytest.approx(850 * 500)


def test_camera_range_from_half_angle_and_altitude():
    s = parse_search({"area": RECT, "camera_half_angle_deg": 45.0, "altitude": 150.0})
    assert s.camera_range == pytest.approx(150.0 * math.tan(math.radians(45.0)))  # 7.41


@pytest.mark.parametrize(
    "table, field",
    [
        ({"area": [0.0, 0.0, 0.0, 100.0], "camera_range": 100.0}, "area"),  # empty
        ({"area": [10.0, 0.0, 0.0, 100.0], "camera_range": 100.0}, "area"),  # inverted
        ({"polygon": [[0, 0], [100, 100], [100, 0], [0, 100]], "camera_range": 100.0}, "polygon"),  # bow tie
        ({"polygon": [[0, 0], [100, 0]], "camera_range": 100.0}, "polygon"),
        ({"area": RECT, "camera_range": 0.0}, "camera_range"),
        ({"area": RECT, "camera_range": -5.0}, "camera_range"),
        ({"area": RECT}, "camera_range"),
        ({"area": RECT, "camera_half_angle_deg": 95.0, "altitude": 100.0}, "camera_half_angle_deg"),
        ({"area": RECT, "camera_range": 100.0, "gamma": 1.5}, "gamma"),
        ({"area": RECT, "camera_range": 100.0, "order": "random"}, "order"),
        ({"area": RECT, "camera_range": 100.0, "pattern": "zigzag"}, "pattern"),
        ({"area": RECT, "camera_range": 100.0, "colour": "red"}, "colour"),
        ({"camera_range": 100.0}, "area"),
        ({"pattern": "spiral", "camera_range": 100.0, "radius": 300.0}, "center"),
        ({"area": RECT, "camera_range": 100.0, "target_speed": -1.0}, "target_speed"),
    ],
)
def test_bad_fields_are_named(table, field):
    with pytest.raises(SearchSpecError) as err:
        parse_search(table)
    assert err.value.field == field
    assert f"[search] {field}" in str(err.value)


def test_self_intersection_is_explained():
    with pytest.raises(SearchSpecError, match="Self-intersection"):
        parse_search({"polygon": [[0, 0], [100, 100], [100, 0], [0, 100]], "camera_range": 50.0})


def test_spiral_datum_defaults_area_to_disc():
    s = parse_search({"pattern": "spiral", "center": [425.0, 300.0], "radius": 300.0, "camera_range": 100.0})
    assert s.area.area == pytest.approx(math.pi * 300.0 ** 2, rel=1e-3)
