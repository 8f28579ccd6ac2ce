"""Obstacles inside the search area: the lawnmower tour goes around them, never through."""

import dataclasses
import math

from shapely.geometry import Point

from planning.problem import Obstacle
from planning.safety import check_plan
from planning.search.plan_search import plan_search
from planning.search.spec import parse_search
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
