"""Search scenarios that once failed in bench/search_robustness.py, each cut down to its cause."""

import dataclasses
import math

import numpy as np
from shapely.geometry import LineString, Point

from planning.problem import Obstacle, Uav
from planning.safety import check_plan
from planning.search import iamsar, lawnmower, patch
from planning.search.plan_search import plan_search
from planning.search.routing import known_region, limits_of, route, route_margin
from planning.search.spec import parse_search
from planning.search.timing import Limits, Track, flyover_polyline, line, timed
from planning.search.track_bypass import lead_in_m
from tests.planning.search.conftest import make_problem


def with_boxes(problem, *boxes):
    blocks = tuple(Obstacle(polygon=((x0, y0), (x1, y0), (x1, y1), (x0, y1))) for x0, y0, x1, y1 in boxes)
    return dataclasses.replace(problem, obstacles=blocks)


def seeable(problem, spec):
    """Coverage no plan can beat: what lies deeper than r_cam inside a grown obstacle is out of sight."""
    blind = patch.blind_region(problem, spec, limits_of(problem))
    return 1.0 - (blind.area / spec.area.area if blind is not None else 0.0)


def test_a_track_of_no_length_is_one_sample_at_rest():
    # A UAV the share gives nothing to flies start -> base on the spot (IndexError before).
    limits = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)
    samples = timed(line((5.0, 7.0), (5.0, 7.0), limits), limits, 1.0)
    assert len(samples) == 1 and (samples[0].x, samples[0].y, samples[0].vx) == (5.0, 7.0, 0.0)


def test_a_uav_far_away_with_no_share_stays_on_its_base():
    problem = make_problem((0.0, 0.0), (-20000.0, 0.0))
    plan = plan_search(problem, parse_search({"pattern": "creeping_line", "area": [0.0, 50.0, 600.0, 450.0],
                                              "camera_range": 150.0}))
    far = plan.uavs[1]
    assert all(math.dist((s.x, s.y), (-20000.0, 0.0)) < 1e-9 for s in far.samples)
    assert plan.safe and plan.extra["coverage"]["fraction"] >= 0.99
    # The lawnmower's tour too (a one-sample path made no LineString: robustness seed 99 before).
    mower = plan_search(problem, parse_search({"area": [0.0, 50.0, 600.0, 450.0], "camera_range": 150.0,
                                               "planner": "heuristic"}))
    assert len(mower.uavs[1].samples) == 1 and mower.extra["coverage"]["fraction"] >= 0.99


def test_a_wide_turning_vehicle_keeps_the_lanes_an_obstacle_does_not_touch():
    # 1.5 N: turn radius 933 m. The way around the block used to start and end a full turn radius
    # before and after it, cutting out the neighbouring passes: 74 % coverage.
    problem = with_boxes(make_problem((1177.6, -325.3), f_max=1.5), (659.9, 1207.1, 988.1, 1316.7))
    spec = parse_search({"pattern": "parallel_track", "area": [122.5, -382.9, 1241.4, 1864.4],
                         "camera_range": 124.0, "gamma": 0.6})
    assert lead_in_m(limits_of(problem)) < limits_of(problem).turn_radius() / 3
    plan = plan_search(problem, spec)
    assert plan.safe, plan.extra["safety"]
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)
    assert implied_force_max(plan.uavs[0].samples, 2.8) <= 1.25 * 1.5


def test_the_camera_sees_round_an_obstacle_in_the_lanes():
    # Lanes cut by the block lose the strip the camera could see from its far side; the patch
    # flies the ring just outside the routing margin and adds waypoints for it.
    problem = with_boxes(make_problem((0.0, 0.0)), (250.0, 250.0, 400.0, 400.0))
    spec = parse_search({"area": [0.0, 0.0, 700.0, 700.0], "camera_range": 60.0, "gamma": 0.8,
                         "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert plan.safe, plan.extra["safety"]
    assert any("added around the obstacles" in n for n in plan.extra["notes"])
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)


def test_a_pattern_detour_is_followed_by_a_patch_for_what_it_missed():
    # The expanding square's way around the block kept 96 % of the area in sight before.
    problem = with_boxes(make_problem((0.0, 0.0)), (300.0, 250.0, 500.0, 300.0))
    spec = parse_search({"pattern": "expanding_square", "area": [0.0, 0.0, 800.0, 600.0],
                         "camera_range": 60.0})
    plan = plan_search(problem, spec)
    assert plan.safe, plan.extra["safety"]
    assert any("stop(s) added after the pattern" in n for n in plan.extra["notes"])
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)


