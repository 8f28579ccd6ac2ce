"""The L1 tracking model: it swings wide of corners as ArduPlane does, more for sharper turns and
higher speeds, converges back onto each leg, and passes waypoints as ArduPlane's rules say."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from planning.tracking import ARDUPLANE_PERIOD_SCALE, Guidance, Leg, fly


def _overshoot(turn_deg: float, speed: float, guidance: Guidance | None = None) -> float:
    """Farthest the track gets from the two straight legs of one corner at (1000, 0)."""
    a = np.radians(turn_deg)
    corner = (1000.0, 0.0)
    after = (1000.0 + 1500.0 * np.cos(a), 1500.0 * np.sin(a))
    track = fly([Leg(corner, 5.0), Leg(after, 5.0)], (0.0, 0.0), 0.0, speed, guidance)
    legs = LineString([(0.0, 0.0), corner, after])
    return max(legs.distance(Point(p)) for p in track.points)


def test_a_straight_leg_is_flown_straight_and_ends_at_its_waypoint():
    track = fly([Leg((800.0, 0.0), 10.0)], (0.0, 0.0), 0.0, 20.0)
    assert np.max(np.abs(track.points[:, 1])) < 1e-6
    assert track.reached == [len(track.points) - 1]
    assert abs(track.points[-1, 0] - 790.0) < 1.5  # inside the 10 m acceptance radius


def test_sharper_turns_and_higher_speeds_swing_wider():
    assert _overshoot(30, 22) < _overshoot(90, 22) < _overshoot(150, 22)
    assert _overshoot(90, 15) < _overshoot(90, 22) < _overshoot(90, 30)
    # a tighter roll limit or a longer L1 period: wider still
    assert _overshoot(90, 22, Guidance(roll_limit_deg=30)) > _overshoot(90, 22)
    assert _overshoot(90, 22, Guidance(period_s=30)) > _overshoot(90, 22)


def test_the_track_converges_onto_the_next_leg():
    corner, after = (1000.0, 0.0), (1000.0, 2000.0)
    track = fly([Leg(corner, 5.0), Leg(after, 5.0)], (0.0, 0.0), 0.0, 22.0)
    late = track.points[track.times > track.times[track.reached[0]] + 60.0]
    assert np.max(np.abs(late[:, 0] - 1000.0)) < 1.0  # back on the east-going leg


def test_a_waypoint_behind_the_plane_is_passed_at_its_finish_line():
    # starting past the waypoint (the line square to the leg): passed at once, not circled back to
    track = fly([Leg((100.0, 0.0), 0.0), Leg((100.0, 500.0), 5.0)], (150.0, 0.0), 0.0, 20.0,
                origin=(0.0, 0.0))
    assert track.reached[0] == 0


def test_arduplane_tuning_scales_its_period():
    g = Guidance.arduplane(navl1_period=15.0, roll_limit_deg=50.0)
    assert g.period_s == pytest.approx(15.0 * ARDUPLANE_PERIOD_SCALE) and g.roll_limit_deg == 50.0
    with pytest.raises(ValueError):
        Guidance(roll_limit_deg=95.0)
