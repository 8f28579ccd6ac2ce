"""The fallback ladder's geometry: time to a contact, the detour, the hold point, predictions."""

import math

import pytest
from shapely.geometry import LineString, Point, Polygon

from gcs.flight.hold_circle import choose_hold
from planning.fixed_wing import fly_towards, predict_on_circle, time_to_entry, turn_in_wind
from planning.geometric_detour import detour_plan
from planning.problem import G
from planning.site import Home
from planning.visibility import NoPathError

HOME = Home(lat=60.0, lon=10.0, alt=0.0)
AHEAD = ((150.0, -40.0), (230.0, -40.0), (230.0, 40.0), (150.0, 40.0))  # 80-m square, x north


def test_time_to_entry_along_a_polyline():
    assert time_to_entry([(0.0, 0.0), (300.0, 0.0)], AHEAD, 20.0) == pytest.approx(7.5)
    assert time_to_entry([(0.0, 0.0), (100.0, 0.0), (100.0, 300.0)], AHEAD, 10.0) == math.inf
    assert time_to_entry([(160.0, 0.0), (300.0, 0.0)], AHEAD, 10.0) == 0.0


def test_detour_enters_its_route_by_a_turn_the_vehicle_can_fly_and_stays_clear():
    # Heading east at 20 m/s, the route goes north: a 45-degree bank turns on a 41-m circle.
    plan = detour_plan((0.0, 0.0, 0.0, 20.0), (400.0, 0.0), [AHEAD], dt=3.0, home=HOME, altitude=50.0,
                       name="u")
    s = plan.uavs[0].samples
    path = LineString([(q.x, q.y) for q in s])
    assert path.intersection(Polygon(AHEAD).buffer(-1e-6)).length == 0.0
    assert (s[-1].x, s[-1].y) == pytest.approx((400.0, 0.0))
    # About a quarter turn at 0.48 rad/s takes ~3 s; the route starts where it ends.
    assert 2.5 < plan.extra["turn_s"] < 3.6
    r = 400.0 / G
    assert plan.extra["route"][0][1] == pytest.approx(r, abs=3.0)
    times = [q.t for q in s]
    assert times == sorted(times)


def test_a_detour_whose_first_turn_would_cross_an_obstacle_is_refused():
    with pytest.raises(NoPathError, match="turn onto the detour"):
        detour_plan((100.0, -60.0, 0.0, 20.0), (400.0, 0.0), [AHEAD], dt=3.0, home=HOME, altitude=50.0,
                    name="u")


def test_hold_on_the_tangent_circle_when_it_is_clear():
    hold = choose_hold((60.0, 0.0), (20.0, 0.0), [AHEAD], radius=60.0, margin=5.0, turn_radius=41.0)
    assert hold.kind == "loiter" and hold.clear and not hold.ccw
    assert hold.centre == pytest.approx((60.0, 60.0))  # to the right of a vehicle flying north
    assert Point(hold.centre).buffer(60.0).exterior.distance(Polygon(AHEAD)) >= 5.0


def test_hold_turns_away_when_the_tangent_circle_would_touch_the_obstacle():
    wall = ((100.0, 10.0), (300.0, 10.0), (300.0, 200.0), (100.0, 200.0))  # to the right and ahead
    hold = choose_hold((100.0, 0.0), (20.0, 0.0), [wall], radius=60.0, margin=5.0, turn_radius=41.0)
    assert hold.clear and "turn -" in hold.why  # a left turn, away from the wall
    assert Point(hold.centre).buffer(60.0).exterior.distance(Polygon(wall)) >= 5.0


def test_no_clear_hold_is_said_so():
    hold = choose_hold((100.0, 0.0), (20.0, 0.0), [AHEAD], radius=60.0, margin=5.0, turn_radius=49.0,
                       home=(150.0, 0.0))
    assert not hold.clear and "no clear hold" in hold.why


def test_predictions_on_a_circle_and_towards_targets():
    x, y, vx, vy = predict_on_circle((0.0, 0.0), (20.0, 0.0), (0.0, 60.0), 3.0)  # 1 rad clockwise
    assert (x, y) == pytest.approx((60 * math.sin(1.0), 60 - 60 * math.cos(1.0)))
    assert math.hypot(vx, vy) == pytest.approx(20.0)
    assert fly_towards((0.0, 0.0), (10.0, 0.0), [(100.0, 0.0)], 2.0) == pytest.approx((20.0, 0.0, 10.0, 0.0))


def test_a_turn_in_wind_is_widest_downwind_and_swells_a_tight_loiter():
    # Calm: the present speed's turn, and a 60-m loiter needs no more than a 45-deg bank at 20 m/s.
    turn, widening = turn_in_wind((20.0, 0.0), (0.0, 0.0), bank_deg=45.0, radius=60.0)
    assert turn == pytest.approx(20.0 ** 2 / G) and widening == 0.0
    # 22 m/s of airspeed in 8 m/s of wind, flying upwind (14 m/s over the ground): downwind it
    # makes 30 m/s over the ground, a 91.7-m turn at 45 deg, so a 60-m loiter swells by 31.7 m.
    turn, widening = turn_in_wind((14.0, 0.0), (-8.0, 0.0), bank_deg=45.0, radius=60.0)
    assert turn == pytest.approx(30.0 ** 2 / G) and widening == pytest.approx(turn - 60.0)
    # The vehicle's own estimate may be stronger than the plan's wind: sized by that too.
    assert turn_in_wind((14.0, 0.0), (-8.0, 0.0), bank_deg=45.0, radius=60.0, gust=2.0)[0] == \
        pytest.approx(32.0 ** 2 / G)
