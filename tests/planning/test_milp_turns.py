import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, box

from planning.milp.budget import Budget
from planning.milp.build import build
from planning.milp.options import Formulation
from planning.milp.references import stops_route
from planning.milp.turns import clear_turn, loiter_circle, turn_to_face
from planning.milp.warmstart import mip_start
from planning.scenario_spec import parse_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _heading_at_end(at, pts):
    seq = [at, *pts]
    return np.subtract(seq[-1], seq[-2])


def test_turn_stays_on_its_circle_and_ends_facing_the_goal():
    r = 50.0
    pts = turn_to_face((0.0, 0.0), (1.0, 0.0), (-100.0, 80.0), r, side=1)
    centre = np.array([0.0, r])  # side +1 turns from +x toward +y
    assert pts
    for q in pts:
        assert math.dist(q, centre) == pytest.approx(r, rel=1e-9)
    h = _heading_at_end((0.0, 0.0), pts)
    to = np.subtract((-100.0, 80.0), pts[-1])
    angle = math.degrees(math.acos(np.dot(h, to) / np.linalg.norm(h) / np.linalg.norm(to)))
    assert angle < 15.0  # one 10-degree chord of the arc, plus the chord's own half step


def test_no_turn_when_already_facing_or_goal_inside_the_circle():
    assert turn_to_face((0.0, 0.0), (1.0, 0.0), (100.0, 3.0), 50.0, side=1) == []
    assert turn_to_face((0.0, 0.0), (1.0, 0.0), (-10.0, 40.0), 50.0, side=1) == []


def test_clear_turn_takes_the_long_way_round_when_the_short_side_is_blocked():
    goal = (-100.0, 80.0)  # behind and to +y: the short turn bends toward +y
    wall = box(0.0, 20.0, 200.0, 200.0)  # ... where this obstacle is
    pts = clear_turn((0.0, 0.0), (1.0, 0.0), goal, 40.0, [wall], 1.0, lambda q: True)
    assert pts
    assert all(q[1] < 20.0 for q in pts)
    assert not LineString([(0.0, 0.0), *pts]).intersects(wall)
    h = _heading_at_end((0.0, 0.0), pts)  # ... and it ends facing the goal, the long way round
    to = np.subtract(goal, pts[-1])
    assert math.degrees(math.acos(np.dot(h, to) / np.linalg.norm(h) / np.linalg.norm(to))) < 15.0
    assert len(pts) > 18  # well over half a circle
    assert clear_turn((0.0, 0.0), (1.0, 0.0), goal, 40.0, [wall, box(-200, -200, 200, -5)], 1.0,
                      lambda q: True) == []


def test_route_turns_after_a_waypoint_it_leaves_the_way_it_came():
    """Thesis figure 4.3: the waypoint (425, 175) sits 10 m beside an obstacle and the tour turns
    back from it; the route passes it on the arrival heading and turns on the open side."""
    pr = parse_scenario((SCENARIOS / "thesis_fig4_3.toml").read_text(encoding="utf-8")).problem
    m = build(pr, 50, Formulation(), with_cuts=False)
    route, hits = stops_route(m, 0, [0, 1], turn_radius=50.0)
    assert route[hits[0]] == pytest.approx((425.0, 175.0))
    after = route[hits[0] + 1: hits[0] + 8]
    assert after and all(q[1] > 175.0 for q in after)  # turns to the open +y side
    obstacles = [o.shape for o in pr.known_obstacles]
    assert not any(LineString(route).intersects(o) for o in obstacles)


def test_figure_4_3_gets_a_warm_start():
    """Before the turning routes no fixing from the visibility route was feasible for figure 4.3;
    with them the first stage finds one. The clock is frozen so the test does not depend on speed."""
    pr = parse_scenario((SCENARIOS / "thesis_fig4_3.toml").read_text(encoding="utf-8")).problem
    m = build(pr, 50, Formulation(), with_cuts=False)
    x = mip_start(m, Budget(1.0, clock=lambda: 0.0), polish=0.0)
    assert x is not None
    lo, hi = np.array(m.b.lb), np.array(m.b.ub)
    assert np.all(x >= lo - 1e-6) and np.all(x <= hi + 1e-6)


def test_a_turn_with_no_room_at_the_point_is_flown_after_a_straight_lead():
    """A final velocity pointing at an obstacle 15 m away, the route arriving from behind it: no
    turn from the final point itself clears it, one after flying straight back a radius does."""
    wall = box(15.0, -100.0, 100.0, 100.0)  # ahead of the final heading (+x)
    # reversed final heading (-x); the route point to face is 30 m aside, inside one turn circle
    pts = clear_turn((0.0, 0.0), (-1.0, 0.0), (10.0, 30.0), 60.0, [wall], 2.0, lambda q: True)
    assert pts
    assert pts[0][1] == pytest.approx(0.0) and pts[0][0] < 0.0  # straight on first
    assert not LineString([(0.0, 0.0), *pts]).intersects(wall.buffer(2.0))


def test_loiter_circle_closes_on_its_point_and_keeps_clear():
    obstacle = box(-80.0, 10.0, 80.0, 200.0)  # on the +y side of the heading (+x)
    pts = loiter_circle((0.0, 0.0), (1.0, 0.0), 50.0, [obstacle], 3.0, lambda q: True)
    assert pts and pts[-1] == (0.0, 0.0)
    assert all(q[1] <= 0.0 + 1e-9 for q in pts)  # the -y side: the other one is blocked
    centre = (0.0, -50.0)
    assert all(math.dist(q, centre) == pytest.approx(50.0) for q in pts)
    assert loiter_circle((0.0, 0.0), (1.0, 0.0), 50.0, [obstacle, box(-80.0, -200.0, 80.0, -10.0)], 3.0,
                         lambda q: True) == []


def test_the_long_way_round_to_a_goal_ahead_ends_facing_it():
    """The goal 56 degrees to the left and ahead, the left turn blocked: turning right it starts on
    the outer side, ahead, and is faced only after some 300 degrees (it used to stop at the first
    point, 10 degrees round, still 66 degrees off)."""
    goal = (100.0, 150.0)
    pts = clear_turn((0.0, 0.0), (1.0, 0.0), goal, 40.0, [box(10.0, 5.0, 60.0, 60.0)], 1.0, lambda q: True)
    assert len(pts) > 25
    h = _heading_at_end((0.0, 0.0), pts)
    to = np.subtract(goal, pts[-1])
    assert math.degrees(math.acos(np.dot(h, to) / np.linalg.norm(h) / np.linalg.norm(to))) < 15.0
