"""The tour's local search, its row sweeps, and the timing of waypoints flown straight through."""

import math
import random
from pathlib import Path

from shapely.geometry import box

from planning.scenario_spec import parse_scenario
from planning.search import lawnmower, tour_search
from planning.search.floor import makespan_floor
from planning.search.plan_search import plan_search
from planning.search.spec import parse_search
from planning.search.timing import Limits, rounded_polyline, timed
from tests.planning.search.conftest import make_problem

AGILE = Limits(v_max=20.0, v_min=5.0, accel=15.0 / 2.8)


def _makespan(shares, ends):
    return max(tour_search.route_length(a, s, b) for (a, b), s in zip(ends, shares, strict=True))


def test_a_stop_moves_to_the_uav_it_is_nearest():
    # UAV 1 was given a stop beside UAV 2's base, 1 km from its own.
    ends = [((0.0, 0.0), (0.0, 0.0)), ((1000.0, 0.0), (1000.0, 0.0))]
    shares = [[(0.0, 100.0), (1000.0, 120.0)], [(1000.0, 200.0)]]
    out = tour_search.improve(shares, ends)
    assert sorted(p for s in out for p in s) == sorted(p for s in shares for p in s)
    assert (1000.0, 120.0) in out[1]
    assert _makespan(out, ends) < 0.5 * _makespan(shares, ends)


def test_improve_keeps_every_stop_once_and_never_lengthens_the_longest_route():
    rng = random.Random(3)
    for _ in range(20):
        ends = [((rng.uniform(0, 500), 0.0),) * 2 for _ in range(rng.randint(1, 3))]
        stops = [(rng.uniform(0, 800), rng.uniform(0, 800)) for _ in range(rng.randint(3, 25))]
        shares = [stops[k::len(ends)] for k in range(len(ends))]
        out = tour_search.improve(shares, ends)
        assert sorted(p for s in out for p in s) == sorted(stops)
        assert _makespan(out, ends) <= _makespan(shares, ends) + 1e-9


def test_the_move_budget_bounds_the_work():
    ends = [((0.0, 0.0), (0.0, 0.0))]
    stops = [(math.cos(k) * 500, math.sin(3 * k) * 500) for k in range(60)]
    assert tour_search.improve([stops], ends, budget=0) == [stops]
    assert tour_search.improve([stops], ends, budget=100) != tour_search.improve([stops], ends)


def test_rows_sweep_the_thesis_grid_across_its_columns():
    grid = lawnmower.lanes(box(0.0, 50.0, 850.0, 550.0), 178.0, 0.8)
    rows = lawnmower.rows(grid, lawnmower.spacing(178.0, 0.8))
    assert sorted(p for r in rows for p in r) == sorted(p for c in grid for p in c)
    assert len(rows) == 2 and all(len({p[1] for p in r}) == 1 for r in rows)
    assert all(len({p[0] for p in r}) == len(r) for r in rows)  # one waypoint per column and row
    assert [p[0] for p in rows[0]] == sorted(p[0] for p in rows[0])  # out one way...
    assert [p[0] for p in rows[1]] == sorted((p[0] for p in rows[1]), reverse=True)  # ...back the other


def test_a_waypoint_flown_straight_through_costs_no_speed():
    trk = rounded_polyline([(0.0, 0.0), (0.0, 300.0), (0.0, 600.0), (0.0, 900.0)], AGILE)
    samples = timed(trk, AGILE, 1.0)
    speeds = [math.hypot(s.vx, s.vy) for s in samples]
    cruise = [v for s, v in zip(samples, speeds, strict=True) if 100.0 < s.y < 800.0]
    assert min(cruise) > 19.9


def test_the_polygon_field_tour_finds_the_row_sweep():
    # Its columns split between two UAVs flew 133 s; the best of three 60-s MILP runs found the row
    # sweep whose lower and upper halves are flown as loops, 114.8 s as the tour flies it.
    path = Path("scenarios/search_polygon_lawnmower.toml")
    sc = parse_scenario(path.read_text(encoding="utf-8"), str(path))
    plan = plan_search(sc.problem, sc.search)
    assert plan.extra["planner_used"] == "heuristic" and plan.safe
    assert plan.extra["flight_time_s"] < 116.0
    assert plan.extra["coverage"]["fraction"] >= sc.search.coverage_goal
    # 17 waypoints are too many to try every crew, but each UAV alone is tried for the sharing note.
    shared = [n for n in plan.extra["notes"] if "sooner than the best one alone" in n]
    assert len(shared) == 1 and "allow at most" in shared[0]


def test_the_floor_holds_under_every_tour_and_proves_what_the_bases_allow():
    spec = parse_search({"area": [0.0, 50.0, 850.0, 550.0], "camera_range": 178.0, "planner": "heuristic"})
    rng = random.Random(5)
    for _ in range(6):
        bases = [(rng.uniform(-100, 900), rng.uniform(-100, 0)) for _ in range(rng.randint(1, 3))]
        plan = plan_search(make_problem(*bases), spec)
        wps = [tuple(p) for p in plan.extra["search_waypoints"]]
        ends = [(b, b) for b in bases]
        assert makespan_floor(ends, wps, 20.0) <= plan.extra["flight_time_s"]
    # Two bases along the area's west edge: two of the top row's three waypoints share a UAV, so no
    # plan ends before 61 s, more than the 58 s that 45 % sooner than one UAV's 106 s would need.
    grid = [p for lane in lawnmower.lanes(box(0.0, 50.0, 850.0, 550.0), 178.0, 0.8) for p in lane]
    two = [((212.5, 0.0),) * 2, ((637.5, 0.0),) * 2]
    assert makespan_floor(two, grid, 20.0) > 0.55 * 105.7
    assert makespan_floor(two[:1], grid, 20.0) > makespan_floor(two, grid, 20.0)
