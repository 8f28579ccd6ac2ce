"""Search tracks stay at or above v_min between take-off and landing (6.21-6.23, 7.69)."""

import math
import random

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box

from planning.plan import UavPath
from planning.search import dubins, iamsar, spiral
from planning.search.plan_search import below_v_min, plan_search
from planning.search.spec import parse_search
from planning.search.timing import TURN_MARGIN, Limits, airborne, flyover_polyline, rounded_polyline, timed
from tests.planning.search.conftest import make_problem

THESIS = Limits(v_max=20.0, v_min=5.0, accel=1.5 / 2.8)  # r_min = v_min^2 / (0.8 a) = 58 m
AGILE = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)  # r_min = 5.8 m


def slow_seconds(samples, v_min=5.0):
    return below_v_min([UavPath(name="u", samples=tuple(samples))], v_min)


def force_max(samples, mass=2.8):
    return max(mass * math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t)
               for a, b in zip(samples, samples[1:], strict=False))


def test_dubins_paths_end_on_the_goal_pose_and_turn_no_tighter_than_their_radius():
    rng = random.Random(3)
    for _ in range(200):
        p0 = (rng.uniform(-300, 300), rng.uniform(-300, 300))
        p1 = (rng.uniform(-300, 300), rng.uniform(-300, 300))
        h0, h1, r = rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(20, 150)
        best = dubins.paths(p0, h0, p1, h1, r)[0]
        xy = np.vstack([p0, best.points(2.0)])
        assert np.allclose(xy[-1], p1, atol=1e-3 * r)
        d = np.diff(xy, axis=0)
        seg = np.hypot(*d.T)
        assert seg.sum() == pytest.approx(best.length, rel=0.01, abs=0.5)
        turn = np.abs((np.diff(np.arctan2(d[:, 1], d[:, 0])) + math.pi) % (2 * math.pi) - math.pi)
        assert np.all(turn <= (seg[:-1] + seg[1:]) / (2 * r) * 1.01 + 1e-9)  # curvature <= 1/r
        h_end = math.atan2(*(xy[-1] - xy[-2])[::-1])
        assert abs((h_end - h1 + math.pi) % (2 * math.pi) - math.pi) < 2.0 / r
    # A quarter turn onto a point one radius left and one ahead is one arc: pi/2 r.
    assert dubins.paths((0.0, 0.0), 0.0, (100.0, 100.0), math.pi / 2, 100.0)[0].length == pytest.approx(
        50 * math.pi)


@pytest.mark.parametrize("corners", [rounded_polyline, flyover_polyline])
def test_a_reversal_between_lanes_closer_than_two_turn_radii_is_flown_above_v_min(corners):
    # Lanes 40 m apart at 1.5 N: the drawn turn (radius 20 m or a stop-and-turn) needs 2.9 m/s or less.
    lanes = [(0.0, 0.0), (0.0, 600.0), (40.0, 600.0), (40.0, 0.0), (80.0, 0.0), (80.0, 600.0)]
    trk = corners(lanes, THESIS)
    samples = timed(trk, THESIS, 1.0, mass=2.8)
    assert slow_seconds(samples) == (0.0, 5.0)
    assert force_max(samples) <= 1.25 * 1.5
    # The loop goes beyond the lane ends instead of cutting the lanes short (keep_within = 0): it
    # starts where the drawn turn started (fly-over: at the lane end; fly-by: 20 m before it).
    flown = LineString([(s.x, s.y) for s in samples])
    reach = 2.0 if corners is flyover_polyline else 25.0
    assert all(flown.distance(Point(p)) < reach for p in lanes)
    assert max(s.y for s in samples) > 600.0 + THESIS.turn_radius(5.0)


def test_a_right_angle_corner_too_sharp_for_v_min_becomes_a_fly_by_arc_when_allowed():
    # A 1 m dog-leg at the corner leaves room for a 1 m arc only (0.7 m/s).
    trk = rounded_polyline([(0.0, 0.0), (0.0, 500.0), (1.0, 501.0), (500.0, 500.0)], THESIS)
    r = TURN_MARGIN * THESIS.turn_radius(5.0)
    strict = airborne(trk, THESIS, 1.0)  # may drop no flyable point: a loop at the corner
    loose = airborne(trk, THESIS, 1.0, keep_within=r)  # may cut the corner by r: a quarter arc
    assert loose.length < 1000.0 < strict.length
    for t in (strict, loose):
        assert slow_seconds(timed(t, THESIS, 1.0, mass=2.8))[0] == 0
    assert LineString(strict.xy).distance(Point(0.0, 500.0)) < 2.0


