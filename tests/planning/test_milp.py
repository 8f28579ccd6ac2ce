import dataclasses
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from planning.milp import Formulation, solve
from planning.milp.motion import directions
from planning.problem import Obstacle, PlannerSettings, Problem, Uav, Vehicle, Waypoint
from planning.site import Bounds, Home

HOME = Home(lat=67.28, lon=14.40, alt=0.0)
VEHICLE = Vehicle(mass=2.8, v_max=20.0, v_min=5.0, f_max=3.0, polygon_sides=10)


def problem(**kw) -> Problem:
    planner = kw.pop("planner", {})
    base = dict(
        home=HOME,
        vehicle=kw.pop("vehicle", VEHICLE),
        planner=PlannerSettings(**{"dt": 3.0, "horizon": 36.0, "time_limit": 20.0, **planner}),
        uavs=kw.pop("uavs", (Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), goal=(300.0, 0.0)),)),
    )
    base.update(kw)
    return Problem(**base)


def check_plan_physics(pr: Problem, plan) -> None:
    v, dt = pr.vehicle, pr.planner.dt
    d = directions(v.polygon_sides)
    tol = 1e-5
    for u in plan.uavs:
        s = np.array([[q.x, q.y, q.vx, q.vy, q.fx, q.fy] for q in u.samples])
        for k in range(len(s) - 1):
            f = s[k, 4:]
            # exact zero-order hold of the double integrator
            nxt = s[k, :2] + dt * s[k, 2:4] + dt * dt / (2 * v.mass) * f
            assert s[k + 1, :2] == pytest.approx(nxt, abs=1e-4)
            assert s[k + 1, 2:4] == pytest.approx(s[k, 2:4] + dt / v.mass * f, abs=1e-4)
            assert np.all(d @ f <= v.f_max + tol)
        for k in range(1, len(s)):
            assert np.all(d @ s[k, 2:4] <= v.v_max + tol)
        for visit in u.visits:
            w = pr.waypoints[visit.waypoint]
            q = u.samples[visit.index]
            assert abs(q.x - w.at[0]) <= pr.tolerance(w) + tol and abs(q.y - w.at[1]) <= pr.tolerance(w) + tol


def assert_clear(pr: Problem, plan) -> None:
    for u in plan.uavs:
        line = LineString([(q.x, q.y) for q in u.samples])
        for o in pr.known_obstacles:
            inside = Polygon(o.polygon).buffer(-1e-3)  # running along an edge is allowed
            assert line.intersection(inside).length < 1e-6


def test_waypoint_and_obstacle_plan_obeys_dynamics_limits_and_is_clear():
    pr = problem(waypoints=(Waypoint(at=(150.0, 60.0)),),
                 obstacles=(Obstacle.square((200.0, 10.0), 25.0),),
                 planner={"horizon": 45.0})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible")
    assert plan.safe
    check_plan_physics(pr, plan)
    assert_clear(pr, plan)
    (u,) = plan.uavs
    assert [v.waypoint for v in u.visits] == [0]
    last = u.samples[-1]
    assert abs(last.x - 300.0) <= 5.0 + 1e-6 and abs(last.y) <= 5.0 + 1e-6
    # min speed holds at every airborne sample (v·d >= v_min in some polygon direction)
    d = directions(pr.vehicle.polygon_sides)
    for q in u.samples[1:]:
        assert np.max(d @ np.array([q.vx, q.vy])) >= pr.vehicle.v_min - 1e-5
    assert plan.objective == pytest.approx(plan.extra["fuel"][0], rel=1e-4)


def test_inter_sample_avoidance_keeps_segments_out_where_sample_avoidance_cuts_corners():
    # Fast and coarse: samples 60 m apart around a 30 m-wide obstacle in the straight line.
    obst = (Obstacle.square((150.0, 0.0), 15.0),)
    uav = (Uav(name="u", start=(0.0, 0.0, 20.0, 0.0), goal=(300.0, 0.0)),)
    pr = problem(uavs=uav, obstacles=obst, vehicle=Vehicle(v_min=0.0, f_max=3.0), planner={"horizon": 21.0})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible") and plan.safe
    assert_clear(pr, plan)


