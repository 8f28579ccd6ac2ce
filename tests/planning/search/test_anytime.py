"""The search MILP's stop rule: its bound against the best plan in hand and the wait per step."""

import pytest

from planning.milp.run import SolveProgress
from planning.search.anytime import WorthWaiting


def _at(t: float, incumbent: float | None, bound: float | None) -> SolveProgress:
    return SolveProgress(t, incumbent, bound, None, "incumbent")


def test_goes_on_while_the_bound_leaves_more_to_gain_than_a_step_costs():
    rule = WorthWaiting(heuristic_s=126.0)
    assert rule(_at(0.1, 132.0, None)) is None
    assert rule(_at(0.4, 132.0, 102.0)) is None  # 24 s to gain over the tour, for 0.3 s
    assert rule(_at(3.0, 132.0, 117.0)) is None  # 9 s for 2.6 s


def test_stops_when_the_bound_cannot_beat_the_tour():
    rule = WorthWaiting(heuristic_s=118.0)
    assert rule(_at(0.7, 126.0, 111.0)) is None
    why = rule(_at(2.1, 126.0, 120.0))
    assert why and "120 s" in why and "118 s" in why


def test_stops_when_the_gain_left_is_less_than_the_last_step_took():
    rule = WorthWaiting(heuristic_s=126.0)
    assert rule(_at(4.5, 123.0, 117.0)) is None  # 6 s to gain, 4.5 s spent: worth one more step
    why = rule(_at(8.4, 123.0, 120.0))  # 3 s left to gain, the step took 3.9 s
    assert why and "3 s" in why and "3.9 s" in why
    assert [p.elapsed_s for p in rule.history] == [4.5, 8.4]


def test_the_gain_is_counted_from_the_better_of_tour_and_incumbent():
    rule = WorthWaiting(heuristic_s=100.0)
    rule(_at(1.0, 140.0, 60.0))
    # The MILP's own plan is far worse than the tour: only 100 - 98 = 2 s is left to gain.
    assert rule(_at(4.0, 140.0, 98.0)) is not None


def test_stops_after_steps_that_moved_neither_plan_nor_bound():
    rule = WorthWaiting(heuristic_s=143.0)
    assert rule(_at(2.2, 186.0, 96.0)) is None
    assert rule(_at(4.7, 186.0, 96.0)) is None  # one step without news: it may still come
    why = rule(_at(7.2, 186.0, 96.0))
    assert why and "2 steps (5.0 s)" in why and "96 s" in why


def test_the_camera_tolerance_keeps_the_corner_in_sight():
    import math

    from planning.search import lawnmower

    r, gamma = 178.0, 0.8
    tol = lawnmower.visit_tolerance(r, gamma)
    corner = math.hypot(*(2 * [lawnmower.first_offset(r, gamma)]))  # 6.4: r sqrt(gamma)
    assert corner + tol == pytest.approx(r)
    assert tol < r * (1 - gamma)  # the lanes' own overlap on each side is more


def test_a_first_step_without_a_plan_counts_as_fruitless():
    rule = WorthWaiting(heuristic_s=1064.0)
    assert rule(_at(1.9, None, 330.0)) is None
    why = rule(_at(3.7, None, 330.0))
    assert why and "2 steps (3.7 s)" in why
