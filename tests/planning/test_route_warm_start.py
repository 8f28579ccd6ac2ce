import math

import numpy as np
import pytest

from planning.geometry import enlarge
from planning.milp.route_warm_start import warm_start_trajectory
from planning.plan import Plan, Sample, UavPath
from planning.safety import check_plan
from planning.site import Home
from planning.visibility import shortest_path

THESIS = dict(v_max=20.0, v_min=5.0, f_max=1.5, mass=2.8, dt=3.0)  # chapter 3-4 vehicle
V_LO = 5.0 / math.cos(math.pi / 10)  # the minimum speed the 10-sided direction binaries need


def fly(path, **kw):
    args = dict(THESIS, start_velocity=(4.0, 4.0), steps=60, polygon_sides=10)
    args.update(kw)
    return warm_start_trajectory(path, **args)


def assert_model_limits(ws, *, mass=2.8, dt=3.0, f_max=1.5, v_max=20.0, v_lo=V_LO):
    x, y, vx, vy, fx, fy = ws
    # exact zero-order-hold double integrator, sample to sample
    np.testing.assert_allclose(x[1:], x[:-1] + vx[:-1] * dt + fx * dt**2 / (2 * mass), rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[1:], y[:-1] + vy[:-1] * dt + fy * dt**2 / (2 * mass), rtol=0, atol=1e-9)
    np.testing.assert_allclose(vx[1:], vx[:-1] + fx * dt / mass, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vy[1:], vy[:-1] + fy * dt / mass, rtol=0, atol=1e-12)
    assert np.hypot(fx, fy).max() <= f_max
    speed = np.hypot(vx, vy)[ws.speed_ok_from :]
    assert speed.max() <= v_max and speed.min() >= v_lo


def test_straight_route_is_flown_at_cruise_and_arrives_on_a_sample():
    ws = fly([(0.0, 0.0), (400.0, 400.0)])
    assert_model_limits(ws)
    assert ws.speed_ok_from == 0  # the start (4, 4) is 5.66 m/s: already above 5/cos(18 deg)
    assert ws.arrival_index is not None and ws.hit_errors[-1] <= 5.0
    assert ws.max_deviation < 1.0
    assert len(ws.x) == 61 and len(ws.fx) == 60
    assert np.hypot(ws.vx, ws.vy).max() > 15.0  # it does speed up toward v_max


def test_start_at_rest_and_start_facing_away():
    rest = fly([(0.0, 0.0), (400.0, 400.0)], start_velocity=(0.0, 0.0))
    assert_model_limits(rest)
    assert 1 <= rest.speed_ok_from <= 4  # 5.3 m/s takes 10 s at 0.54 m/s^2
    assert rest.arrival_index is not None
    away = fly([(0.0, 0.0), (400.0, 400.0)], start_velocity=(-10.0, 0.0), steps=80)
    assert_model_limits(away)
    assert away.arrival_index is not None


def test_thesis_turn_radius_at_speed_is_respected():
    # 740 m turn radius at 20 m/s: a 90-degree corner after a long straight forces slowing down
    ws = fly([(0.0, 0.0), (2000.0, 0.0), (2000.0, 500.0)], start_velocity=(20.0, 0.0), steps=120)
    assert_model_limits(ws)
    assert ws.arrival_index is not None
    speed = np.hypot(ws.vx, ws.vy)
    k = int(np.argmin(np.hypot(ws.x - 2000.0, ws.y)))  # near the corner
    assert speed[k] < 8.0
    # the cut is the tightest arc possible at minimum speed, not the 5 m asked for, and said so
    (cut,) = ws.corner_cuts
    r_min = V_LO**2 / (1.5 / 2.8)
    assert cut >= r_min * (math.sqrt(2) - 1) * 0.99


def test_hit_vertices_are_visited_within_tolerance():
    square_tour = [(0.0, 0.0), (300.0, 0.0), (300.0, 300.0), (0.0, 300.0), (0.0, 0.0)]
    ws = fly(square_tour, start_velocity=(5.5, 0.0), hit_vertices=[1, 2, 3], cruise_speed=10.0, steps=120)
    assert_model_limits(ws)
    assert len(ws.hit_indices) == 4
    assert list(ws.hit_indices) == sorted(ws.hit_indices)
    assert max(ws.hit_errors) <= 5.0, ws.hit_errors
    assert ws.arrival_index == ws.hit_indices[-1] > 0  # not the start, though it is the same point


def test_hit_vertices_on_a_straight_line_and_repeated_points():
    # a waypoint in the middle of a straight leg, the start repeated, the waypoint repeated
    path = [(0.0, 0.0), (0.0, 0.0), (200.0, 0.0), (200.0, 0.0), (400.0, 0.0)]
    ws = fly(path, start_velocity=(6.0, 0.0), hit_vertices=[3, 2, 0], cruise_speed=10.0)
    assert_model_limits(ws)
    assert len(ws.hit_indices) == 4  # three given, then the end
    assert ws.hit_indices[0] == ws.hit_indices[1] > 0 and ws.hit_indices[2] == 0
    assert ws.hit_errors[0] <= 5.0 and ws.hit_errors[3] <= 5.0
    assert ws.hit_indices[3] == ws.arrival_index > ws.hit_indices[0]
    with pytest.raises(ValueError, match="hit_vertices: 5"):
        fly(path, hit_vertices=[5])