def test_margin_mode_plans_around_the_grown_obstacle():
    obst = (Obstacle.square((150.0, 0.0), 15.0),)
    uav = (Uav(name="u", start=(0.0, 0.0, 20.0, 0.0), goal=(300.0, 0.0)),)
    pr = problem(uavs=uav, obstacles=obst, vehicle=Vehicle(v_min=0.0, f_max=10.0),
                 planner={"horizon": 30.0, "corner_cutting": "margin"})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible") and plan.safe
    grown = Polygon(plan.obstacles[0].planned_polygon)
    assert grown.area > Polygon(plan.obstacles[0].polygon).area
    for q in plan.uavs[0].samples:
        assert not grown.buffer(-1e-3).contains(LineString([(q.x, q.y), (q.x, q.y)]).centroid)


def test_min_time_arrival_is_the_earliest_possible():
    uav = (Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(200.0, 0.0)),)
    pr = problem(uavs=uav, vehicle=Vehicle(v_min=0.0, f_max=3.0), planner={"cost": "time", "horizon": 60.0})
    plan = solve(pr)
    assert plan.status == "optimal"
    k = plan.uavs[0].arrival_index
    assert plan.objective == pytest.approx(k * 3.0, abs=0.1)
    assert abs(plan.uavs[0].samples[k].x - 200.0) <= 5.0 + 1e-6
    # one step less is infeasible: the arrival really is the earliest
    shorter = problem(uavs=uav, vehicle=Vehicle(v_min=0.0, f_max=3.0),
                      planner={"cost": "time", "horizon": 3.0 * (k - 1)})
    assert solve(shorter).status == "infeasible"


def test_two_uavs_share_waypoints_return_to_their_bases_and_keep_apart():
    uavs = (Uav(name="a", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),
            Uav(name="b", start=(0.0, 200.0, 0.0, 0.0), base=(0.0, 200.0)))
    wps = (Waypoint(at=(120.0, 20.0)), Waypoint(at=(120.0, 180.0)))
    pr = problem(uavs=uavs, waypoints=wps, vehicle=Vehicle(v_min=3.0, f_max=15.0),
                 planner={"cost": "time", "horizon": 60.0, "separation": 30.0})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible")
    check_plan_physics(pr, plan)
    visited = sorted(v.waypoint for u in plan.uavs for v in u.visits)
    assert visited == [0, 1]
    for u, base in zip(plan.uavs, ((0.0, 0.0), (0.0, 200.0)), strict=True):
        end = u.samples[u.arrival_index]
        assert math.dist((end.x, end.y), base) <= 5.0 * math.sqrt(2) + 1e-6
    a, b = plan.uavs
    for k in range(1, min(len(a.samples), len(b.samples))):
        sa, sb = a.samples[k], b.samples[k]
        assert max(abs(sa.x - sb.x), abs(sa.y - sb.y)) >= 30.0 - 1e-5
    assert plan.objective == pytest.approx(max(plan.extra["arrival_time_s"]), abs=0.5)


def test_fixed_order_is_respected():
    wps = (Waypoint(at=(200.0, 0.0)), Waypoint(at=(100.0, 0.0)))
    uav = (Uav(name="u", start=(0.0, 0.0, 0.0, 0.0)),)
    pr = problem(uavs=uav, waypoints=wps, vehicle=Vehicle(v_min=0.0, f_max=3.0),
                 planner={"order": "fixed", "horizon": 60.0})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible")
    idx = {v.waypoint: v.index for v in plan.uavs[0].visits}
    assert idx[0] < idx[1]