def test_a_base_closer_to_an_obstacle_than_the_routing_margin_can_take_off():
    # 1.5 N: routing margin 93 m; the base is 40 m from the block ("start lies inside obstacle 0
    # grown by the 93.3 m margin" before).
    problem = with_boxes(make_problem((0.0, 0.0), f_max=1.5), (40.0, -100.0, 200.0, 100.0))
    limits = limits_of(problem)
    assert route_margin(limits) > 40.0
    corners = route((0.0, 0.0), (400.0, 0.0), problem, limits)
    assert not LineString(corners).intersects(problem.obstacles[0].shape.buffer(-1e-6))
    spec = parse_search({"pattern": "expanding_square", "center": [600.0, 0.0], "radius": 300.0,
                         "camera_range": 200.0})
    plan = plan_search(problem, spec)
    assert plan.safe, plan.extra["safety"]
    assert plan.extra["coverage"]["fraction"] >= 0.99


def test_a_stop_next_to_an_obstacle_corner_is_left_out_like_the_routes_see_it():
    # Routes grow obstacles with mitred corners; a waypoint 1.2 margins off a corner, diagonally,
    # is outside a round buffer but inside the grown obstacle a route cannot start from.
    problem = with_boxes(make_problem((0.0, 0.0)), (100.0, 100.0, 200.0, 200.0))
    limits = limits_of(problem)
    m = route_margin(limits)
    corner = Point(200.0 + 1.2 * m / math.sqrt(2), 200.0 + 1.2 * m / math.sqrt(2))
    assert not problem.obstacles[0].shape.buffer(m).contains(corner)
    assert patch.blocked_region(problem, limits).contains(corner)


def test_a_sector_wider_than_the_camera_is_flown_again_turned():
    assert iamsar.sector_passes(200.0, 100.0) == 1
    assert iamsar.sector_passes(300.0, 100.0) == 2  # IAMSAR's second search, turned 30 degrees
    pts = iamsar.sector((0.0, 0.0), 300.0, 0.0, passes=2)
    assert len(pts) == 19 and math.dist(pts[9], (0.0, 0.0)) < 1e-9
    plan = plan_search(make_problem((0.0, 0.0)), parse_search(
        {"pattern": "sector", "center": [700.0, 0.0], "radius": 500.0, "camera_range": 120.0}))
    assert plan.extra["coverage"]["fraction"] >= 0.99  # one pass saw 57 % of such discs


def test_a_fly_over_turn_tightens_instead_of_swinging_into_an_obstacle():
    limits = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)  # turn radius 93 m
    # Flying north past (0, 0) to a point behind to the west: the wide left turn crosses the block.
    pts = [(-300.0, 0.0), (0.0, 0.0), (-60.0, -150.0)]
    problem = with_boxes(make_problem((0.0, 0.0)), (20.0, -140.0, 70.0, -60.0))
    problem = dataclasses.replace(problem, uavs=(Uav(name="u", start=(-300.0, 0.0, 0.0, 0.0)),))
    block = problem.obstacles[0].shape
    wide = flyover_polyline(pts, limits)
    assert LineString(wide.xy).intersects(block)
    tight = flyover_polyline(pts, limits, avoid=known_region(problem))
    assert not LineString(tight.xy).intersects(block)
    assert np.min(tight.v_limit) < limits.v_max  # the tighter turn is flown slower
    assert isinstance(tight, Track)


