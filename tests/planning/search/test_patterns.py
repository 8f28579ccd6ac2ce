import math

import pytest

from planning.search import iamsar
from planning.search.plan_search import closest_approach, plan_search
from planning.search.spec import parse_search
from tests.planning.search.conftest import make_problem


def test_expanding_square_legs_grow_by_track_spacing():
    from shapely.geometry import Point

    pts = iamsar.expanding_square((0.0, 0.0), Point(0, 0).buffer(400), 100.0, 0.8, 0.0)
    legs = [math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False)]
    s = 160.0
    assert legs[:6] == pytest.approx([s, s, 2 * s, 2 * s, 3 * s, 3 * s])


def test_sector_search_is_three_closed_triangles():
    pts = iamsar.sector((10.0, 20.0), 300.0, 0.3)
    assert len(pts) == 10
    for k in (3, 6, 9):
        assert pts[k] == pytest.approx((10.0, 20.0))
    assert all(math.dist(a, b) == pytest.approx(300.0) for a, b in zip(pts, pts[1:], strict=False))


@pytest.mark.parametrize(
    "table, minimum",
    [
        ({"pattern": "expanding_square", "center": [425.0, 300.0], "radius": 300.0, "camera_range": 100.0},
         0.95),
        ({"pattern": "parallel_track", "area": [0.0, 50.0, 850.0, 550.0], "camera_range": 100.0}, 0.99),
        ({"pattern": "spiral", "center": [425.0, 300.0], "radius": 300.0, "camera_range": 100.0}, 0.99),
        ({"pattern": "sector", "center": [425.0, 300.0], "radius": 250.0, "camera_range": 120.0}, 0.95),
        ({"pattern": "creeping_line", "area": [0.0, 50.0, 850.0, 550.0], "camera_range": 100.0}, 0.99),
    ],
)
def test_track_patterns_cover_for_two_uavs(two_uavs, table, minimum):
    plan = plan_search(two_uavs, parse_search(table))
    assert plan.extra["coverage"]["fraction"] >= minimum
    assert closest_approach(plan.uavs) >= two_uavs.planner.separation
    for u, p in zip(two_uavs.uavs, plan.uavs, strict=True):
        assert math.dist((p.samples[-1].x, p.samples[-1].y), u.base) < 1e-6


def test_shared_base_is_separated_by_holding():
    prob = make_problem((0.0, 0.0), (0.0, 0.0), separation=30.0)
    plan = plan_search(prob, parse_search({"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 200.0,
                                           "planner": "heuristic"}))
    assert closest_approach(plan.uavs) >= 30.0
    assert any("later" in n for n in plan.extra["notes"])
