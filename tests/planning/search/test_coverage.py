import math

import pytest
from shapely.geometry import box

from planning.plan import Sample, UavPath
from planning.search.coverage import certify


def _path(points, speed=10.0, name="u"):
    samples, t = [], 0.0
    for i, (x, y) in enumerate(points):
        if i:
            t += math.dist(points[i - 1], (x, y)) / speed
        samples.append(Sample(t=t, x=x, y=y, vx=0.0, vy=0.0))
    return UavPath(name=name, samples=tuple(samples))


def test_straight_pass_sees_its_swath_once():
    area = box(0, 0, 1000, 1000)
    c = certify([_path([(0.0, 500.0), (1000.0, 500.0)])], area, 100.0)
    assert c.seen_area_m2 == pytest.approx(1000 * 200, rel=1e-3)  # caps fall outside the area
    assert c.fraction == pytest.approx(0.2, rel=1e-3)
    assert c.overlap_fraction == pytest.approx(0.0, abs=0.01)
    # First seen at t=0 (the start is inside); the swath's far corners only when the UAV reaches
    # x = 1000 m at 100 s (less half a grid cell).
    assert c.first_seen_s == 0.0 and c.last_seen_s == pytest.approx(100.0, abs=5.0)


def test_there_and_back_is_all_overlap_and_a_second_uav_counts_too():
    area = box(0, 400, 1000, 600)
    back = certify([_path([(0.0, 500.0), (1000.0, 500.0), (0.0, 500.0)])], area, 100.0)
    assert back.fraction == pytest.approx(1.0, abs=1e-3)
    assert back.overlap_fraction > 0.9
    two = certify([_path([(0.0, 500.0), (1000.0, 500.0)], name="a"),
                   _path([(1000.0, 500.0), (0.0, 500.0)], name="b")], area, 100.0)
    assert two.overlap_fraction > 0.95


def test_disjoint_lanes_leave_a_measured_gap():
    area = box(0, 0, 1000, 500)
    lanes = _path([(0, 100), (1000, 100), (1000, 400), (0, 400)])  # 300 m apart, camera 100 m
    c = certify([lanes], area, 100.0)
    # Seen: two 200 m swaths (y 0-200 and 300-500) plus the connecting leg's part of the gap.
    assert c.fraction == pytest.approx((2 * 200 * 1000 + 100 * 100) / 500_000, rel=0.01)
    with pytest.raises(ValueError):
        certify([lanes], area, 0.0)
