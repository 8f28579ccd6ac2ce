from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from missions.commands import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TURNS,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
)
from missions.convert import (
    ConversionError,
    ConvertOptions,
    Loiter,
    plan_to_all_missions,
    plan_to_missions,
)
from missions.fence_rally import fence_and_rally, operating_area, plan_fence_and_rally
from missions.formats import qgc_plan, wpl
from missions.items import MissionItem, raw_items_equal
from planning.geodesy import LocalFrame
from tests.missions.plans import HOME, arc, path_along, plan_of, square

FRAME = LocalFrame(HOME.lat, HOME.lon, HOME.alt)
LOCATED = {MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND, MAV_CMD_NAV_LOITER_TURNS,
           MAV_CMD_NAV_LOITER_UNLIM}

# A detour around a square obstacle: the straight line start -> goal would cross it.
DETOUR = plan_of(path_along([(0, 0), (200, 130), (400, 0), (900, 0)]), obstacles=[square(200, 0, 60)])


def _local(items, start=0):
    """Positions of the located items, back in local metres (through the degrees on the wire)."""
    pts = [(i.lat_deg, i.lon_deg) for i in items[start:] if i.command in LOCATED]
    n, e = FRAME.to_local([p[0] for p in pts], [p[1] for p in pts])
    return np.column_stack([n, e])


def test_items_lie_on_the_plan_and_map_back_to_their_samples():
    m = plan_to_missions(DETOUR)
    plan_xy = np.array([(s.x, s.y) for s in DETOUR.uavs[0].samples])
    planned = LineString(plan_xy)
    for seq, item in enumerate(m.items):
        k = m.sample_of_seq[seq]
        if item.command not in LOCATED or seq == 0:
            continue
        n, e = FRAME.point_to_local(item.lat_deg, item.lon_deg)
        assert np.hypot(n - plan_xy[k, 0], e - plan_xy[k, 1]) < 0.05  # exactly its sample (1e-7 deg)
        assert planned.distance(Point(n, e)) < 0.5
    assert m.sample_for(len(m.items) - 1) == len(plan_xy) - 1
    assert m.sample_for(99999) is None


def test_ardupilot_layout_home_takeoff_waypoints_rtl():
    # Out around the obstacle and back towards home: the straight RTL at the end is clear.
    m = plan_to_missions(plan_of(path_along([(0, 0), (200, 130), (400, 0), (400, 200), (100, 200)]),
                                 obstacles=[square(200, 0, 60)]))
    commands = [i.command for i in m.items]
    assert commands[0] == MAV_CMD_NAV_WAYPOINT and m.items[0].frame == 0  # home, AMSL
    assert (m.items[0].x, m.items[0].y, m.items[0].z) == (634305000, 103951000, 40.0)
    assert commands[1] == MAV_CMD_NAV_TAKEOFF and m.items[1].param1 == 15.0 and m.items[1].z == 100.0
    assert commands[2] == MAV_CMD_DO_CHANGE_SPEED and m.items[2].param2 == 17.0
    assert commands[-1] == MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert {i.frame for i in m.items[1:] if i.command in LOCATED} == {6}
    assert [i.seq for i in m.items] == list(range(len(m.items)))
    assert m.sample_of_seq[0] is None and m.sample_of_seq[1] == 0


def test_px4_terrain_and_land_at_base():
    path = path_along([(0, 0), (300, 0), (300, 300)], arrival=True)
    m = plan_to_missions(plan_of(path), options=ConvertOptions(autopilot="px4", terrain=True))
    assert m.items[0].command == MAV_CMD_NAV_TAKEOFF  # no home item for PX4
    assert m.items[-1].command == MAV_CMD_NAV_LAND and m.items[-1].z == 0.0
    assert {i.frame for i in m.items if i.command in LOCATED} == {11}


def test_thinning_drops_straight_samples_but_keeps_the_detour_clear_of_the_obstacle():
    full = plan_to_missions(DETOUR, options=ConvertOptions(thin=False))
    thin = plan_to_missions(DETOUR)
    assert len(thin.items) < len(full.items) / 2
    xy = _local(thin.items, start=1)
    flown = LineString(xy)
    obstacle = Polygon(DETOUR.obstacles[0].polygon)
    assert flown.distance(obstacle) >= 2.0  # the configured clearance, checked on what the vehicle gets
    # ...and the thinned path stays within the deviation of the plan, both ways (densified check).
    planned = LineString([(s.x, s.y) for s in DETOUR.uavs[0].samples])
    assert shapely.hausdorff_distance(flown, planned, densify=0.01) <= 5.0 + 0.05


