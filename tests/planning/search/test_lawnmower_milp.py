"""The lawnmower through the real MILP (planning.milp.solve), kept to a few seconds."""

import math

from planning.milp import solve
from planning.search.lawnmower_plan import AUTO_WAIT_S
from planning.search.plan_search import closest_approach, plan_search
from planning.search.spec import parse_search
from tests.planning.search.conftest import make_problem


def test_two_uav_milp_visits_every_waypoint_returns_home_and_keeps_apart():
    prob = make_problem((0.0, 0.0), (400.0, 0.0))
    spec = parse_search({"area": [0.0, 100.0, 400.0, 250.0], "camera_range": 150.0, "planner": "milp"})
    plan = plan_search(prob, spec, solver=solve, time_limit=30.0)
    assert plan.status in ("optimal", "feasible") and plan.extra["planner_used"] == "milp"
    n = len(plan.extra["search_waypoints"])
    assert sorted(v.waypoint for u in plan.uavs for v in u.visits) == list(range(n))
    tol = prob.planner.waypoint_tolerance
    for u, p in zip(prob.uavs, plan.uavs, strict=True):
        home = p.samples[p.arrival_index]
        assert math.dist((home.x, home.y), u.base) <= tol * math.sqrt(2) + 1e-6
        # ... and stays there (6.20).
        assert all(math.dist((s.x, s.y), (home.x, home.y)) <= 2 * tol for s in p.samples[p.arrival_index:])
    assert closest_approach(plan.uavs) >= prob.planner.separation
    assert plan.safe
    # The horizon came from the tour length (6.25), not from the scenario.
    assert prob.planner.horizon is None
    assert plan.extra["milp"]["horizon_s"] > plan.extra["flight_time_s"] * 0.9
    assert plan.extra["coverage"]["fraction"] >= 0.99


def test_the_milp_is_given_the_heuristic_tour_as_its_first_warm_start_route():
    prob = make_problem((0.0, 0.0), (400.0, 0.0))
    spec = parse_search({"area": [0.0, 100.0, 400.0, 250.0], "camera_range": 150.0, "planner": "milp"})
    heur = plan_search(prob, parse_search({"area": [0.0, 100.0, 400.0, 250.0], "camera_range": 150.0,
                                           "planner": "heuristic"}))
    seen = {}

    def spy(problem, **kw):
        seen.update(kw, problem=problem)
        return solve(problem, **kw)

    plan_search(prob, spec, solver=spy, time_limit=30.0)
    orders = seen["orders"]
    assert sorted(c for o in orders for c in o) == list(range(len(seen["problem"].waypoints)))
    # the same waypoints per UAV as the heuristic tour visits
    assert [sorted(v.waypoint for v in u.visits) for u in heur.uavs] == [sorted(o) for o in orders]


def _thesis(case: int):
    from pathlib import Path

    from planning.scenario_spec import parse_scenario

    root = Path(__file__).resolve().parents[3]
    text = (root / f"scenarios/search_thesis_case{case}.toml").read_text(encoding="utf-8")
    sc = parse_scenario(text, "case")
    return sc.problem, sc.search


def test_the_milp_starts_next_to_the_tour_it_was_given():
    """Thesis 6.10.3: the warm start flies the tour's own track (126 s), not its order at 0.75 v_max."""
    from dataclasses import replace

    problem, spec = _thesis(3)
    firsts: dict[bool, float] = {}

    def solver(pr, *, keep_tracks: bool, **kw):
        got: list[float] = []
        if not keep_tracks:
            kw.pop("tracks")
        kw["progress"] = lambda p: got.append(p.incumbent)
        kw["enough"] = lambda p: "the first answer is all this test needs"
        plan = solve(pr, **kw)
        firsts[keep_tracks] = got[0]
        return plan

    for keep in (True, False):
        plan = plan_search(problem, replace(spec, planner="milp"), time_limit=20.0,
                           solver=lambda pr, keep=keep, **kw: solver(pr, keep_tracks=keep, **kw))
        tour = plan.extra["heuristic"]["flight_time_s"]
    # The inscribed 10-gon costs 5 %; its own references start 25 % or more behind the tour.
    assert firsts[True] <= 1.1 * tour < firsts[False]


def test_auto_is_never_worse_than_the_tour_and_says_why_it_stopped():
    from dataclasses import replace

    for case in (2, 3):
        problem, spec = _thesis(case)
        plan = plan_search(problem, replace(spec, planner="auto"), solver=solve, time_limit=60.0)
        e = plan.extra
        assert e["flight_time_s"] <= e["heuristic"]["flight_time_s"] + 1e-9
        # The MILP is given what is left of auto's wait after the tour (how long the whole plan
        # takes on this machine is the benchmark's to say, bench/search_bench.py).
        assert e["milp"]["time_limit_s"] <= AUTO_WAIT_S - e["heuristic"]["plan_time_s"] + 1e-9
        if e["milp"].get("stopped"):
            assert any(e["milp"]["stopped"] in n for n in e["notes"])
        if case == 2:  # fixed order: the MILP proves it cannot beat the tour's 128 s, and ends there
            assert e["planner_used"] == "heuristic"
            assert "no plan of its model flies under 128 s" in e["milp"]["stopped"]
        elif "model_flight_s" in e["milp"]:
            # The MILP's model flies case 3 in 108 s, but its visiting order is the tour's own: flown
            # by the one model both share, it is no faster, and the choice is made on that model.
            m = e["milp"]
            assert m["model_flight_s"] < m["flight_time_s"]
            faster = m["flight_time_s"] < e["heuristic"]["flight_time_s"] - 0.5
            assert e["planner_used"] == ("milp" if faster else "heuristic")
            assert any("flown as the tour is" in n for n in e["notes"])
        else:
            # No MILP plan within auto's wait. Which valid stop comes first depends on the warm start
            # and on how far the probes get in wall-clock time, so any of them may be the reason; the
            # tour is kept and the note says why.
            assert e["planner_used"] == "heuristic"
            stop = e["milp"]["stopped"]
            assert any(why in stop for why in ("time limit", "found neither a faster plan",
                                               "no plan of its model flies under")), stop
            assert any(n.startswith("heuristic tour kept") and stop in n for n in e["notes"])
