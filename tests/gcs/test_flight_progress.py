"""Mission items against plan samples: the pure part of following a flight."""

from gcs.contacts import VehiclePose
from gcs.flight.progress import (
    first_item_ahead,
    loitering_at_end,
    passed_waypoints,
    point_segment_distance,
    remaining_path,
)
from missions.items import MissionSet, RawItem
from planning.plan import Plan, Sample, UavPath, Visit
from planning.site import Home

# An L: north 0..200 then east to 200; items 1..5 map to samples 0, 1, 2, 3, 4.
POINTS = [(0.0, 0.0), (100.0, 0.0), (200.0, 0.0), (200.0, 100.0), (200.0, 200.0)]
SAMPLES = tuple(Sample(t=float(i), x=x, y=y, vx=0.0, vy=0.0) for i, (x, y) in enumerate(POINTS))
INDEX = {i + 1: i for i in range(len(POINTS))}


def pose(x: float, y: float) -> VehiclePose:
    return VehiclePose(x=x, y=y, heading_rad=0.0)


def test_remaining_path_runs_from_the_vehicle_to_its_current_item_and_on():
    assert remaining_path(SAMPLES, INDEX, 3, pose(150.0, 5.0)) == [(150.0, 5.0), *POINTS[2:]]
    assert remaining_path(SAMPLES, INDEX, 3, None) == POINTS[2:]


def test_past_the_last_mapped_item_only_the_last_sample_is_left():
    assert remaining_path(SAMPLES, INDEX, 9, None) == [POINTS[-1]]


def test_the_item_ahead_ends_the_leg_nearest_the_vehicle():
    assert first_item_ahead(SAMPLES, INDEX, (150.0, 3.0)) == 3  # on the leg 2 -> 3
    assert first_item_ahead(SAMPLES, INDEX, (190.0, 150.0)) == 5  # beside the leg 4 -> 5
    assert first_item_ahead(SAMPLES, {}, (0.0, 0.0)) == 0


def test_passed_waypoints_are_those_visited_before_the_current_item():
    visits = (Visit(waypoint=7, index=1), Visit(waypoint=8, index=3))
    path = UavPath(name="uav1", samples=SAMPLES, visits=visits)
    assert passed_waypoints(path, INDEX, 3) == {7}
    assert passed_waypoints(path, INDEX, 5) == {7, 8}
    assert passed_waypoints(path, INDEX, 42) == set()  # an item the plan does not map


def test_a_plan_ending_in_a_loiter_is_flown_once_the_vehicle_circles_there():
    plan = Plan(status="optimal", objective=1.0, bound=1.0, mip_gap=0.0, solve_time_s=0.1, dt=1.0,
                home=Home(lat=60.0, lon=10.0, alt=0.0), altitude=100.0,
                uavs=(UavPath(name="uav1", samples=SAMPLES),), safe=True)
    loiter = RawItem(seq=5, frame=6, command=17, param3=60.0)  # NAV_LOITER_UNLIM, 60 m radius
    missions = MissionSet(mission=(*(RawItem(seq=s, frame=6, command=16) for s in range(1, 5)), loiter))
    samples = plan.uavs[0].samples
    assert loitering_at_end(samples, missions, INDEX, 5, pose(200.0, 290.0))  # within 1.5 r + 10
    assert not loitering_at_end(samples, missions, INDEX, 5, pose(200.0, 301.0))
    assert not loitering_at_end(samples, missions, INDEX, 4, pose(200.0, 200.0))  # not the last item
    waypoint_end = MissionSet(mission=(*missions.mission[:4], RawItem(seq=5, frame=6, command=16)))
    assert not loitering_at_end(samples, waypoint_end, INDEX, 5, pose(200.0, 200.0))


def test_point_segment_distance_clamps_to_the_ends():
    assert point_segment_distance((5.0, 3.0), (0.0, 0.0), (10.0, 0.0)) == 3.0
    assert point_segment_distance((13.0, 4.0), (0.0, 0.0), (10.0, 0.0)) == 5.0
    assert point_segment_distance((3.0, 4.0), (0.0, 0.0), (0.0, 0.0)) == 5.0