def test_thinning_without_obstacle_check_would_cut_through():
    # Same geometry with a huge allowed deviation: only the obstacle check keeps the corner.
    options = ConvertOptions(max_deviation_m=1000.0)
    m = plan_to_missions(DETOUR, options=options)
    xy = _local(m.items, start=1)
    assert LineString(xy).distance(Polygon(DETOUR.obstacles[0].polygon)) >= 2.0
    no_obstacles = plan_of(DETOUR.uavs[0])
    cut = _local(plan_to_missions(no_obstacles, options=options).items, start=1)
    assert LineString(cut).intersects(Polygon(DETOUR.obstacles[0].polygon))  # the check is what saved it


# Samples 51 m apart on a 400 m circle: dropping one makes a 3.25 m sagitta.
@pytest.mark.parametrize(("max_dev", "fewer"), [(0.5, False), (3.0, False), (3.5, True), (20.0, True)])
def test_thinned_curves_stay_within_the_deviation(max_dev, fewer):
    plan = plan_of(path_along(arc(400.0, 0.0, 270.0, 200)))
    m = plan_to_missions(plan, options=ConvertOptions(max_deviation_m=max_dev))
    flown = LineString(_local(m.items, start=1))
    planned = LineString([(s.x, s.y) for s in plan.uavs[0].samples])
    assert shapely.hausdorff_distance(flown, planned, densify=0.01) <= max_dev + 0.05
    assert (len(m.kept_samples) < len(plan.uavs[0].samples) - 1) == fewer


def test_many_obstacles_every_thinned_leg_is_clear():
    rng = np.random.default_rng(7)
    corners = [(0.0, 0.0)] + [(150.0 * k, float(rng.uniform(-120, 120))) for k in range(1, 12)]
    planned = LineString(corners)
    obstacles = []
    for cx in np.arange(75, 1650, 150):
        for cy in (-200, -100, 0, 100, 200):
            o = Polygon(square(cx, cy, 25))
            if o.distance(planned) > 3.0:
                obstacles.append(square(cx, cy, 25))
    plan = plan_of(path_along(corners), obstacles=obstacles)
    m = plan_to_missions(plan, options=ConvertOptions(max_deviation_m=60.0, end="none"))
    flown = LineString(_local(m.items, start=1))
    for o in obstacles:
        assert flown.distance(Polygon(o)) >= 2.0
    assert len(m.kept_samples) < len(plan.uavs[0].samples) - 1


def test_speed_changes_become_do_change_speed_and_acceptance_follows_speed():
    path = path_along([(0, 0), (2000, 0)], speed=[8.0] * 10 + [20.0] * 100)
    plan = plan_of(path)
    m = plan_to_missions(plan, options=ConvertOptions(speed_change_m_s=2.0))
    speeds = [(i.seq, i.param2) for i in m.items if i.command == MAV_CMD_DO_CHANGE_SPEED]
    assert [v for _, v in speeds] == [8.0, 20.0]
    waypoints = [MissionItem.from_raw(i) for i in m.items if i.command == MAV_CMD_NAV_WAYPOINT][1:]
    radii = [w.acceptance_radius_m for w in waypoints]
    assert radii[0] == 12.0 and radii[-1] == 30.0  # v * dt / 2, whole metres
    seq_20 = speeds[1][0]
    k = m.sample_of_seq[seq_20]
    assert abs(np.hypot(path.samples[k].vx, path.samples[k].vy) - 20.0) < 1e-9


def test_visits_are_kept_with_radius_at_most_delta_or_loitered():
    path = path_along([(0, 0), (600, 0), (600, 600)], visits=[7, 20])
    plan = plan_of(path)
    m = plan_to_missions(plan, options=ConvertOptions(waypoint_tolerance_m=4.0))
    assert {7, 20} <= set(m.kept_samples)
    seq = m.sample_of_seq.index(7)
    assert m.items[seq].command == MAV_CMD_NAV_WAYPOINT and m.items[seq].param2 == 4.0
    loitered = plan_to_missions(plan, options=ConvertOptions(loiter_at_visits=Loiter(turns=2, radius_m=-50)))
    loiters = [i for i in loitered.items if i.command == MAV_CMD_NAV_LOITER_TURNS]
    assert [(i.param1, i.param3) for i in loiters] == [(2.0, -50.0), (2.0, -50.0)]
    assert [loitered.sample_of_seq[i.seq] for i in loiters] == [7, 20]


