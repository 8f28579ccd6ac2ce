import math

import pytest
from shapely.geometry import Point, Polygon

from planning.geometry import as_polygon, corner_cutting_margin, corners_of, enlarge, thesis_margin


def test_as_polygon_names_what_is_wrong():
    with pytest.raises(ValueError, match="zone 3 needs at least 3 corners"):
        as_polygon([(0, 0), (1, 1)], name="zone 3")
    with pytest.raises(ValueError, match="not a simple polygon"):
        as_polygon([(0, 0), (10, 0), (0, 8), (6, 10)])  # edges cross
    with pytest.raises(ValueError, match="finite"):
        as_polygon([(0, 0), (1, math.inf), (0, 1)])
    with pytest.raises(ValueError, match="zero area"):
        as_polygon([(0, 0), (1, 1), (2, 2)])


def test_corners_are_counter_clockwise_without_repeat():
    cw = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)]
    out = corners_of(Polygon(cw))
    assert len(out) == 4 and Polygon(out).exterior.is_ccw and set(out) == set(cw)


def test_enlarge_keeps_squares_square_and_every_point_at_the_margin():
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    big = enlarge(sq, 2.5)
    assert sorted(big) == sorted([(-2.5, -2.5), (12.5, -2.5), (12.5, 12.5), (-2.5, 12.5)])
    assert enlarge(sq, 0.0) == corners_of(Polygon(sq))
    with pytest.raises(ValueError, match="margin"):
        enlarge(sq, -1.0)
    # non-convex: the L's notch shrinks, and the result holds the margin everywhere
    ell = [(0, 0), (30, 0), (30, 10), (10, 10), (10, 30), (0, 30)]
    grown = Polygon(enlarge(ell, 3.0))
    assert grown.buffer(1e-9).contains(Polygon(ell).buffer(3.0, quad_segs=32))
    assert grown.contains(Point(11.5, 11.5)) and not grown.contains(Point(14, 14))


def test_corner_cutting_margin():
    sq = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    assert corner_cutting_margin(20, 3, sq) == pytest.approx(thesis_margin(20, 3))
    assert thesis_margin(20, 3) == pytest.approx(21.213, abs=1e-3)  # (3.66): 30 sin 45
    # an equilateral triangle (60 deg) needs (L/2) cos 30; a reflex corner adds nothing
    tri = [(0.0, 0.0), (10.0, 0.0), (5.0, 5 * math.sqrt(3))]
    assert corner_cutting_margin(20, 3, tri) == pytest.approx(30 * math.cos(math.pi / 6))
    ell = [(0, 0), (30, 0), (30, 10), (10, 10), (10, 30), (0, 30)]
    assert corner_cutting_margin(20, 3, ell) == pytest.approx(thesis_margin(20, 3))
