import math

import pytest

from planning.plan import Plan
from planning.search import lawnmower, tour, tour_search
from planning.search.plan_search import SearchPlanError, closest_approach, plan_search
from planning.search.routing import path_with_visits
from planning.search.spec import parse_search
from tests.planning.search.conftest import make_problem

THESIS = {"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 178.0, "planner": "heuristic"}


def test_two_uav_heuristic_lawnmower_visits_all_and_returns(two_uavs):
    # Asking for full coverage picks a fly-over tour, which passes every waypoint.
    spec = parse_search({**THESIS, "coverage_goal": 0.9999})
    plan = plan_search(two_uavs, spec)
    assert plan.extra["heuristic"]["corners"] == "fly-over"
    n = len(plan.extra["search_waypoints"])
    visited = sorted(v.waypoint for u in plan.uavs for v in u.visits)
    assert visited == list(range(n))
    assert plan.extra["heuristic"]["waypoint_miss_max_m"] < 1.0
    for u, p in zip(two_uavs.uavs, plan.uavs, strict=True):
        assert math.dist((p.samples[-1].x, p.samples[-1].y), u.base) < 1e-6
        assert math.hypot(p.samples[-1].vx, p.samples[-1].vy) < 1e-6  # landed
        assert all(math.hypot(s.vx, s.vy) <= 20.0 + 1e-6 for s in p.samples)
    assert closest_approach(plan.uavs) >= two_uavs.planner.separation
    assert plan.extra["planner_used"] == "heuristic"
    cov = plan.extra["coverage"]
    assert cov["fraction"] >= 0.99 and 0 <= cov["overlap_fraction"] < 1
    assert cov["first_seen_s"] <= cov["last_seen_s"] <= plan.extra["flight_time_s"]
    # The certificate travels in plan.json.
    again = Plan.from_json(plan.to_json())
    assert again.extra["coverage"] == cov and again.extra["pattern"] == "lawnmower"


def test_fly_by_tour_is_faster_and_says_how_far_it_passes_waypoints(two_uavs):
    fast = plan_search(two_uavs, parse_search(THESIS))  # coverage_goal 99.5 %
    full = plan_search(two_uavs, parse_search({**THESIS, "coverage_goal": 0.9999}))
    assert fast.extra["coverage"]["fraction"] >= 0.995
    assert fast.extra["flight_time_s"] <= full.extra["flight_time_s"]
    h = fast.extra["heuristic"]
    if h["corners"] == "fly-by":
        assert h["waypoint_miss_max_m"] > 0 and h["waypoints_visited"] <= len(fast.extra["search_waypoints"])


def test_two_uavs_finish_sooner(one_uav, two_uavs):
    spec = parse_search(THESIS)
    t1 = plan_search(one_uav, spec).extra["flight_time_s"]
    t2 = plan_search(two_uavs, spec).extra["flight_time_s"]
    assert t2 < 0.7 * t1


def test_slow_turns_are_explained_or_refused():
    spec = parse_search(THESIS)
    plan = plan_search(make_problem((0.0, 0.0), f_max=1.5), spec)  # R = 747 m at 20 m/s
    assert any("turn radius 747 m at 20 m/s exceeds lane spacing 285 m" in n for n in plan.extra["notes"])
    with pytest.raises(SearchPlanError, match="below the minimum airspeed"):
        plan_search(make_problem((0.0, 0.0), f_max=0.2), spec)


def test_transit_goes_around_obstacles_and_plan_is_checked_safe():
    from dataclasses import replace

    from planning.problem import Obstacle

    prob = make_problem((0.0, 0.0))
    wall = Obstacle(polygon=((300.0, -200.0), (340.0, -200.0), (340.0, 700.0), (300.0, 700.0)))
    prob = replace(prob, obstacles=(wall,))
    spec = parse_search({"pattern": "spiral", "center": [900.0, 300.0], "radius": 200.0,
                         "camera_range": 80.0})
    plan = plan_search(prob, spec)
    assert plan.safe, plan.extra["safety"]
    from shapely.geometry import LineString

    flown = LineString([(s.x, s.y) for s in plan.uavs[0].samples])
    assert not flown.intersects(wall.shape)


class _Clock:
    """Injected clock: each solver call advances it by the solve time the fake claims."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


REAL = [(tour, "two_opt", tour.two_opt), (tour_search, "improve", tour_search.improve),
        (lawnmower, "rows", lawnmower.rows)]


def _in_list_order(mp: pytest.MonkeyPatch) -> None:
    """The tour without its 2-opt, local search and row sweeps: the lanes in list order."""
    mp.setattr(tour, "two_opt", lambda base, stops, back, **_: list(stops))
    mp.setattr(tour_search, "improve", lambda shares, ends, **_: [list(s) for s in shares])
    mp.setattr(lawnmower, "rows", lambda lanes, step: [list(lane) for lane in lanes])


def _as_found(mp: pytest.MonkeyPatch) -> None:
    for module, name, fn in REAL:
        mp.setattr(module, name, fn)


def _fake_solver(clock: _Clock, solve_s: float, slow: float = 1.0, status: str = "optimal",
                 polished: bool = True):
    """Stands in for planning.milp.solve: the heuristic's plan of the sub-problem, its samples' times
    scaled by `slow` (the MILP's own model); `polished=False`: its visiting order is the lanes' list
    order, without the tour's 2-opt."""
    from dataclasses import replace as rep

    calls = []

    def solve(problem, *, time_limit, progress, **_):
        calls.append((problem, time_limit))
        clock.now += min(solve_s, time_limit)
        with pytest.MonkeyPatch.context() as mp:
            (_as_found if polished else _in_list_order)(mp)
            inner = plan_search(problem, parse_search({**THESIS, "planner": "heuristic"}))
        if status != "optimal" or solve_s > time_limit:
            return rep(inner, status="no_solution" if status == "optimal" else status, uavs=(),
                       extra={"infeasible_reason": "waypoint visits: the horizon is too short"})
        # A MILP visits every waypoint; a fly-by tour passes some further off than its visits count.
        wps = [w.at for w in problem.waypoints]
        uavs = tuple(path_with_visits(u.name, [rep(s, t=s.t * slow) for s in u.samples], wps,
                                      range(len(wps)), math.inf) for u in inner.uavs)
        return rep(inner, status="optimal", uavs=uavs, extra={})

    solve.calls = calls
    return solve


def test_auto_keeps_the_faster_flight_and_caps_the_wait(one_uav, monkeypatch):
    # The tour without its 2-opt flies the lanes in list order; the "MILP" finds the polished order.
    _in_list_order(monkeypatch)
    clock = _Clock()
    fast = _fake_solver(clock, solve_s=2.0)
    plan = plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=fast, clock=clock)
    e = plan.extra
    assert e["planner_used"] == "milp"
    assert e["flight_time_s"] == pytest.approx(e["milp"]["flight_time_s"])
    assert e["flight_time_s"] < e["heuristic"]["flight_time_s"] - 5.0
    sub, limit = fast.calls[0]
    assert sub.planner.cost == "time" and sub.planner.horizon > 0 and len(sub.waypoints) == 8
    assert all(u.base == (0.0, 0.0) for u in sub.uavs)
    # The MILP was allowed no more time than the flight it could possibly save.
    assert limit <= e["heuristic"]["flight_time_s"]


def test_auto_judges_the_milp_by_the_tours_timing_model(one_uav):
    # Its own model flies the tour's very order 10 % faster: flown as the tour is, it is no faster.
    clock = _Clock()
    same = _fake_solver(clock, solve_s=2.0, slow=0.9)
    plan = plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=same, clock=clock)
    e = plan.extra
    assert e["planner_used"] == "heuristic"
    assert e["milp"]["model_flight_s"] == pytest.approx(0.9 * e["heuristic"]["flight_time_s"], abs=1.0)
    assert e["milp"]["flight_time_s"] == pytest.approx(e["heuristic"]["flight_time_s"], abs=0.5)
    assert any("heuristic tour kept" in n and "flown as the tour is" in n for n in e["notes"])

    clock = _Clock()
    worse = _fake_solver(clock, solve_s=2.0, slow=0.8, polished=False)  # a worse order, a kind model
    plan = plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=worse, clock=clock)
    assert plan.extra["planner_used"] == "heuristic"
    assert plan.extra["flight_time_s"] == pytest.approx(plan.extra["heuristic"]["flight_time_s"])
    assert plan.extra["milp"]["flight_time_s"] > plan.extra["heuristic"]["flight_time_s"] + 5.0


