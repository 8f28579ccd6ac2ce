"""Obstacles inside the search area: the lawnmower tour goes around them, never through."""

import dataclasses
import math

from shapely.geometry import LineString, Point

from planning.problem import Obstacle
from planning.safety import check_plan
from planning.search.plan_search import plan_search
from planning.search.spec import parse_search
from planning.search.timing import Limits, line
from planning.search.track_bypass import bypass_obstacles
from tests.planning.search.conftest import make_problem

AREA = {"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 178.0, "planner": "heuristic"}


def with_obstacles(problem, *boxes):
    blocks = tuple(Obstacle(polygon=((x0, y0), (x1, y0), (x1, y1), (x0, y1))) for x0, y0, x1, y1 in boxes)
    return dataclasses.replace(problem, obstacles=blocks)


def test_tour_routes_around_an_obstacle_and_leaves_out_the_waypoint_inside_it():
    # The first column's waypoint (113.6, 163.6) lies inside this block.
    problem = with_obstacles(make_problem((0.0, 0.0), (400.0, 0.0)), (80.0, 130.0, 160.0, 210.0),
                             (380.0, 250.0, 460.0, 330.0))
    plan = plan_search(problem, parse_search(AREA))
    assert plan.safe
    assert check_plan(plan, [o.polygon for o in problem.obstacles]).safe
    dropped = plan.extra["search_waypoints_dropped"]
    assert len(dropped) == 1 and problem.obstacles[0].shape.contains(Point(dropped[0]))
    assert any("left out" in n for n in plan.extra["notes"])
    visited = sorted(v.waypoint for u in plan.uavs for v in u.visits)
    n = len(plan.extra["search_waypoints"])
    assert len(visited) == len(set(visited)) and set(visited) <= set(range(n))
    assert plan.extra["coverage"]["fraction"] >= 0.97  # the camera still sees over most of the block
    # Routing adds corners, not jumps: the force implied by each step stays near the vehicle's limit.
    mass, f_max = problem.vehicle.mass, problem.vehicle.f_max
    for u in plan.uavs:
        for a, b in zip(u.samples, u.samples[1:], strict=False):
            assert mass * math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t) <= 1.2 * f_max


def test_without_obstacles_nothing_is_left_out():
    plan = plan_search(make_problem((0.0, 0.0)), parse_search(AREA))
    assert plan.safe and plan.extra["search_waypoints_dropped"] == []


def implied_force_ok(plan, problem, slack=1.2):
    mass, f_max = problem.vehicle.mass, problem.vehicle.f_max
    return all(mass * math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t) <= slack * f_max
               for u in plan.uavs for a, b in zip(u.samples, u.samples[1:], strict=False))


def test_detour_replaces_only_the_stretch_through_the_obstacle():
    limits = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)
    straight = line((0.0, 0.0), (1000.0, 0.0), limits)
    problem = with_obstacles(make_problem((0.0, 0.0)), (400.0, -40.0, 480.0, 40.0))
    around, n = bypass_obstacles(straight, problem, limits)
    assert n == 1
    flown = LineString(around.xy)
    assert not flown.intersects(problem.obstacles[0].shape)
    assert tuple(around.xy[0]) == (0.0, 0.0) and tuple(around.xy[-1]) == (1000.0, 0.0)
    # the pattern is kept up to a turn radius before the obstacle and from one after it
    assert any(abs(x - 300.0) < 5.0 and abs(y) < 1e-9 for x, y in around.xy)
    assert flown.length < straight.length + 200.0


def test_spiral_and_expanding_square_go_around_obstacles_on_their_track():
    spiral = {"pattern": "spiral", "center": [900.0, 600.0], "radius": 400.0, "camera_range": 100.0}
    square = {"pattern": "expanding_square", "center": [700.0, 500.0], "radius": 350.0,
              "camera_range": 100.0}
    for spec in (spiral, square):
        bare = plan_search(make_problem((0.0, 0.0)), parse_search(spec))
        s = bare.uavs[0].samples[len(bare.uavs[0].samples) // 2]  # a block on the pattern itself
        problem = with_obstacles(make_problem((0.0, 0.0)), (s.x - 30.0, s.y - 30.0, s.x + 30.0, s.y + 30.0))
        assert not check_plan(bare, [o.polygon for o in problem.obstacles]).safe
        plan = plan_search(problem, parse_search(spec))
        assert plan.safe, plan.extra["safety"]
        assert any("goes around known obstacles" in n for n in plan.extra["notes"])
        assert plan.extra["coverage"]["fraction"] >= 0.97
        assert implied_force_ok(plan, problem)