def test_seq_for_resumes_at_the_next_nav_item():
    m = plan_to_missions(DETOUR)
    k = m.kept_samples[2]
    seq = m.seq_for(k)
    assert m.sample_of_seq[seq] == k and m.items[seq].command == MAV_CMD_NAV_WAYPOINT


def test_converted_missions_round_trip_exactly_through_both_file_formats():
    m = plan_to_missions(DETOUR, options=ConvertOptions(loiter_at_visits=Loiter()))
    extra = plan_fence_and_rally(DETOUR, home=HOME,
                                 area=[(-100, -300), (1000, -300), (1000, 300), (-100, 300)],
                                 bases=[(0.0, 0.0)])
    ms = m.mission_set(extra)
    assert raw_items_equal(wpl.parse(wpl.dump(ms.mission)), ms.mission)
    back = qgc_plan.parse(qgc_plan.dump(ms))
    for part in ("mission", "fence", "rally"):
        assert raw_items_equal(getattr(back, part), getattr(ms, part)), part


def test_fence_and_rally_from_a_plan():
    area = [(-100, -300), (1000, -300), (1000, 300), (-100, 300)]
    ms = plan_fence_and_rally(DETOUR, home=HOME, area=area, bases=[(0.0, 0.0), (900.0, 0.0)],
                              rally_altitude_m=80)
    commands = [i.command for i in ms.fence]
    assert commands == [5001] * 4 + [5002] * 4 + [5000]
    assert all(i.param1 == 4 for i in ms.fence[:8]) and {i.mission_type for i in ms.fence} == {1}
    n, e = FRAME.to_local([i.lat_deg for i in ms.fence[4:8]], [i.lon_deg for i in ms.fence[4:8]])
    assert np.max(np.abs(np.column_stack([n, e]) - np.array(DETOUR.obstacles[0].polygon))) < 0.02
    assert [(i.command, i.z, i.frame, i.mission_type) for i in ms.rally] == [(5100, 80.0, 3, 2)] * 2
    assert ms.mission == ()


def test_fence_has_the_polygons_it_is_given_and_refuses_a_base_outside_the_area():
    from planning.problem import Obstacle

    known = Obstacle.square((200.0, 0.0), 20.0).polygon
    ms = fence_and_rally([known], home=HOME)
    assert len(ms.fence) == 4 and ms.rally == ()
    with pytest.raises(ConversionError, match="outside the inclusion area"):
        fence_and_rally([known], home=HOME, area=square(0, 0, 50), bases=[(500.0, 0.0)])
    with pytest.raises(ConversionError, match="cross itself"):
        fence_and_rally([((0, 0), (10, 10), (10, 0), (0, 10))], home=HOME)


def test_mavsdk_reads_a_converted_plan_with_its_fence(mavsdk_mission_raw):
    m = plan_to_missions(DETOUR)
    ms = m.mission_set(plan_fence_and_rally(DETOUR, home=HOME, bases=[(0.0, 0.0)]))
    imported = mavsdk_mission_raw.import_qgroundcontrol_mission_from_string(qgc_plan.dump(ms))
    assert [(i.command, i.x, i.y) for i in imported.mission_items[1:]] == [
        (i.command, i.x, i.y) for i in ms.mission[1:]]
    # MAVSDK's importer drops the breach return point; the polygons must match.
    assert [(i.command, i.x, i.y, i.param1) for i in imported.geofence_items] == [
        (i.command, i.x, i.y, i.param1) for i in ms.fence if i.command != 5000]
    assert [(i.x, i.y, i.z) for i in imported.rally_items] == [(i.x, i.y, i.z) for i in ms.rally]


def test_choosing_the_uav_and_bad_plans():
    two = plan_of(path_along([(0, 0), (300, 0)], name="a"), path_along([(0, 50), (300, 50)], name="b"))
    with pytest.raises(ConversionError, match="2 UAVs"):
        plan_to_missions(two)
    with pytest.raises(ConversionError, match="no UAV 'c'"):
        plan_to_missions(two, uav="c")
    assert set(plan_to_all_missions(two)) == {"a", "b"}
    assert plan_to_missions(two, uav="b").uav == "b"
    with pytest.raises(ConversionError, match="no paths"):
        plan_to_missions(plan_of())
    with pytest.raises(ConversionError, match="end must be"):
        ConvertOptions(end="crash")


def test_thinning_cost_stays_small_on_a_long_plan():
    plan = plan_of(path_along(arc(3000.0, 0.0, 300.0, 400), dt=1.0))
    m = plan_to_missions(plan)
    assert len(plan.uavs[0].samples) > 900 and len(m.kept_samples) < len(plan.uavs[0].samples) / 3
    assert shapely.get_num_points(LineString(_local(m.items, start=1))) == len(m.kept_samples) + 1


