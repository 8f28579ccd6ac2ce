"""The tracking model (planning/tracking.py) against the track the real ArduPlane flies: plan-like
samples 66 m apart round an arc, a hairpin and a right angle, a flight the model's period scale was
not fitted to. The model must follow the flown track far closer than the straight legs the plan's
safety check assumes, and closer with its calibrated period than with the nominal one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from planning.tracking import Guidance, Leg, fly
from tests.real.autopilots import arduplane
from tests.real.waypoint_flight import fly_waypoints

INSTANCE = 5  # as tests/real/test_launch.py: its module is done with it before this one starts
HOME = (63.43, 10.39, 0.0)
ALTITUDE = 60.0


def _waypoints() -> list[tuple[float, float, float]]:
    wps = [(400.0, 0.0, 20.0)]
    for k in range(1, 8):  # an arc of radius 150 m to the right, 25 deg per sample
        wps.append((400.0 + 150.0 * math.sin(k * 0.44), 150.0 - 150.0 * math.cos(k * 0.44), 15.0))
    n, e, _ = wps[-1]
    return [*wps, (n - 300.0, e + 60.0, 10.0), (n - 300.0, e + 260.0, 10.0), (n + 200.0, e + 300.0, 5.0)]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    with arduplane(INSTANCE, tmp_path_factory.mktemp("tracking"), home=(*HOME, 0.0)) as v:
        return fly_waypoints(v.connect_url, HOME, 0.0, ALTITUDE, _waypoints())


def _errors(flight, guidance: Guidance) -> tuple[np.ndarray, np.ndarray]:
    """(distance of each flown fix to the predicted track, to the straight legs), from the
    moment the first waypoint after the take-off became current."""
    fixes = flight.from_seq(2)
    _, n0, e0, heading, speed = fixes[0]
    wps = _waypoints()
    predicted = fly([Leg((n, e), a, 22.0) for n, e, a in wps], (n0, e0), heading, max(speed, 10.0),
                    guidance, origin=(n0, e0))
    model = LineString(predicted.points)
    legs = LineString([(n0, e0)] + [(n, e) for n, e, _ in wps])
    flown = [Point(f[1], f[2]) for f in fixes]
    return np.array([model.distance(p) for p in flown]), np.array([legs.distance(p) for p in flown])


def test_the_model_follows_the_flown_track_far_closer_than_the_straight_legs(flight):
    model, legs = _errors(flight, Guidance.arduplane())
    # measured: model p95 7 m, worst 10.5 m; straight legs p95 40 m, worst 43 m (taking off from
    # elsewhere, so that the first leg came in from the side: model 14 / 18 m, legs 44 / 53 m)
    assert legs.max() > 35.0  # the corners really are flown wide
    assert np.percentile(model, 95) < 22.0 and model.max() < 28.0, (model.max(), legs.max())
    assert model.max() < 0.6 * legs.max()


def test_the_calibrated_period_fits_better_than_the_nominal_one(flight):
    calibrated, _ = _errors(flight, Guidance.arduplane())
    nominal, _ = _errors(flight, Guidance(period_s=15.0))
    assert calibrated.max() < nominal.max()  # measured: 10.5 m against 16.5 m