def test_a_replacement_turn_keeps_out_of_obstacles_and_none_is_made_where_none_fits():
    lanes = [(0.0, 0.0), (0.0, 600.0), (40.0, 600.0), (40.0, 0.0)]
    trk = flyover_polyline(lanes, THESIS)
    wall = box(-500.0, 650.0, 500.0, 900.0)  # 50 m beyond the lane ends: the loop must go below it
    fixed = airborne(trk, THESIS, 1.0, avoid=wall)
    assert not LineString(fixed.xy).intersects(wall)
    # In a corridor narrower than 2 r_min no turn fits: the track is left as it was (and the plan
    # that flies it reports its slow seconds, as plan_search's notes say).
    corridor = box(-1000.0, -1000.0, 1000.0, 2000.0).difference(box(-15.0, -100.0, 55.0, 620.0))
    kept = airborne(trk, THESIS, 1.0, avoid=corridor)
    distinct = np.concatenate([[True], np.hypot(*np.diff(trk.xy, axis=0).T) > 1e-9])
    assert np.array_equal(kept.xy, trk.xy[distinct])
    assert slow_seconds(timed(kept, THESIS, 1.0, mass=2.8, avoid=corridor))[0] > 0


@pytest.mark.parametrize("limits, r_cam, passes", [(AGILE, 40.0, False), (THESIS, 40.0, True),
                                                   (THESIS, 200.0, True)])
def test_the_spiral_ends_where_its_curvature_allows_v_min_and_the_centre_is_still_seen(limits, r_cam, passes):
    # Agile: the last flyable lap (7 m from the centre) sees it. Thesis vehicle: the laps end 73 m
    # out; with r_cam 40 m the centre, with r_cam 200 m a crescent beside it is left to the passes.
    sp = spiral.design((0.0, 0.0), 400.0, r_cam, (-1500.0, 0.0), v_lap=20.0)
    trk, end = spiral.flyable_track(sp, limits, r_cam)
    r_min = limits.turn_radius(5.0)
    assert end.theta_end < sp.theta_max
    assert 1.0 / float(sp.curvature(end.theta_end)) == pytest.approx(TURN_MARGIN * r_min, rel=1e-6)
    assert (end.centre_passes > 0) == passes
    assert LineString(trk.xy).distance(Point(0.0, 0.0)) <= r_cam
    seen = LineString(trk.xy).buffer(r_cam).intersection(Point(0.0, 0.0).buffer(end.end_radius_m + 10))
    assert seen.area >= 0.99 * Point(0.0, 0.0).buffer(end.end_radius_m + 10).area
    assert slow_seconds(timed(trk, limits, 1.0, v_start=20.0, v_end=20.0, mass=2.8))[0] == 0


def test_a_thesis_vehicle_spiral_plan_is_flown_above_v_min_and_certified():
    # 1.5 N, r_cam 40 m: the inner laps (radius < 58 m) needed down to 0.2 m/s before.
    plan = plan_search(make_problem((-900.0, 0.0), f_max=1.5), parse_search(
        {"pattern": "spiral", "center": [0.0, 0.0], "radius": 300.0, "camera_range": 40.0}))
    assert plan.extra["below_v_min_s"] == 0
    assert plan.extra["coverage"]["fraction"] >= 0.99
    assert plan.extra["spiral"]["centre_passes"] >= 1
    assert any("spiral ends" in n and "through the centre" in n for n in plan.extra["notes"])
    assert plan.safe


def test_parallel_tracks_closer_than_two_turn_radii_are_flown_above_v_min_and_keep_coverage():
    # Robustness seed 66, cut down: tracks 71 m apart at 1.5 N had 470 s below v_min.
    plan = plan_search(make_problem((0.0, -400.0), f_max=1.5), parse_search(
        {"pattern": "parallel_track", "area": [0.0, 0.0, 700.0, 400.0], "camera_range": 38.0, "gamma": 0.93}))
    assert plan.extra["below_v_min_s"] == 0
    assert plan.extra["coverage"]["fraction"] >= 0.99
    assert plan.safe


def test_a_spiral_too_tight_everywhere_for_v_min_is_searched_by_centre_passes_alone():
    # Search radius 40 m at 1.5 N: even the first lap (60 m) is tighter than the 73 m v_min turn.
    sp = spiral.design((0.0, 0.0), 40.0, 20.0, (-900.0, 0.0))
    trk, end = spiral.flyable_track(sp, THESIS, 20.0)
    assert end.theta_end == 0.0 and end.centre_passes >= 2
    disc = Point(0.0, 0.0).buffer(40.0)
    assert LineString(trk.xy).buffer(20.0).intersection(disc).area >= 0.99 * disc.area
    assert slow_seconds(timed(trk, THESIS, 1.0, v_start=20.0, v_end=20.0, mass=2.8))[0] == 0


def test_parallel_tracks_in_passes_keep_every_track_and_join_only_distant_ones():
    area = Polygon([(0, 0), (900, 300), (800, 600), (-100, 300)])  # rotated: tracks not along x
    one = iamsar.parallel_tracks(area, 40.0, 0.9, along_major=True)
    three = iamsar.parallel_tracks(area, 40.0, 0.9, along_major=True, skip=3)
    assert sorted(np.round(one, 6).tolist()) == sorted(np.round(three, 6).tolist())
    # Consecutive tracks (the legs between a track's end and the next one's start) are 3 spacings
    # apart, except where one pass ends and the next begins again from the first side.
    joins = [math.dist(three[k], three[k + 1]) for k in range(1, len(three) - 1, 2)]
    spacing = iamsar.track_spacing(40.0, 0.9)
    assert sum(d < 2.5 * spacing for d in joins) <= 2