def test_an_inclusion_fence_the_plan_itself_would_breach_is_refused():
    with pytest.raises(ConversionError, match="leaves the inclusion area"):
        plan_fence_and_rally(DETOUR, home=HOME, area=[(-100, -300), (500, -300), (500, 300), (-100, 300)])


def test_a_path_that_reaches_a_goal_in_flight_is_not_landed_there():
    flying = path_along([(0, 0), (300, 0)])
    flying = type(flying)(name=flying.name, samples=flying.samples, arrival_index=len(flying.samples) - 1)
    plan = plan_of(flying)
    assert plan_to_missions(plan).items[-1].command == MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert plan_fence_and_rally(plan, home=HOME).rally == ()  # a goal is no rally point
    landed = plan_of(path_along([(0, 0), (300, 0)], arrival=True))
    assert plan_to_missions(landed).items[-1].command == MAV_CMD_NAV_LAND
    assert len(plan_fence_and_rally(landed, home=HOME).rally) == 1


def test_acceptance_radius_shrinks_where_cutting_the_corner_would_graze_an_obstacle():
    path = path_along([(0, 0), (90, 0), (90, 90)], speed=10.0)  # samples 30 m apart, corner at (90, 0)
    corner = next(k for k, s in enumerate(path.samples) if (round(s.x), round(s.y)) == (90, 0))

    def radius(obstacles):
        m = plan_to_missions(plan_of(path, obstacles=obstacles), options=ConvertOptions(thin=False))
        return m.items[m.sample_of_seq.index(corner)].param2

    assert radius([]) == 15.0  # v * dt / 2
    tight = square(80, 10, 4)  # 6 m inside both legs: the path clears it, a 15 m corner cut would not
    r = radius([tight])
    assert r == 7.0
    cut = Polygon([(90 - r, 0), (90, 0), (90, r)])
    assert cut.distance(Polygon(tight)) >= 2.0


@pytest.mark.parametrize("thin", [True, False])
def test_landing_descends_along_the_glide_slope_not_as_a_dive(thin):
    path = path_along([(0, 0), (1500, 0), (1500, -700)], arrival=True)
    m = plan_to_missions(plan_of(path), options=ConvertOptions(thin=thin, glide_slope_deg=5.0))
    nav = [i for i in m.items[2:] if i.command in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND)]
    assert nav[-1].command == MAV_CMD_NAV_LAND and nav[-1].z == 0.0
    xy = _local(nav)
    slope = np.tan(np.radians(5.0))
    for k in range(len(nav) - 1):
        assert nav[k].z - nav[k + 1].z <= np.hypot(*(xy[k + 1] - xy[k])) * slope + 0.1
    assert max(i.z for i in nav) == 100.0
    if not thin:
        assert sum(0 < i.z < 100 for i in nav) >= 10  # a gradual approach, sample by sample


def test_rtl_through_an_obstacle_is_refused_and_auto_loiters_instead():
    # DETOUR ends at (900, 0): straight home would cross the obstacle at (200, 0).
    auto = plan_to_missions(DETOUR)
    assert auto.items[-1].command == MAV_CMD_NAV_LOITER_UNLIM
    with pytest.raises(ConversionError, match="RTL .* through an obstacle"):
        plan_to_missions(DETOUR, options=ConvertOptions(end="rtl"))
    none = plan_to_missions(DETOUR, options=ConvertOptions(end="none"))
    assert none.items[-1].command == MAV_CMD_NAV_WAYPOINT


def test_a_loiter_circle_that_would_enter_an_obstacle_is_refused():
    path = path_along([(0, 0), (300, 0), (300, 300)], visits=[6])  # visit at (300, 6)
    near = plan_of(path, obstacles=[square(360, 0, 10)])  # 50 m from the visit
    with pytest.raises(ConversionError, match="60 m loiter at plan sample 6"):
        plan_to_missions(near, options=ConvertOptions(loiter_at_visits=Loiter(radius_m=60)))
    ok = plan_to_missions(near, options=ConvertOptions(loiter_at_visits=Loiter(radius_m=30)))
    assert MAV_CMD_NAV_LOITER_TURNS in [i.command for i in ok.items]