def test_levers_do_not_change_the_optimum():
    pr = problem(waypoints=(Waypoint(at=(150.0, 40.0)),), obstacles=(Obstacle.square((220.0, 0.0), 20.0),),
                 planner={"horizon": 39.0, "mip_gap": 1e-4})
    fast = solve(pr)
    plain = solve(pr, formulation=Formulation.thesis())
    assert fast.status == plain.status == "optimal"
    assert fast.objective == pytest.approx(plain.objective, rel=1e-3)
    assert fast.extra["binaries"] < plain.extra["binaries"]
    # the fuel cap (reachable sets shrunk by the warm start's fuel) prunes binaries, not plans
    uncapped = solve(pr, formulation=Formulation(fuel_cap=False, solver_heuristics=True))
    assert uncapped.status == "optimal"
    assert fast.objective == pytest.approx(uncapped.objective, rel=1e-3)
    assert fast.extra["binaries"] <= uncapped.extra["binaries"]


@pytest.mark.parametrize("kw,family,words", [
    (dict(planner={"horizon": 9.0}), "horizon", "horizon too short"),
    (dict(waypoints=(Waypoint(at=(150.0, 100.0)),), obstacles=(Obstacle.square((150.0, 100.0), 30.0),)),
     "waypoint[0]", "waypoint unreachable"),
    (dict(obstacles=(Obstacle.square((10.0, 0.0), 5.0),), planner={"corner_cutting": "margin"}),
     "obstacle[0]", "start inside obstacle"),
    (dict(uavs=(Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), goal=(300.0, 0.0)),),
          bounds=Bounds(x_min=-10.0, y_min=-50.0, x_max=250.0, y_max=50.0)), "target[u]",
     "final state unreachable"),
    (dict(uavs=(Uav(name="u", start=(0.0, 0.0, -10.0, 0.0), goal=(300.0, 0.0)),),
          bounds=Bounds(x_min=-20.0, y_min=-100.0, x_max=400.0, y_max=100.0)), "area[u]",
     "start leaves the area"),
])
def test_infeasible_problems_name_the_family(kw, family, words):
    plan = solve(problem(**kw))
    assert plan.status == "infeasible"
    assert plan.extra["infeasible_family"] == family
    assert words in plan.extra["infeasible_reason"]
    assert not plan.safe


def test_unreachable_final_speed_is_traced_to_the_force_limit_or_target():
    uav = (Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), final=(120.0, 0.0, -10.0, 0.0)),)
    plan = solve(problem(uavs=uav, vehicle=Vehicle(v_min=0.0, f_max=0.5), planner={"horizon": 12.0}))
    assert plan.status == "infeasible"
    assert plan.extra["infeasible_family"] in ("horizon", "target[u]", "force")


def test_clearance_keeps_the_whole_path_that_far_from_obstacles():
    obst = (Obstacle.square((150.0, 0.0), 15.0),)
    uav = (Uav(name="u", start=(0.0, 0.0, 20.0, 0.0), goal=(300.0, 0.0)),)
    pr = problem(uavs=uav, obstacles=obst, vehicle=Vehicle(v_min=0.0, f_max=8.0),
                 planner={"horizon": 21.0, "clearance": 10.0})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible") and plan.safe
    line = LineString([(q.x, q.y) for q in plan.uavs[0].samples])
    assert line.distance(Polygon(obst[0].polygon)) >= 10.0 - 1e-4


def test_horizon_is_sized_from_the_route_when_not_given():
    wps = (Waypoint(at=(200.0, 100.0)),)
    uav = (Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), base=(0.0, 0.0)),)
    pr = problem(uavs=uav, waypoints=wps, vehicle=Vehicle(v_min=0.0, f_max=10.0),
                 planner={"horizon": None, "cost": "time"})
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible")
    n = plan.extra["horizon_steps"]
    route = 2 * math.hypot(200.0, 100.0)
    assert route / 20.0 / 3.0 < n < 3 * route / 20.0 / 3.0 + 10  # about the route at top speed, with margin
    (u,) = plan.uavs
    assert [v.waypoint for v in u.visits] == [0]
    end = u.samples[u.arrival_index]
    assert abs(end.x) <= 5.0 + 1e-6 and abs(end.y) <= 5.0 + 1e-6


