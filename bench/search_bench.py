"""Search-mission benchmark: the thesis's chapter-6 cases, MILP against the heuristic tour.

    .venv/bin/python bench/search_bench.py [--time-limit 60] [--no-milp]

For each case: plan time, flight time (last UAV home), their total, coverage and overlap from the
certificate, against the thesis's Gurobi solve times. Then the ch. 7 spiral and the IAMSAR patterns
(no MILP involved), and the 1.5 N vehicle of ch. 3 to show the turn-radius sentence. Goals from the
issue: every case planned in under 5 s with coverage >= 99.5 %, and two UAVs finishing at least 40 %
sooner than one.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planning.problem import Problem  # noqa: E402
from planning.scenario_spec import parse_scenario  # noqa: E402
from planning.search.plan_search import SearchPlanError, plan_search  # noqa: E402
from planning.search.spec import SearchSpec  # noqa: E402

# case file, label, thesis solve time (s), thesis flight time (s; arrival step x 3 s) or None
THESIS = [
    ("search_thesis_case1.toml", "6.10.1 1 UAV r200 free", 74.0, 135.0),
    ("search_thesis_case2.toml", "6.10.2 1 UAV r200 fixed", 24.0, 156.0),
    ("search_thesis_case3.toml", "6.10.3 1 UAV r178 free", 185.0, 174.0),
    ("search_thesis_case4.toml", "6.10.4 2 UAV r178 free", 7.0, None),
    ("search_thesis_case5.toml", "6.10.5 2 UAV r178 fixed", 6.0, None),
]
PATTERNS = ["search_spiral.toml", "search_expanding_square.toml", "search_sector.toml",
            "search_parallel_track.toml", "search_creeping_line.toml"]


WARM_START_FAILURES: list[str] = []


def _search_scenario(path: Path) -> tuple[Problem, SearchSpec]:
    scenario = parse_scenario(path.read_text(encoding="utf-8"), str(path))
    if scenario.search is None:
        raise SystemExit(f"{path}: no [search] table, not a search scenario")
    return scenario.problem, scenario.search


def _solver():
    """planning.milp.solve; if its route warm start raises, solve once more without it (and say so)."""
    from planning.milp import solve

    def run(problem, **kw):
        try:
            return solve(problem, **kw)
        except (KeyError, IndexError) as exc:
            WARM_START_FAILURES.append(f"{len(problem.waypoints)} waypoints: {type(exc).__name__} {exc}")
            return solve(problem, warm_start=False, **kw)

    return run


def _run(path: Path, planner: str, time_limit: float) -> dict:
    problem, spec = _search_scenario(path)
    spec = replace(spec, planner=planner)
    t0 = time.perf_counter()
    try:
        plan = plan_search(problem, spec, solver=_solver() if planner != "heuristic" else None,
                           time_limit=time_limit)
    except SearchPlanError as exc:
        return {"error": str(exc), "wall": time.perf_counter() - t0}
    e = plan.extra
    return {
        "plan": e["plan_time_s"], "flight": e["flight_time_s"], "total": e["total_time_s"],
        "cov": e["coverage"]["fraction"], "ovl": e["coverage"]["overlap_fraction"],
        "used": e["planner_used"], "status": plan.status, "notes": e.get("notes", []),
        "milp": e.get("milp"), "wall": time.perf_counter() - t0,
    }


def _row(label: str, how: str, r: dict, ref: str = "") -> str:
    if "error" in r:
        return f"| {label} | {how} | no plan: {r['error']} | | | | | {ref} |"
    return (f"| {label} | {how} ({r['used']}, {r['status']}) | {r['plan']:.2f} | {r['flight']:.0f} | "
            f"{r['total']:.0f} | {100 * r['cov']:.2f} | {100 * r['ovl']:.1f} | {ref} |")


def _printed_spiral(path: Path) -> str:
    from planning.plan import UavPath
    from planning.search import spiral
    from planning.search.coverage import certify
    from planning.search.flight import timed
    from planning.search.plan_search import limits_of

    problem, spec = _search_scenario(path)
    r, big_r = spec.camera_range, spec.radius
    ours = spiral.design(spec.center, big_r, r, problem.uavs[0].start[:2])
    b = r / 3.141592653589793
    printed = replace(ours, rho=big_r, a=r, b=b, theta_max=(big_r - 2 * r) / b)
    lim = limits_of(problem)
    out = []
    for label, sp in (("as printed (7.3, 7.20)", printed), ("corrected (rim and centre)", ours)):
        samples = timed(sp.track(lim), lim, 1.0, v_start=lim.v_max, v_end=lim.v_max)
        c = certify([UavPath(name="u", samples=tuple(samples))], spec.area, r)
        closed = sp.remaining_length(0.0) - sp.remaining_length(sp.theta_max)  # 7.34 at both ends
        out.append(f"spiral {label}: length {closed:.0f} m (sampled {sp.track(lim).length:.0f} m), "
                   f"coverage {100 * c.fraction:.2f} %")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=60.0, help="MILP time limit per case, s")
    ap.add_argument("--no-milp", action="store_true")
    args = ap.parse_args()
    sc = ROOT / "scenarios"
    print("| case | planner | plan s | flight s | total s | coverage % | overlap % "
          "| thesis (solve s / flight s) |")
    print("|---|---|---|---|---|---|---|---|")
    results = {}
    for name, label, t_solve, t_flight in THESIS:
        ref = f"{t_solve:g} / {t_flight:g} = {t_solve + t_flight:g}" if t_flight else f"{t_solve:g} / -"
        h = _run(sc / name, "heuristic", args.time_limit)
        results[name] = h
        print(_row(label, "heuristic", h, ref), flush=True)
        if not args.no_milp:
            m = _run(sc / name, "milp", args.time_limit)
            print(_row(label, f"MILP <= {args.time_limit:g} s", m, ref), flush=True)
            results[name + ":milp"] = m
    for name in PATTERNS:
        r = _run(sc / name, "heuristic", args.time_limit)
        print(_row(name.removeprefix("search_").removesuffix(".toml"), "pattern", r), flush=True)

    # The spiral exactly as printed (rho = R, r from R - a down to a, 7.3 and 7.20) against ours.
    print("\n" + _printed_spiral(sc / "search_spiral.toml"))

    # The ch. 3 vehicle (1.5 N): the turn radius sentence.
    problem, spec = _search_scenario(sc / "search_thesis_case1.toml")
    weak = replace(problem, vehicle=replace(problem.vehicle, f_max=1.5))
    plan = plan_search(weak, replace(spec, planner="heuristic"))
    print(f"\nf_max = 1.5 N, case 1: {'; '.join(plan.extra['notes'])}; "
          f"flight {plan.extra['flight_time_s']:.0f} s")

    ok_time = all(r.get("plan", 99) < 5.0 and r.get("cov", 0) >= 0.995 for k, r in results.items()
                  if ":" not in k)
    one = results["search_thesis_case3.toml"].get("flight")
    two = results["search_thesis_case4.toml"].get("flight")
    print(f"goal: heuristic plans < 5 s with coverage >= 99.5 %: {'met' if ok_time else 'NOT met'}")
    if one and two:
        print(f"goal: two UAVs {100 * (1 - two / one):.0f} % sooner than one (r_cam 178, >= 40 %): "
              f"{'met' if two <= 0.6 * one else 'NOT met'}")
    for w in WARM_START_FAILURES:
        print(f"MILP warm start raised ({w}); that case was solved without a warm start")
    for k, r in results.items():
        if r.get("notes"):
            print(f"{k}: {' | '.join(r['notes'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
