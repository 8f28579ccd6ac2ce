import math

import pytest
from shapely.geometry import Polygon, box

from planning.search import lawnmower
from planning.search.coverage import certify
from planning.search.plan_search import plan_search
from planning.search.spec import parse_search

AREA = box(0.0, 50.0, 850.0, 550.0)


@pytest.mark.parametrize("r_cam", [200.0, 178.0])
def test_first_waypoint_and_spacing_follow_6_6_to_6_10(r_cam):
    gamma = 0.8
    runs = lawnmower.lanes(AREA, r_cam, gamma)
    off, step = r_cam * math.sqrt(gamma / 2), 2 * r_cam * gamma
    assert runs[0][0] == pytest.approx((0.0 + off, 50.0 + off))  # 6.6, 6.7
    xs = [run[0][0] for run in runs]
    for k, (a, b) in enumerate(zip(xs, xs[1:], strict=False)):
        if k < len(xs) - 2:
            assert b - a == pytest.approx(step)  # 6.9
        else:  # the last column: a full step, or pulled back inside the area
            assert b - a == pytest.approx(step) or b == pytest.approx(850.0 - off)
    for k, run in enumerate(runs):
        ys = [p[1] for p in run]
        d = [b - a for a, b in zip(ys, ys[1:], strict=False)]
        sign = 1 if k % 2 == 0 else -1  # 6.8 up on odd columns, 6.10 down on even ones (6.11)
        assert all(sign * v > 0 for v in d)
        assert all(abs(v) <= step + 1e-9 for v in d)
        assert max(ys) + off >= 550.0 - 1e-9 and min(ys) - off <= 50.0 + 1e-9  # edges within reach
    assert all(AREA.covers(_pt(p)) for run in runs for p in run)


def _pt(p):
    from shapely.geometry import Point

    return Point(p)


def test_thesis_case_grid():
    # r_cam 200: three columns of two (x 126.5, 446.5, 766.5); 178: four columns, the last pulled in.
    assert len(lawnmower.waypoints(AREA, 200.0, 0.8)) == 6
    assert len(lawnmower.waypoints(AREA, 178.0, 0.8)) == 8


def test_non_convex_polygon_splits_columns_and_is_covered(one_uav):
    u_shape = Polygon([(0, 0), (900, 0), (900, 900), (600, 900), (600, 300), (300, 300), (300, 900),
                       (0, 900)])
    runs = lawnmower.lanes(u_shape, 100.0, 0.8)
    # A column whose strip (x +- 80 m) lies inside the notch stops below it.
    middle = [run for run in runs if 380 < run[0][0] < 520]
    assert middle and all(max(p[1] for p in run) < 300 for run in middle)
    assert all(u_shape.distance(_pt(p)) <= 100.0 for run in runs for p in run)
    spec = parse_search({"polygon": [list(p) for p in u_shape.exterior.coords][:-1], "camera_range": 100.0,
                         "planner": "heuristic"})
    plan = plan_search(one_uav, spec)
    assert plan.extra["coverage"]["fraction"] >= 0.99


def test_heuristic_plan_covers_and_thinned_plan_is_caught(one_uav):
    spec = parse_search({"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 200.0, "planner": "heuristic"})
    plan = plan_search(one_uav, spec)
    assert plan.extra["coverage"]["fraction"] >= 0.99
    # Thinned: keep only the samples up to half the flight.
    path = plan.uavs[0]
    half = path.__class__(name=path.name, samples=path.samples[: len(path.samples) // 2])
    assert certify([half], spec.area, 200.0).fraction < 0.9