def test_operating_area_is_four_corners_around_paths_areas_and_bases_with_the_margin():
    plan = plan_of(path_along([(0, 0), (600, 0), (600, 400)]), path_along([(0, 100), (300, 500)], name="b"))
    area = [(200.0, 200.0), (500.0, 200.0), (500.0, 700.0), (200.0, 700.0)]
    corners = operating_area(plan, areas=[area], bases=[(-100.0, -50.0)], margin_m=40.0)
    assert len(corners) == 4
    ring = Polygon(corners).buffer(-39.99)
    points = [(s.x, s.y) for u in plan.uavs for s in u.samples] + area + [(-100.0, -50.0)]
    assert all(ring.covers(Point(p)) for p in points)
    # and it is a fence that the plan itself never breaches
    ms = plan_fence_and_rally(plan, home=plan.home, area=corners, bases=[(-100.0, -50.0)])
    assert [i.command for i in ms.fence[:4]] == [5001] * 4
    with pytest.raises(ConversionError, match="margin"):
        operating_area(plan, margin_m=0.0)


def test_a_final_loiter_blocked_around_the_end_turns_into_a_clear_tangent_circle():
    # The path ends at (300, 300) heading east; an obstacle 40 m north of the end blocks a 60 m circle
    # around it and the circle on the left; the one on the right (south) is clear, flown clockwise.
    path = path_along([(0, 0), (300, 0), (300, 300)])
    plan = plan_of(path, obstacles=[square(350, 300, 10)])
    m = plan_to_missions(plan, options=ConvertOptions(end="loiter"))
    loiter = MissionItem.from_raw(m.items[-1])
    assert loiter.command == MAV_CMD_NAV_LOITER_UNLIM and loiter.loiter_radius_m == 60.0
    centre = FRAME.point_to_local(loiter.lat_deg, loiter.lon_deg)
    end = (path.samples[-1].x, path.samples[-1].y)
    assert np.allclose(centre, (end[0] - 60.0, end[1]), atol=0.05)
    circle = Point(centre).buffer(60.0)
    assert circle.distance(Polygon(square(350, 300, 10))) >= 2.0  # the clearance


def test_no_final_loiter_tighter_than_the_plan_turns_and_a_map_draws_it_without_one(tmp_path, capsys):
    from gcs.cli import main

    # A gentle 300 m arc: the plan never turns tighter, so no loiter under 300 m is flyable; RTL home
    # (the arc's centre) crosses an obstacle, a 60 m circle at the end another.
    plan = plan_of(path_along(arc(300.0, -90.0, 0.0, 40)),
                   obstacles=[square(150, 0, 20), square(300, 50, 10)])
    with pytest.raises(ConversionError, match="no loiter circle at the end of the path of 'uav1'"):
        plan_to_missions(plan)
    source = tmp_path / "arc.json"
    source.write_text(plan.to_json())
    assert main(["export", str(source), "--out", str(tmp_path / "arc.plan")]) == 1
    assert "plan the way back, or end with land or none" in capsys.readouterr().err
    assert main(["export", str(source), "--out", str(tmp_path / "arc.kml")]) == 0
    assert "drawn without an end item" in capsys.readouterr().err
    assert main(["export", str(source), "--out", str(tmp_path / "arc.plan"), "--end", "none"]) == 0


def test_a_final_loiter_is_joined_from_a_waypoint_at_the_goal():
    # Ends at (600, 300) heading north. Joined from the previous waypoint, the vehicle's tangent
    # onto the 60 m circle round the end would graze the obstacle, and it would count as arrived
    # wherever it met the circle, up to 60 m short of the goal. A waypoint at the goal comes first:
    # the vehicle flies the plan to the goal and joins the circle from there.
    path = path_along([(0, 0), (0, 300), (600, 300)])
    obstacle = square(540, 358, 4)
    end = (path.samples[-1].x, path.samples[-1].y)
    assert Point(end).buffer(62.0).distance(Polygon(obstacle)) > 0  # the circle itself is clear
    m = plan_to_missions(plan_of(path, obstacles=[obstacle]), options=ConvertOptions(end="loiter"))
    goal, loiter = (MissionItem.from_raw(it) for it in m.items[-2:])
    assert goal.command == MAV_CMD_NAV_WAYPOINT
    assert np.allclose(FRAME.point_to_local(goal.lat_deg, goal.lon_deg), end, atol=0.05)
    assert loiter.command == MAV_CMD_NAV_LOITER_UNLIM and abs(loiter.loiter_radius_m) == 60.0
    assert np.allclose(FRAME.point_to_local(loiter.lat_deg, loiter.lon_deg), end, atol=0.05)
    assert m.sample_of_seq[-2:] == (len(path.samples) - 1,) * 2