def test_obstacles_near_the_lanes_stay_clear_of_fly_over_turns():
    problem = with_boxes(make_problem((0.0, 0.0)), (310.0, 430.0, 500.0, 560.0))
    spec = parse_search({"area": [0.0, 0.0, 600.0, 800.0], "camera_range": 66.0, "gamma": 0.86,
                         "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert check_plan(plan, [o.polygon for o in problem.obstacles]).safe
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)  # 98.4 % before


def test_the_certificate_agrees_with_a_point_check_where_one_long_buffer_goes_wrong():
    # An expanding square over an L with two blocks (1.5 N): GEOS's buffer of the whole track
    # came back invalid and 0.5 km2 too large, so the patch saw no gap and the plan missed 6 %.
    polygon = [[62.2, 207.2], [2810.4, 207.2], [2810.4, 1617.9], [907.4, 1617.9], [907.4, 2287.8],
               [62.2, 2287.8]]
    problem = with_boxes(make_problem((2496.4, -493.4), f_max=1.5), (2165.9, 79.1, 2507.9, 463.5),
                         (209.6, 225.6, 598.2, 371.2))
    spec = parse_search({"pattern": "expanding_square", "polygon": polygon, "camera_range": 354.8,
                         "gamma": 0.99})
    plan = plan_search(problem, spec)
    flown = LineString([(s.x, s.y) for s in plan.uavs[0].samples])
    x0, y0, x1, y1 = spec.area.bounds
    gx, gy = np.meshgrid(np.linspace(x0, x1, 120), np.linspace(y0, y1, 120))
    spots = [Point(x, y) for x, y in zip(gx.ravel(), gy.ravel(), strict=True)]
    inside = [p for p in spots if spec.area.contains(p)]
    seen = sum(flown.distance(p) <= 354.8 for p in inside) / len(inside)
    assert abs(plan.extra["coverage"]["fraction"] - seen) < 0.01
    assert seen >= 0.99


def test_a_detour_flown_over_its_corners_keeps_its_turns_out_of_the_obstacle():
    # Sector search over a thin rotated polygon (15 N, four blocks): no rounded way round the
    # third block stayed clear, and the fly-over fallback swung 4 m into it.
    polygon = [[-413.3, -52.0], [-733.6, 188.8], [-1685.6, -1077.1], [-1577.9, -1158.0],
               [-2106.7, -1861.2], [-1894.1, -2021.1]]
    problem = with_boxes(make_problem((-1622.1, -1587.9), (-562.1, 1847.8)),
                         (-490.4, 1983.2, -371.7, 2075.4), (-2044.7, -1749.2, -1830.1, -1557.6),
                         (-1470.4, -1148.9, -1247.9, -971.8), (-1416.4, -1907.5, -1332.3, -1736.5))
    spec = parse_search({"pattern": "sector", "polygon": polygon, "camera_range": 91.0, "gamma": 0.72})
    plan = plan_search(problem, spec)
    assert check_plan(plan, [o.polygon for o in problem.obstacles]).safe
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)


def implied_force_max(samples, mass):
    return max(mass * math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t)
               for a, b in zip(samples, samples[1:], strict=False) if b.t > a.t)


def test_kinks_in_a_track_are_flown_slowly_enough_for_the_force_limit():
    # A reversal (rounded_polyline cannot round it) and a join at 60 degrees; at 1.5 N the lawnmower
    # of robustness seed 0 asked for 27 N (18 f_max) at such a reversal.
    limits = Limits(v_max=20.0, v_min=5.0, accel=1.5 / 2.8)
    kinked = Track(np.array([(0.0, 0.0), (300.0, 0.0), (0.0, 0.0)]), np.full(3, 20.0)) + \
        line((0.0, 0.0), (150.0, 260.0), limits)
    legs = [np.linspace((0.0, 0.0), (300.0, 0.0), 61), np.linspace((300.0, 0.0), (0.0, 0.0), 61)[1:],
            np.linspace((0.0, 0.0), (150.0, 260.0), 61)[1:]]
    dense = Track(np.vstack(legs), np.full(181, 20.0))
    for trk in (kinked, dense):
        samples = timed(trk, limits, 1.0, mass=2.8)
        assert implied_force_max(samples, 2.8) <= 1.25 * 1.5
        assert math.dist((samples[-1].x, samples[-1].y), (150.0, 260.0)) < 1e-6
    # A drawn arc flown at its own speed keeps that speed (the bend limit does not bite there).
    arc = np.array([(200.0 * math.cos(t), 200.0 * math.sin(t)) for t in np.linspace(0, math.pi, 126)])
    v_arc = limits.speed_for_radius(200.0)
    samples = timed(Track(arc, np.full(len(arc), v_arc)), limits, 1.0, v_start=v_arc, v_end=v_arc)
    assert min(math.hypot(s.vx, s.vy) for s in samples) > 0.97 * v_arc


