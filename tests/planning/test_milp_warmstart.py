"""The warm start's pieces on small models: which binaries a reference fixes, and the references
that must loiter or land (the robustness benchmark's scenario kinds that used to get no plan)."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from planning.milp.budget import Budget
from planning.milp.build import build
from planning.milp.horizon import auto_horizon_s
from planning.milp.model import horizon_steps
from planning.milp.options import Formulation
from planning.milp.references import assign_orders, reference_steps, uniform
from planning.milp.warmstart import _restricted, mip_start
from planning.problem import Obstacle, PlannerSettings, Problem, Uav, Vehicle, Waypoint
from planning.site import Bounds, Home

HOME = Home(lat=67.28, lon=14.40, alt=0.0)


def _square(cx: float, cy: float, h: float) -> Obstacle:
    return Obstacle(polygon=((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)))


def _two_uavs() -> Problem:
    return Problem(
        home=HOME, vehicle=Vehicle(f_max=3.0, v_min=5.0),
        planner=PlannerSettings(dt=3.0, horizon=90.0, cost="fuel", separation=20.0),
        uavs=(Uav(name="a", start=(0.0, 0.0, 8.0, 0.0), goal=(500.0, 100.0)),
              Uav(name="b", start=(0.0, 150.0, 8.0, 0.0), goal=(500.0, 250.0))),
        waypoints=(Waypoint(at=(250.0, 60.0)),),
        obstacles=(_square(250.0, 180.0, 40.0), _square(380.0, 40.0, 30.0)),
        bounds=Bounds(x_min=-50.0, y_min=-100.0, x_max=650.0, y_max=400.0),
    )


def _loop_fixings(m, refs, clear):
    """The fixings the restricted model should have, one disjunction at a time."""
    want = {}
    for p, steps, options in m.side_binaries:
        scores = [float(np.min(refs[p][steps] @ normal) - off) for (normal, off), _ in options]
        best = int(np.argmax(scores))
        if scores[best] >= clear:
            want.update({col: float(i == best) for i, (_, col) in enumerate(options)})
    for p, q, steps, options in m.separation_binaries:
        gaps = refs[p][steps] - refs[q][steps]
        scores = [float(np.min(gaps @ axis)) for axis, _ in options]
        best = int(np.argmax(scores))
        if scores[best] >= m.problem.planner.separation:
            want.update({col: float(i == best) for i, (_, col) in enumerate(options)})
    return want


@pytest.mark.parametrize("clear", [-np.inf, 20.0])
def test_restricted_model_fixes_each_disjunction_to_the_side_its_reference_is_outside_of(clear):
    pr = _two_uavs()
    m = build(pr, 30, Formulation(), with_cuts=False)
    assert m.side_binaries and m.separation_binaries
    orders = assign_orders(m)
    made = [uniform(m, p, orders[p][0], 10.0) for p in range(2)]
    refs = [r[0] for r in made]
    b = _restricted(m, refs, [r[1] for r in made], [r[2] for r in made], window=3, fix_speed=False,
                    fix_sides=True, clear=clear)
    want = _loop_fixings(m, refs, clear)
    assert want  # the references are clear of some disjunctions, so something is fixed
    for col, val in want.items():
        assert b.lb[col] == b.ub[col] == val
    side_cols = {col for _, _, opts in m.side_binaries for _, col in opts}
    side_cols |= {col for *_, opts in m.separation_binaries for _, col in opts}
    for col in side_cols - set(want):
        assert (b.lb[col], b.ub[col]) == (0.0, 1.0)  # left to the solver


def _solve_start(pr: Problem, n: int):
    m = build(pr, n, Formulation(), with_cuts=False)
    x = mip_start(m, Budget(30.0, clock=lambda: 0.0), polish=0.0)  # frozen clock: no time pressure
    return m, x


def _positions(m, x, p):
    return np.array([[x[int(m.state[p][k, 0])], x[int(m.state[p][k, 1])]] for k in range(m.n_steps + 1)])


def test_a_goal_reached_early_even_at_the_slowest_gets_a_start_that_loiters():
    """Min fuel with a goal 250 m away and 40 steps (120 s): at 5.3 m/s it is there in about 50 s,
    so the reference must circle for the rest without meeting the obstacle beside the goal."""
    pr = Problem(
        home=HOME, vehicle=Vehicle(f_max=1.5, v_min=5.0),
        planner=PlannerSettings(dt=3.0, horizon=120.0, cost="fuel"),
        uavs=(Uav(name="u", start=(0.0, 0.0, 6.0, 0.0), goal=(250.0, 0.0)),),
        obstacles=(_square(250.0, 90.0, 40.0),),
        bounds=Bounds(x_min=-100.0, y_min=-300.0, x_max=500.0, y_max=300.0),
    )
    m, x = _solve_start(pr, 40)
    assert x is not None
    lo, hi = np.array(m.b.lb), np.array(m.b.ub)
    assert np.all(x >= lo - 1e-6) and np.all(x <= hi + 1e-6)
    path = _positions(m, x, 0)
    assert math.dist(path[-1], (250.0, 0.0)) <= 5.0 * math.sqrt(2) + 1e-6
    assert np.ptp(path[:, 1]) > 50.0  # it did not just fly straight: it turned away and back


def test_a_final_velocity_pointing_at_an_obstacle_beside_it_gets_a_start():
    """The final state sits 15 m in front of an obstacle, heading at it, and the start is beyond the
    obstacle: the route arrives heading the other way and the reference must loop round to come in."""
    pr = Problem(
        home=HOME, vehicle=Vehicle(f_max=1.5, v_min=5.0),
        planner=PlannerSettings(dt=3.0, horizon=None, cost="fuel"),
        uavs=(Uav(name="u", start=(600.0, 300.0, -7.0, 0.0), final=(300.0, 100.0, 6.0, 0.0)),),
        obstacles=(_square(375.0, 100.0, 60.0),),
        bounds=Bounds(x_min=-200.0, y_min=-300.0, x_max=700.0, y_max=500.0),
    )
    n = horizon_steps(pr, auto_horizon_s(pr))
    need = reference_steps(build(pr, n, Formulation(), with_cuts=False), cap=3 * n)
    assert need is not None and need > n  # the plain route's horizon is too short for the loop
    m, x = _solve_start(pr, need)
    assert x is not None
    end = [x[int(m.state[0][m.n_steps, i])] for i in range(4)]
    assert end == pytest.approx([300.0, 100.0, 6.0, 0.0], abs=1e-5)
    path = _positions(m, x, 0)
    wall = Polygon(pr.obstacles[0].polygon)
    assert not LineString(path).intersects(wall)


def test_a_rebuilt_model_sharing_the_routes_gets_its_own_fixings():
    """solve() rebuilds the model with a fuel cap and shares the routes with it; the rebuilt model
    has other columns, so what the warm start keeps per model must not travel with the routes."""
    pr = _two_uavs()
    m = build(pr, 30, Formulation(), with_cuts=False)
    orders = assign_orders(m)
    made = [uniform(m, p, orders[p][0], 10.0) for p in range(2)]
    refs, visits, arrivals = ([r[i] for r in made] for i in range(3))
    _restricted(m, refs, visits, arrivals, window=3, fix_speed=False, fix_sides=True)
    capped = build(pr, 30, Formulation(), with_cuts=False, fuel_cap=8.0)
    capped.routes = m.routes
    assert capped.b.n_cols != m.b.n_cols  # the cap prunes: other columns
    b = _restricted(capped, refs, visits, arrivals, window=3, fix_speed=False, fix_sides=True)
    for col, val in _loop_fixings(capped, refs, -np.inf).items():
        assert b.lb[col] == b.ub[col] == val
