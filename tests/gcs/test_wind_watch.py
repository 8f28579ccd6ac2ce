from __future__ import annotations

from gcs.flight.wind_watch import SETTLE_S, WindWatch


def test_a_lasting_difference_from_the_planned_wind_is_said_once_and_a_gust_not_at_all():
    w = WindWatch(plan_wind=(0.0, 0.0))
    assert w.feed(100.0, 7.2, 270.0, flying=False) is None  # on the ground: not compared
    assert w.feed(101.0, 7.2, 270.0, flying=True) is None
    assert w.feed(105.0, 1.0, 270.0, flying=True) is None  # it settles back: the clock restarts
    assert w.feed(106.0, 7.2, 270.0, flying=True) is None
    said = w.feed(106.0 + SETTLE_S, 7.3, 271.0, flying=True)
    assert said is not None and "7.3 m/s from 271 deg" in said and "calm air" in said
    assert w.feed(200.0, 7.3, 271.0, flying=True) is None  # once


def test_an_estimate_near_the_planned_wind_is_not_said():
    w = WindWatch(plan_wind=(0.0, 8.0))  # 8 m/s from the west
    for t in range(0, 60, 2):
        assert w.feed(float(t), 7.2, 268.0, flying=True) is None
    other = WindWatch(plan_wind=(0.0, 8.0))
    for t in range(0, 30, 2):
        said = other.feed(float(t), 8.0, 90.0, flying=True)
    assert said is None and other.said  # said once, on the way
