"""The time limit of solve() is one budget shared by every HiGHS run, checked with a fake clock.

Each HiGHS run is charged its whole time limit on the fake clock (the worst case), so the limits
handed out must add up to no more than the budget, whatever the stages do. No real time is measured.
"""

import highspy
import pytest

from planning.milp import Formulation, explain, solve
from planning.milp.budget import Budget
from planning.milp.run import QuietHighs
from planning.problem import Obstacle, PlannerSettings, Problem, Uav, Vehicle, Waypoint
from tests.planning.test_milp import HOME


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def charged(monkeypatch):
    """Fake clock; every HiGHS run advances it by `charge(limit)`; its limit and the time by which
    it could end (start + limit) are recorded."""
    clock = FakeClock()
    limits: list[float] = []
    state = {"charge": lambda limit: limit, "ends": []}

    def fake_run(self):
        _, limit = self.getOptionValue("time_limit")
        if limit < highspy.kHighsInf:  # the cut LPs are part of the model build: no limit, no charge
            limits.append(limit)
            state["ends"].append(clock.now + limit)
            clock.now += state["charge"](limit)
        return highspy.Highs.run(self)

    monkeypatch.setattr(QuietHighs, "run", fake_run)
    return clock, limits, state


def _problem(**planner) -> Problem:
    return Problem(
        home=HOME, vehicle=Vehicle(mass=2.8, v_max=20.0, v_min=5.0, f_max=3.0),
        planner=PlannerSettings(**{"dt": 3.0, "horizon": 45.0, "time_limit": 20.0, **planner}),
        uavs=(Uav(name="u", start=(0.0, 0.0, 10.0, 0.0), goal=(300.0, 0.0)),),
        waypoints=(Waypoint(at=(150.0, 60.0)),), obstacles=(Obstacle.square((200.0, 10.0), 25.0),))


def test_budget_slices_never_exceed_what_is_left():
    clock = FakeClock()
    b = Budget(2.0, clock)
    assert b.slice() == 2.0 and b.slice(cap=0.5) == 0.5 and b.slice(share=0.25) == 0.5
    sub = b.sub(5.0)  # a stage cannot outlive its parent
    clock.now += 1.5
    assert sub.left() == pytest.approx(0.5) and b.left() == pytest.approx(0.5)
    clock.now += 1.0
    assert b.left() == 0.0 and b.expired() and b.slice() == 0.0


@pytest.mark.parametrize("limit", [0.3, 2.0])
def test_every_run_of_a_solve_fits_in_the_time_limit(charged, limit):
    clock, limits, _ = charged
    t0 = clock.now
    plan = solve(_problem(), time_limit=limit, formulation=Formulation(improve=True), clock=clock)
    assert limits, "no HiGHS run was made"
    assert sum(limits) <= limit + 1e-9
    assert clock.now - t0 <= limit + 1e-9
    assert plan.solve_time_s <= limit + 1e-9
    # warm start, improvement and search all had their share: a plan came out of it
    assert plan.status in ("optimal", "feasible") and plan.uavs
    assert plan.extra["time_limit_s"] == limit


@pytest.mark.parametrize("limit", [0.3, 2.0])
def test_the_horizon_search_of_a_min_time_solve_fits_in_the_time_limit(charged, limit):
    clock, limits, _ = charged
    t0 = clock.now
    plan = solve(_problem(cost="time"), time_limit=limit, clock=clock)
    assert limits and sum(limits) <= limit + 1e-9
    assert clock.now - t0 <= limit + 1e-9
    assert plan.status in ("optimal", "feasible") and plan.uavs
    assert plan.bound is None or plan.bound <= plan.objective + 1e-9


def test_a_spent_budget_still_returns_the_warm_start_as_a_plan(charged):
    clock, limits, state = charged
    # the warm start's first dive (its LP relaxation, then the rounded LP that gives the start)
    # eats every second of the budget: the search gets nothing
    charges = iter([0.01])
    state["charge"] = lambda limit: next(charges, 100.0)
    plan = solve(_problem(), time_limit=1.0, clock=clock)
    assert len(limits) == 2 and sum(limits) <= 1.0
    assert plan.status == "feasible" and plan.uavs and plan.mip_gap is None
    assert plan.objective == pytest.approx(plan.extra["fuel"][0], rel=1e-4)


def test_diagnosis_of_an_infeasible_plan_shares_the_budget(charged):
    clock, limits, state = charged
    state["charge"] = lambda limit: min(limit, 0.05)  # runs that answer fast
    pr = _problem(horizon=21.0)  # too short for the detour, but not ruled out by reachability
    t0 = clock.now
    plan = solve(pr, time_limit=1.0, clock=clock)
    assert plan.status == "infeasible"
    assert len(limits) > 1  # the search, then the diagnosis
    assert max(state["ends"]) <= t0 + 1.0 + 1e-9  # no run could outlive the budget
    # any of these is a true reason (the detour to the waypoint is what does not fit)
    assert plan.extra["infeasible_family"] in ("horizon", "target[u]", "waypoint[0]", "unexplained")
    assert plan.extra["infeasible_reason"]


def test_without_time_to_explain_infeasibility_says_so(charged):
    clock, limits, state = charged
    state["charge"] = lambda limit: limit
    plan = solve(_problem(horizon=21.0), time_limit=0.2, explain=False, clock=clock)
    assert plan.status == "infeasible"
    assert sum(limits) <= 0.2 + 1e-9
    assert plan.extra["infeasible_family"] == "unexplained"
    assert "planning.milp.explain" in plan.extra["infeasible_reason"]
    # the explicit diagnosis, given time, names the family
    state["charge"] = lambda limit: min(limit, 0.05)
    family, sentence = explain(_problem(horizon=21.0), time_limit=5.0, clock=clock)
    assert family in ("horizon", "target[u]", "waypoint[0]") and sentence