def test_the_certificate_says_how_much_of_the_area_no_safe_flight_can_see():
    problem = with_boxes(make_problem((0.0, 0.0)), (200.0, 200.0, 400.0, 400.0))
    spec = parse_search({"pattern": "creeping_line", "area": [0.0, 0.0, 600.0, 600.0],
                         "camera_range": 60.0})
    plan = plan_search(problem, spec)
    cov = plan.extra["coverage"]
    # The block grown by the 10 m margin and 2 m, less the 60 m the camera reaches: a 104 m square.
    assert abs(cov["out_of_reach_fraction"] - 104.0 ** 2 / 600.0 ** 2) < 0.002
    assert any("cannot be seen" in n for n in plan.extra["notes"])
    assert cov["fraction"] >= 0.99 * (1.0 - cov["out_of_reach_fraction"])
    assert plan.safe, plan.extra["safety"]


def test_lanes_too_close_for_the_turn_radius_are_flown_in_passes():
    # 1.5 N: the tightest turn above v_min = 5 m/s has radius 58 m; lanes 93 m apart were refused
    # ("lane turns are flown at 4.5 m/s, below the minimum airspeed") though every third is reachable.
    problem = make_problem((0.0, -300.0), f_max=1.5)
    spec = parse_search({"area": [0.0, 0.0, 600.0, 300.0], "camera_range": 66.0, "gamma": 0.71,
                         "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert any("passes" in n for n in plan.extra["notes"])
    assert plan.safe and plan.extra["coverage"]["fraction"] >= 0.99
    assert implied_force_max(plan.uavs[0].samples, 2.8) <= 1.25 * 1.5
    # Where the turns onto a column still dip below v_min, the plan says so.
    slow = plan.extra["below_v_min_s"]
    assert slow == 0 or any("below the minimum airspeed" in n and "wider" in n for n in plan.extra["notes"])
    # Columns three apart within a pass, each pass starting again from the west side.
    xs = [run[0][0] for run in lawnmower.skip_order(lawnmower.lanes(spec.area, 66.0, 0.71), 3)]
    steps = [b - a for a, b in zip(xs, xs[1:], strict=False)]
    assert all(d > 2 * lawnmower.spacing(66.0, 0.71) or d < 0 for d in steps)  # the last column sits closer
    assert sum(d < 0 for d in steps) == 2 and sorted(xs) == sorted(set(xs))


def test_every_sampled_step_stays_within_the_force_limit_on_a_tight_lane_end():
    # Two UAVs from one base over a convex polygon (15 N, fixed order): a lane end with the next
    # waypoint close behind was flown so that one 1 s step asked for 19.8 N; each step now holds.
    polygon = [[738.6, 581.5], [683.3, 770.0], [373.3, 1986.3], [969.5, 2245.8], [1017.4, 1317.2]]
    problem = with_boxes(make_problem((2352.8, 861.2), (2352.8, 861.2)), (2293.8, 1152.6, 2540.0, 1404.9),
                         (2304.9, 343.5, 2514.7, 622.3))
    spec = parse_search({"polygon": polygon, "camera_range": 124.1, "gamma": 1.0, "order": "fixed",
                         "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert plan.safe and plan.extra["coverage"]["fraction"] >= 0.99
    assert max(implied_force_max(u.samples, 2.8) for u in plan.uavs) <= 15.0 * 1.001


def test_auto_does_not_build_a_milp_too_large_to_solve_in_its_time_limit():
    calls = []

    def solver(problem, **kw):  # stands in for planning.milp.solve; must not be reached
        calls.append(problem)
        raise AssertionError("the MILP was built")

    # About 420 waypoints and 1250 steps: 43 s of model building under a 5 s limit before.
    problem = make_problem((0.0, 0.0), time_limit=5.0)
    spec = parse_search({"area": [0.0, 0.0, 2000.0, 1800.0], "camera_range": 66.0, "gamma": 0.86,
                         "planner": "auto"})
    plan = plan_search(problem, spec, solver=solver)
    assert not calls and plan.extra["planner_used"] == "heuristic"
    assert any("MILP skipped" in n and "visit binaries" in n for n in plan.extra["notes"])
    # The thesis-sized case still goes to the MILP under auto.
    small = parse_search({"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 200.0, "planner": "auto"})
    try:
        plan_search(make_problem((0.0, 0.0)), small, solver=solver)
    except AssertionError:
        pass
    assert len(calls) == 1


def test_a_plan_flown_above_v_min_between_take_off_and_landing_reports_no_slow_time():
    plan = plan_search(make_problem((0.0, 0.0)), parse_search(
        {"pattern": "creeping_line", "area": [0.0, 50.0, 850.0, 550.0], "camera_range": 120.0}))
    assert plan.extra["below_v_min_s"] == 0
    assert not any("below the minimum airspeed" in n for n in plan.extra["notes"])


def test_steps_near_rest_are_slowed_too_when_they_need_more_than_f_max():
    # Three 1.5 N UAVs over an L (lanes flown in passes): landing, a step slower than the track's
    # spacing found no track point to slow down and kept asking 1.94 N.
    polygon = [[-181.6, -318.6], [-266.9, 275.9], [-1596.2, 85.2], [-1536.2, -333.3], [-2485.7, -469.6],
               [-2460.5, -645.6]]
    problem = make_problem((-2656.9, 338.4), (-1000.7, -1659.8), (-1355.0, 1358.0), f_max=1.5)
    spec = parse_search({"polygon": polygon, "camera_range": 38.2, "gamma": 0.6, "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert plan.extra["coverage"]["fraction"] >= 0.99
    assert max(implied_force_max(u.samples, 2.8) for u in plan.uavs) <= 1.5 * 1.001


def test_a_transit_into_the_pattern_turns_round_an_obstacle_corner_without_cutting_it():
    # Robustness seed 161: uav2's way in from its base runs down the block's west side and turns
    # east round its south-west corner onto its share. The routed corner was rounded at the turn
    # radius (75 m at 20 m/s): the arc began 75 m before the corner and cut 5.5 m into the block.
    problem = with_boxes(make_problem((932.1, 1386.2), (1397.9, 2544.2), separation=20.0),
                         (1273.6, 1108.3, 1662.8, 1200.7))
    spec = parse_search({"pattern": "creeping_line", "camera_range": 33.9, "gamma": 0.8, "order": "fixed",
                         "polygon": [[1312.7, 736.0], [929.0, 940.5], [717.1, 1325.0], [736.2, 1429.6],
                                     [1344.0, 1430.9], [1525.5, 1183.6]], "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert check_plan(plan, [o.polygon for o in problem.obstacles]).safe
    assert plan.extra["coverage"]["fraction"] >= 0.99 * seeable(problem, spec)


def test_a_small_pattern_hemmed_in_by_obstacles_is_flown_where_it_is_free():
    # Robustness seed 127: a 215 m spiral between two blocks, the 1.5 N vehicle (93 m routing
    # margin). Every point of it lies within the widest margin the bypass cuts at (281 m), so the
    # whole track was cut out and nothing was left to fly (a crash). Its outer laps are free.
    problem = with_boxes(make_problem((1774.4, 504.0), f_max=1.5),
                         (2007.4, 250.3, 2082.3, 423.6), (1797.1, 226.5, 1938.7, 421.2))
    spec = parse_search({"pattern": "spiral", "camera_range": 50.8, "gamma": 0.6, "center": [1950.9, 464.3],
                         "radius": 215.3, "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert check_plan(plan, [o.polygon for o in problem.obstacles]).safe
    assert plan.extra["coverage"]["fraction"] > 0.5


def test_the_force_repair_of_a_sampled_turn_never_slows_below_v_min():
    # Robustness seed 149: a creeping line with lanes 33 m apart for the agile vehicle. Its lane
    # ends are turned by replacement loops at 1.25 r_min, whose speed is 12 % above v_min; where a
    # sampled step still needed more than f_max, the repair slowed it by 0.8 at a time, to
    # 4.3 m/s of 5: 5 s below v_min (seed 188: 21 s, down to 4.0 m/s).
    problem = with_boxes(make_problem((-95.1, 152.1)), (-373.8, 319.2, -242.6, 528.7),
                         (-19.1, -191.7, 189.7, -17.5))
    spec = parse_search({"pattern": "creeping_line", "camera_range": 33.2, "gamma": 0.5, "order": "fixed",
                         "area": [-324.0, -472.1, 240.9, 846.4], "planner": "heuristic"})
    plan = plan_search(problem, spec)
    assert plan.extra["below_v_min_s"] == 0.0
    limits = limits_of(problem)
    worst = max(math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t)
                for u in plan.uavs for a, b in zip(u.samples, u.samples[1:], strict=False))
    assert worst <= 1.25 * limits.accel  # the force the robustness bench allows
