import pytest

from planning.milp import Formulation, solve
from planning.milp.build import build
from planning.milp.run import run
from planning.problem import Obstacle, Uav, Vehicle, Waypoint
from tests.planning.test_milp import check_plan_physics, problem

LONG_MODEL = Formulation(horizon_search=False)


def _one_uav_tour():
    return problem(uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(0.0, 250.0)),),
                   waypoints=(Waypoint(at=(120.0, 120.0)),),
                   obstacles=(Obstacle(polygon=((30.0, 90.0), (80.0, 90.0), (80.0, 150.0), (30.0, 150.0))),),
                   vehicle=Vehicle(v_min=0.0, f_max=3.0),
                   planner={"cost": "time", "horizon": 75.0, "time_limit": 60.0})


def test_horizon_search_proves_the_same_optimum_as_the_long_model():
    pr = _one_uav_tour()
    short = solve(pr)
    long = solve(pr, formulation=LONG_MODEL)
    assert short.status == "optimal" and long.status == "optimal"
    assert short.objective == pytest.approx(long.objective, abs=0.01)  # same arrival; 1e-4 force weight
    assert short.bound == pytest.approx(short.objective, abs=0.01)
    check_plan_physics(pr, short)
    assert short.safe
    k = short.uavs[0].arrival_index
    assert short.objective == pytest.approx(3.0 * k, abs=0.01)
    assert len(short.uavs[0].samples) == k + 1  # the plan ends at the horizon it was found with


def test_one_step_earlier_has_no_plan():
    pr = _one_uav_tour()
    plan = solve(pr)
    k = plan.uavs[0].arrival_index
    m = build(pr, k - 1, Formulation())
    if not m.blocked:
        assert run(m.b, time_limit=30.0, mip_gap=1.0, feasibility_only=True).status == "infeasible"


def test_two_uavs_home_no_later_than_with_the_long_model():
    uavs = (Uav(name="a", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),
            Uav(name="b", start=(0.0, 200.0, 0.0, 0.0), base=(0.0, 200.0)))
    pr = problem(uavs=uavs, waypoints=(Waypoint(at=(120.0, 20.0)), Waypoint(at=(120.0, 180.0))),
                 vehicle=Vehicle(v_min=3.0, f_max=15.0),
                 planner={"cost": "time", "horizon": 60.0, "separation": 30.0, "time_limit": 60.0})
    short, long = solve(pr), solve(pr, formulation=LONG_MODEL)
    assert short.status == "optimal"
    check_plan_physics(pr, short)
    assert max(short.extra["arrival_time_s"]) <= max(long.extra["arrival_time_s"]) + 1e-9
    assert short.bound <= short.objective + 1e-9
    assert sorted(v.waypoint for u in short.uavs for v in u.visits) == [0, 1]


def test_probes_at_or_below_a_failed_warm_start_go_straight_to_highs(monkeypatch):
    from planning.milp import min_time

    tried = []

    def no_start(m, budget, **kw):  # every warm start fails: what the lawnmower's probes see
        tried.append(m.n_steps)
        return None

    monkeypatch.setattr(min_time, "mip_start", no_start)
    pr = _one_uav_tour()
    plan = solve(pr, warm_start=True)
    assert plan.status == "optimal"
    probes = tried[1:]  # tried[0]: the full model's own start in solve()
    assert probes, "the horizon search tried no warm start at all"
    # after a failure at n, no later warm start at a horizon <= n
    assert all(b > max(probes[:i + 1]) for i, b in enumerate(probes[1:]))


def test_the_orders_given_are_the_warm_starts_first_route():
    from planning.milp.references import assign_orders

    uavs = (Uav(name="a", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),
            Uav(name="b", start=(0.0, 200.0, 0.0, 0.0), base=(0.0, 200.0)))
    pr = problem(uavs=uavs, waypoints=(Waypoint(at=(120.0, 20.0)), Waypoint(at=(120.0, 180.0))),
                 vehicle=Vehicle(v_min=3.0, f_max=15.0), planner={"cost": "time", "horizon": 60.0})
    m = build(pr, 20, Formulation())
    assert [o[0] for o in assign_orders(m)] == [[0], [1]]  # nearest start shares them out
    m.orders = [[1], [0]]  # the far one each: a caller's choice comes first, the own ones after
    options = assign_orders(m)
    assert [o[0] for o in options] == [[1], [0]] and [o[1] for o in options] == [[0], [1]]


def test_orders_that_miss_or_repeat_a_waypoint_are_refused_naming_the_field():
    from planning.problem import ProblemError

    uavs = (Uav(name="a", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),
            Uav(name="b", start=(0.0, 200.0, 0.0, 0.0), base=(0.0, 200.0)))
    pr = problem(uavs=uavs, waypoints=(Waypoint(at=(120.0, 20.0)), Waypoint(at=(120.0, 180.0))),
                 planner={"cost": "time", "horizon": 60.0})
    for bad in ([[0, 1]], [[0], [0]], [[0], [2]]):
        with pytest.raises(ProblemError, match="orders"):
            solve(pr, orders=bad)


def test_no_reference_arrives_before_its_route_flown_at_top_speed_from_rest_to_rest():
    import math

    from planning.milp.references import earliest_reference_step

    pr = problem(uavs=(Uav(name="a", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),),
                 waypoints=(Waypoint(at=(600.0, 0.0)),), vehicle=Vehicle(v_min=3.0, f_max=15.0),
                 planner={"cost": "time", "horizon": 150.0})
    m = build(pr, 50, Formulation())
    v, a = pr.vehicle.v_max_outer, pr.vehicle.a_max_outer
    t = 1200.0 / v + v / a  # out and back; speeding up from rest and braking to rest at the base
    assert earliest_reference_step(m) == math.floor(t / pr.planner.dt)
    plan = solve(pr)
    assert plan.status == "optimal" and plan.uavs[0].arrival_index >= earliest_reference_step(m)


def test_a_probe_cap_counts_nodes_and_stops_a_long_root_by_the_injected_clock():
    import itertools
    import math

    from planning.milp.run import ProbeCap

    m = build(_one_uav_tour(), 25, LONG_MODEL)
    whole = run(m.b, time_limit=30.0, mip_gap=1e-4)
    assert whole.status == "optimal" and whole.nodes > 10
    capped = run(m.b, time_limit=30.0, mip_gap=1e-4, cap=ProbeCap(nodes=3, root_s=math.inf))
    assert capped.status != "optimal" and capped.nodes < whole.nodes
    # a clock 10 s on at every reading: the first check at the root is past its 5 s
    ticks = itertools.count()
    rooted = run(m.b, time_limit=1e6, mip_gap=1e-4, cap=ProbeCap(nodes=10**6, root_s=5.0),
                 clock=lambda: 10.0 * next(ticks))
    assert rooted.status == "no_solution" and rooted.nodes == 0