def test_auto_hands_the_milp_the_tour_and_a_stop_rule(one_uav):
    seen = []

    def solver(problem, **kw):
        seen.append(kw)
        return plan_search(problem, parse_search({**THESIS, "planner": "heuristic"}))

    plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=solver)
    plan_search(one_uav, parse_search({**THESIS, "planner": "milp"}), solver=solver)
    auto, milp = seen
    assert callable(auto["enough"]) and "enough" not in milp  # asked for, the MILP runs its course
    for kw in (auto, milp):
        (track,) = kw["tracks"]
        assert sorted(track.visits) == list(range(8))  # every waypoint, also those a fly-by passes off
        assert track.duration_s > 0 and track.arrival_s == pytest.approx(track.t[-1])


def test_milp_failure_is_explained(one_uav):
    clock = _Clock()
    failing = _fake_solver(clock, solve_s=1.0, slow=1.0, status="infeasible")
    with pytest.raises(SearchPlanError, match="horizon is too short"):
        plan_search(one_uav, parse_search({**THESIS, "planner": "milp"}), solver=failing, clock=clock)
    plan = plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=failing, clock=clock)
    assert plan.extra["planner_used"] == "heuristic"
    assert any("horizon is too short" in n for n in plan.extra["notes"])


def _parallel_track_with_bounds(corners: str):
    from pathlib import Path

    from planning.scenario_spec import parse_scenario

    text = Path("scenarios/search_parallel_track.toml").read_text(encoding="utf-8")
    text += f"\n[bounds]\ncorners = {corners}\n"
    scenario = parse_scenario(text, "bounded.toml")
    return plan_search(scenario.problem, scenario.search)