def test_tour_bound_is_the_obstacle_free_optimum_and_never_above_the_plan():
    from planning.milp.build import build
    from planning.milp.cuts import _visit_fuel, tour_bound

    wps = (Waypoint(at=(100.0, 40.0)), Waypoint(at=(180.0, -30.0)))
    uav = (Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), final=(260.0, 0.0, 10.0, 0.0)),)
    free = problem(uavs=uav, waypoints=wps, vehicle=Vehicle(v_min=0.0, f_max=3.0),
                   planner={"horizon": 45.0, "mip_gap": 1e-5})
    m = build(free, 15, Formulation(), with_cuts=False)
    single = [_visit_fuel(m, 0, w.at, free.tolerance(w), [k for _, k, _ in m.visits[c]])
              for c, w in enumerate(wps)]
    bound = tour_bound(m, single)
    assert bound > max(min(v.values()) for v in single) + 1e-3  # tighter than either waypoint alone
    plain = solve(free, formulation=Formulation(cuts=False))
    assert plain.status == "optimal"
    # no obstacles and no minimum speed: the tour bound is the optimum itself
    assert bound == pytest.approx(plain.objective, rel=1e-4)
    blocked = dataclasses.replace(free, obstacles=(Obstacle.square((160.0, 10.0), 20.0),))
    plan = solve(blocked)
    assert plan.status == "optimal" and plan.objective >= bound - 1e-6


def test_a_short_horizon_is_told_how_long_a_plan_must_at_least_be():
    plan = solve(problem(planner={"horizon": 9.0}))
    reason = plan.extra["infeasible_reason"]
    # 300 m from 10 m/s with at most 20 m/s and 3 s steps: reachability rules out fewer than 5 steps
    shortest = float(reason.split("no plan can take less than ")[1].split(" s")[0])
    assert 12.0 <= shortest <= 21.0
    assert shortest % 3.0 == 0.0
    longer = solve(problem(planner={"horizon": shortest}))
    assert longer.status in ("optimal", "feasible", "infeasible")
    if longer.status == "infeasible":
        assert longer.extra["infeasible_family"] == "horizon"
    assert solve(problem(planner={"horizon": shortest - 3.0})).extra.get("infeasible_family") == "horizon"


def test_automatic_horizon_counts_the_turns_of_a_sluggish_vehicle():
    """The thesis vehicle (1.5 N: 47 m of turn radius even at 5 m/s) doubling back at a waypoint
    needs far longer than length / v_max; a horizon sized without the turn has no plan at all."""
    from planning.milp.horizon import auto_horizon_s, flown_time_s

    uav = (Uav(name="u", start=(0.0, 0.0, 8.0, 0.0), goal=(0.0, 60.0)),)
    pr = problem(uavs=uav, waypoints=(Waypoint(at=(300.0, 0.0)),), vehicle=Vehicle(f_max=1.5),
                 planner={"horizon": None, "cost": "fuel", "time_limit": 6.0})
    flown = flown_time_s(pr, 0, cap_s=600.0)
    straight = (300.0 + math.hypot(300.0, 60.0)) / 20.0
    assert flown is not None and flown > 1.5 * straight
    assert auto_horizon_s(pr) >= flown - 1e-9
    plan = solve(pr)
    assert plan.status in ("optimal", "feasible") and plan.safe
    check_plan_physics(pr, plan)


def test_formulation_describe_names_every_switch():
    import dataclasses

    from planning.milp.options import Formulation

    switches = [f.name for f in dataclasses.fields(Formulation) if f.type in ("bool", bool)]
    every = Formulation(**{name: True for name in switches})
    assert every.describe().split("+") == [*switches, "minspeed=log"]
    assert Formulation.thesis().describe() == "minspeed=direction"
