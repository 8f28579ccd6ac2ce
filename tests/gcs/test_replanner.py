"""The in-flight MILP re-planner leaves out waypoints already flown past and keeps scenario ids."""

from shapely.geometry import LineString, Polygon

from gcs.flight.replanners import MilpReplanner, RecedingReplanner
from planning.problem import PlannerSettings, Problem, Uav, Vehicle, Waypoint
from planning.site import Home


def test_visited_waypoints_are_left_out_and_visits_keep_their_scenario_ids():
    problem = Problem(
        home=Home(lat=63.4, lon=10.4, alt=0.0), vehicle=Vehicle(v_min=0.0, f_max=8.0),
        planner=PlannerSettings(dt=3.0, horizon=45.0, time_limit=5.0),
        uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(0.0, 400.0)),),
        waypoints=(Waypoint(at=(40.0, 100.0)), Waypoint(at=(-40.0, 250.0))),
    )
    replan = MilpReplanner(problem, 0, time_limit=5.0)
    both = replan((0.0, 120.0, 0.0, 10.0), [], 5.0)
    assert sorted(v.waypoint for v in both.uavs[0].visits) == [0, 1]  # nothing flown past yet
    rest = replan((0.0, 120.0, 0.0, 10.0), [], 5.0, visited=frozenset({0}))
    assert [v.waypoint for v in rest.uavs[0].visits] == [1]  # id 1 as in the scenario, not 0
    visit = rest.uavs[0].samples[rest.uavs[0].visits[0].index]
    assert abs(visit.x + 40.0) <= 5.0 + 1e-6 and abs(visit.y - 250.0) <= 5.0 + 1e-6


def test_the_receding_rung_reaches_a_goal_beyond_one_horizon_around_a_contact():
    problem = Problem(
        home=Home(lat=63.4, lon=10.4, alt=0.0), vehicle=Vehicle(v_min=0.0, f_max=4.0),
        planner=PlannerSettings(dt=3.0, horizon=30.0, time_limit=5.0),  # 30 s: 600 m at most
        uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(0.0, 1200.0)),),
        waypoints=(Waypoint(at=(20.0, 100.0)), Waypoint(at=(30.0, 800.0))),
    )
    contact = ((-40.0, 460.0), (40.0, 460.0), (40.0, 540.0), (-40.0, 540.0))
    plan = RecedingReplanner(problem, 0, horizon_steps=8, execute_steps=3)(
        (0.0, 150.0, 0.0, 12.0), [contact], visited=frozenset({0}))
    assert plan.status == "feasible" and plan.safe
    (path,) = plan.uavs
    assert [v.waypoint for v in path.visits] == [1]  # the scenario's id of the one left
    end = path.samples[path.arrival_index]
    assert abs(end.x) <= 5.0 + 1e-6 and abs(end.y - 1200.0) <= 5.0 + 1e-6
    flown = LineString([(s.x, s.y) for s in path.samples])
    assert not flown.intersects(Polygon(contact).buffer(-1e-3))
