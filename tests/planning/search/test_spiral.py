import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from planning.search import spiral
from planning.search.plan_search import plan_search
from planning.search.spec import parse_search
from planning.search.timing import Limits

LIM = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)


@pytest.mark.parametrize("base", [(0.0, 0.0), (900.0, 0.0), (900.0, 900.0), (-500.0, 700.0), (425.0, -400.0)])
def test_spiral_geometry(base):
    sp = spiral.design((425.0, 300.0), 300.0, 100.0, base)
    assert sp.b == pytest.approx(100.0 / math.pi) and sp.a == pytest.approx(100.0)  # 7.39, 7.40
    for th in (0.0, 1.0, 5.0):
        assert float(sp.radius(th) - sp.radius(th + 2 * math.pi)) == pytest.approx(200.0)  # 2 r_cam
    # Inward: the radius shrinks to the centre.
    assert float(sp.radius(0.0)) == pytest.approx(400.0)
    assert float(sp.radius(sp.theta_max)) == pytest.approx(0.0)
    # Entry: the first segment continues the straight line from the base (points away from it).
    p0, p1 = sp.point(0.0), sp.point(0.01)
    seg = (p1 - p0) / np.hypot(*(p1 - p0))
    away = (p0 - np.asarray(base)) / np.hypot(*(p0 - np.asarray(base)))
    assert sp.entry_tangent and float(seg @ away) > 0.9999
    # Length: closed form (7.34) against the sampled spiral.
    assert sp.track(LIM, step=1.0).length == pytest.approx(sp.length, rel=1e-4)


def test_waypoint_chords_stay_within_tolerance():
    sp = spiral.design((0.0, 0.0), 500.0, 80.0, (-1500.0, 0.0))
    wps = sp.waypoints(tolerance=3.0)
    chords = LineString(wps)
    dense = sp.point(np.linspace(0.0, sp.theta_max, 20000))
    worst = max(chords.distance(Point(p)) for p in dense[::10])
    assert worst <= 3.0 * 1.05
    assert len(wps) < len(dense) / 20  # and far fewer points than the dense curve


def test_speed_respects_curvature():
    sp = spiral.design((0.0, 0.0), 400.0, 100.0, (-1000.0, 0.0))
    trk = sp.track(LIM)
    th = np.linspace(0, sp.theta_max, len(trk.v_limit))
    assert np.all(trk.v_limit <= LIM.v_max + 1e-9)
    # Centripetal acceleration v^2 kappa never exceeds f_max / m (corrected 7.69).
    kappa = sp.curvature(np.clip(th, 0, sp.theta_max))
    assert trk.v_limit[-1] ** 2 * float(kappa[-1]) <= LIM.lateral * 1.0001


def test_moving_target_overlaps_laps():
    moving = spiral.design((0.0, 0.0), 400.0, 100.0, (-1000.0, 0.0), target_speed=1.0, v_lap=20.0)
    assert moving.beta > 0
    lap = 2 * math.pi * moving.b
    assert lap == pytest.approx(200.0 - moving.beta)
    # beta is what the target covers in the first lap (7.45), within the mean-radius estimate.
    assert moving.beta == pytest.approx(1.0 * 2 * math.pi * (moving.r_start - lap / 2) / 20.0, rel=1e-3)
    with pytest.raises(spiral.SpiralError, match="target speed"):
        spiral.design((0.0, 0.0), 400.0, 100.0, (-1000.0, 0.0), target_speed=15.0)


def test_los_return_reaches_base_from_a_bad_heading():
    trk = spiral.los_return((500.0, 500.0), heading=math.pi / 2, goal=(0.0, 0.0), limits=LIM)
    assert tuple(trk.xy[-1]) == (0.0, 0.0)
    assert trk.length < 1.5 * math.hypot(500, 500) + 4 * LIM.turn_radius()


def test_spiral_plan_covers_the_disc(one_uav):
    spec = parse_search({"pattern": "spiral", "center": [425.0, 300.0], "radius": 300.0,
                         "camera_range": 100.0})
    plan = plan_search(one_uav, spec)
    assert plan.extra["coverage"]["fraction"] >= 0.99
    s = plan.uavs[0].samples
    assert (s[0].x, s[0].y) == (0.0, 0.0) and math.hypot(s[-1].x, s[-1].y) < 1e-6
    info = plan.extra["spiral"]
    assert info["length_sampled_m"] == pytest.approx(info["length_closed_form_m"], rel=1e-3)