def test_route_around_grown_obstacles_keeps_clear_of_the_planned_ones():
    # the documented use: route with the planner's margin plus the corner tolerance
    squares = [
        [(-25, 175), (25, 175), (25, 225), (-25, 225)],
        [(125, 125), (175, 125), (175, 175), (125, 175)],
    ]
    planned_margin, tol = 10.0, 15.0
    planned = [enlarge(s, planned_margin) for s in squares]

    def flown(route):
        ws = fly(route, corner_tolerance=tol, cruise_speed=8.0)
        assert_model_limits(ws)
        assert all(c <= tol + 1e-9 for c in ws.corner_cuts)
        assert ws.arrival_index is not None
        samples = tuple(
            Sample(t=3.0 * k, x=float(ws.x[k]), y=float(ws.y[k]), vx=float(ws.vx[k]), vy=float(ws.vy[k]))
            for k in range(ws.arrival_index + 1)
        )
        return Plan(
            status="feasible", objective=None, bound=None, mip_gap=None, solve_time_s=0.0, dt=3.0,
            home=Home(lat=0.0, lon=0.0, alt=0.0), altitude=100.0, uavs=(UavPath(name="u", samples=samples),),
        )

    route = shortest_path((0.0, 0.0), (0.0, 330.0), squares, margin=planned_margin + tol)
    report = check_plan(flown(route), planned)
    assert report.safe, report.summary()
    # without the extra room the rounded corners cut into the planned obstacle
    tight = shortest_path((0.0, 0.0), (0.0, 330.0), squares, margin=planned_margin)
    assert not check_plan(flown(tight), planned).safe


def test_one_point_route_circles_it_at_minimum_speed():
    ws = fly([(0.0, 0.0)], start_velocity=(6.0, 0.0), steps=80)
    assert_model_limits(ws)
    r = np.hypot(ws.x, ws.y)
    assert r[20:].max() < 150.0  # circling, not flying off (turn radius at 5.3 m/s is about 52 m)
    assert np.hypot(ws.vx, ws.vy)[20:].max() < 5.6


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="mass"):
        warm_start_trajectory([(0, 0), (1, 1)], start_velocity=(5, 0), v_max=20, v_min=5, f_max=1.5,
                              mass=0.0, dt=3, steps=5)
    with pytest.raises(ValueError, match="below v_max"):
        fly([(0, 0), (1, 1)], v_min=19.5)  # 19.5 / cos(18 deg) > 20
    with pytest.raises(ValueError, match="path point 1"):
        fly([(0, 0), (math.nan, 1)])


def test_stop_at_end_brakes_onto_the_end_and_stays_there():
    """A landing at a base: below the minimum speed only for the last few steps before it."""
    ws = fly([(0.0, 0.0), (500.0, 300.0)], start_velocity=(6.0, 3.0), steps=80, stop_at_end=True)
    x, y, vx, vy, fx, fy = ws
    assert ws.arrival_index is not None
    a = ws.arrival_index
    assert np.hypot(x[a:] - 500.0, y[a:] - 300.0).max() <= 5.0  # stays within the tolerance
    speed = np.hypot(vx, vy)
    assert speed[-1] < 0.1
    slow = np.nonzero(speed < V_LO)[0]
    assert slow[0] >= a - 4  # braking below v_lo starts only just before the arrival
    assert np.hypot(fx, fy).max() <= 1.5
    np.testing.assert_allclose(x[1:], x[:-1] + vx[:-1] * 3.0 + fx * 9.0 / 5.6, rtol=0, atol=1e-9)


def test_arrival_on_a_route_that_passes_its_end_earlier_is_the_last_pass():
    """A loiter circle through the end: passing the end position first does not count as arriving."""
    r = 70.0
    circle = [(300.0 + r * math.sin(t), r - r * math.cos(t)) for t in np.linspace(0, 2 * math.pi, 37)[1:]]
    circle[-1] = (300.0, 0.0)
    once = fly([(0.0, 0.0), (300.0, 0.0)], start_velocity=(6.0, 0.0), steps=100, cruise_speed=6.0)
    looped = fly([(0.0, 0.0), (300.0, 0.0), *circle], start_velocity=(6.0, 0.0), steps=100, cruise_speed=6.0)
    assert once.arrival_index is not None and looped.arrival_index is not None
    lap_steps = 2 * math.pi * r / 6.0 / 3.0
    assert looped.arrival_index - once.arrival_index > 0.7 * lap_steps