def test_a_search_track_leaving_the_area_bounds_is_not_called_safe():
    # The polygon spans x 0..1200, y 100..700 and turns outside it: bounds tight around the polygon
    # and the bases cannot hold the track, roomy ones can.
    tight = _parallel_track_with_bounds("[-5.0, -5.0, 1205.0, 705.0]")
    assert not tight.safe
    assert "leaves the area bounds by" in tight.extra["safety"]
    roomy = _parallel_track_with_bounds("[-2000.0, -2000.0, 3200.0, 2700.0]")
    assert roomy.safe and "area bounds" not in roomy.extra["safety"]


def test_a_third_uav_that_would_finish_later_stays_on_its_base():
    """Thesis case-3 area (8 waypoints), three bases along its west edge: splitting the lanes three
    ways put a 2-waypoint share on the middle UAV whose transit and staggered take-off made the
    search end later (73 s) than sharing it between the outer two (68 s)."""
    from dataclasses import replace
    from pathlib import Path

    from planning.problem import Uav
    from planning.scenario_spec import parse_scenario

    root = Path(__file__).resolve().parents[3]
    sc = parse_scenario((root / "scenarios/search_thesis_case3.toml").read_text(encoding="utf-8"), "case3")
    spec = replace(sc.search, planner="heuristic")
    flights, crews = {}, {}
    for k in (1, 2, 3):
        bases = [(850.0 * (i + 0.5) / k, 0.0) for i in range(k)]
        uavs = tuple(Uav(name=f"uav{i + 1}", start=(*b, 0.0, 0.0), base=b) for i, b in enumerate(bases))
        plan = plan_search(replace(sc.problem, uavs=uavs), spec)
        flights[k], crews[k] = plan.extra["flight_time_s"], plan.extra["heuristic"]["flight_by_crew_s"]
        if k > 1:
            note = next(n for n in plan.extra["notes"] if "sooner than the best one alone" in n)
            assert f"against {plan.extra['heuristic']['flight_by_crew_s']['1']:.0f} s" in note
    # With three: two of them share the lanes, sooner than all three do (68 s against 73 s).
    assert flights[3] == pytest.approx(crews[3]["2"]) and crews[3]["2"] < crews[3]["3"]
    assert flights[3] < flights[1] and flights[2] < flights[1]
    assert "stays on its base" in note


def test_a_milp_too_large_to_build_is_explained_not_raised_as_a_field_error(one_uav):
    from planning.site import ProblemError

    def too_large(problem, **_):
        raise ProblemError("planner.horizon", "a horizon of 3766 s at dt = 3 s is 1255 steps")

    with pytest.raises(SearchPlanError, match="cannot be built for this search.*planner = 'heuristic'"):
        plan_search(one_uav, parse_search({**THESIS, "planner": "milp"}), solver=too_large)
    plan = plan_search(one_uav, parse_search({**THESIS, "planner": "auto"}), solver=too_large)
    assert plan.extra["planner_used"] == "heuristic"
    assert any(n.startswith("MILP skipped: the lawnmower MILP cannot be built") for n in plan.extra["notes"])
