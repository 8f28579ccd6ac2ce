from shapely.geometry import LineString, Polygon

from planning.problem import Obstacle, PlannerSettings, Problem, Uav, Vehicle, Waypoint
from planning.receding import _polys, _short_problem, _solve_leg, plan_receding, replan_from_state
from planning.site import Home
from planning.visibility import cost_to_go
from tests.planning.test_milp import check_plan_physics

HOME = Home(lat=67.28, lon=14.40, alt=0.0)


def long_problem(**kw) -> Problem:
    return Problem(
        home=HOME, vehicle=Vehicle(v_min=0.0, f_max=4.0),
        planner=PlannerSettings(dt=3.0, horizon=30.0, time_limit=10.0),
        uavs=(Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), goal=(900.0, 60.0)),),
        obstacles=kw.pop("obstacles", (Obstacle.square((300.0, 0.0), 40.0),)), **kw)


def test_chained_short_horizons_reach_a_goal_beyond_one_horizon_safely():
    pr = long_problem(waypoints=(Waypoint(at=(500.0, 80.0)),))
    plan = plan_receding(pr, horizon_steps=8, execute_steps=3, time_limit_per_solve=5.0)
    assert plan.status == "feasible", plan.extra
    assert plan.safe
    assert plan.extra["solves"] >= 2  # 900 m is beyond one 8-step horizon at 20 m/s
    check_plan_physics(pr, plan)
    (u,) = plan.uavs
    assert [v.waypoint for v in u.visits] == [0]
    end = u.samples[u.arrival_index]
    assert abs(end.x - 900.0) <= 5.0 + 1e-6 and abs(end.y - 60.0) <= 5.0 + 1e-6
    times = [s.t for s in u.samples]
    assert times == sorted(times) and times[1] - times[0] == 3.0


def test_replan_from_state_avoids_a_new_obstacle_on_the_way():
    pr = long_problem(obstacles=())
    contact = Obstacle.square((500.0, 30.0), 40.0, known=False)
    plan = replan_from_state(pr, (200.0, 0.0, 15.0, 0.0), [contact], horizon_steps=8, execute_steps=3)
    assert plan.status == "feasible" and plan.safe
    line = LineString([(s.x, s.y) for s in plan.uavs[0].samples])
    assert line.intersection(Polygon(contact.polygon).buffer(-1e-3)).length < 1e-6
    assert plan.uavs[0].samples[0].x == 200.0


def test_replan_inside_a_new_obstacle_says_so():
    pr = long_problem(obstacles=())
    ticks = iter([10.0, 12.5])  # the planner's time comes from the clock it is given
    plan = replan_from_state(pr, (500.0, 30.0, 15.0, 0.0), [Obstacle.square((500.0, 30.0), 40.0)],
                             clock=lambda: next(ticks))
    assert plan.status == "infeasible"
    assert "start inside obstacle" in plan.extra["infeasible_reason"]
    assert plan.solve_time_s == 2.5


def test_each_horizon_ends_where_it_sees_the_node_its_cost_to_go_goes_through():
    # A wide wall across the way: the cheapest-looking end of a short horizon is straight on, behind
    # the wall, which only "sees" the goal through it. The leg must end where its aim is visible.
    wall = Obstacle(polygon=((200.0, -300.0), (240.0, -300.0), (240.0, 300.0), (200.0, 300.0)))
    pr = long_problem(obstacles=(wall,))
    polys = _polys(pr)
    ctg = cost_to_go((900.0, 60.0), polys)
    short = _short_problem(pr, (100.0, 0.0, 15.0, 0.0), 3, final_leg=False)
    leg, why = _solve_leg(short, ctg, 0.0, 3, 5.0)
    assert leg is not None, why
    end = (leg.samples[-1].x, leg.samples[-1].y)
    sight = LineString([end, leg.aim])
    assert sight.intersection(Polygon(polys[0]).buffer(-1e-3)).length < 1e-6
    # And the terminal cost priced is a real route: from the end via the aim to the goal.
    assert leg.aim in [tuple(map(float, n)) for n in ctg.nodes]
