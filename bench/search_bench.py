"""Search-mission benchmark: the anytime lawnmower planner on the thesis's chapter-6 cases.

    .venv/bin/python bench/search_bench.py [--time-limit 60] [--long-limit 60] [--no-milp]

Per case (the thesis's 6.10.1-6.10.5 and a two-UAV polygon field):
  * the first answer: the heuristic tour, its plan time and flight time;
  * `auto` (the planner a user gets): planner used, plan time, flight time, why the MILP stopped,
    and when its best plan in hand first came within 1 % of the long-run best;
  * the long-run best: the better of the tour and the MILP given --long-limit seconds, and auto's
    flight time against it.
Then the speed-up of 1, 2 and 3 UAVs over one area (bases spread along its west edge), the
ch. 7 spiral and the IAMSAR patterns (no MILP involved), and the 1.5 N vehicle of ch. 3 to show the
turn-radius sentence. Goals from the issue: the best plan in under 5 s and never worse than the
tour; two UAVs at least 45 % sooner than one, three at least 60 %.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planning.problem import Problem, Uav  # noqa: E402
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


def _run(path: Path | tuple[Problem, SearchSpec], planner: str, time_limit: float) -> dict:
    problem, spec = _search_scenario(path) if isinstance(path, Path) else path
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
        "milp": e.get("milp"), "heuristic": e.get("heuristic"), "wall": time.perf_counter() - t0,
        # What its visiting order flies by the tour's timing model, the one every plan is judged on.
        "flown": (e.get("milp") or {}).get("flight_time_s", e["flight_time_s"]),
    }


def _within(r: dict, best: float, share: float = 0.01) -> float | None:
    """Seconds until the plan in hand (the tour, then the MILP's order once flown) first flew within
    `share` of `best`; None if it never did. The MILP's incumbents on the way are in its own model's
    seconds, not the flights', so they do not count."""
    h = r["heuristic"]
    if h["flight_time_s"] <= (1 + share) * best:
        return h["plan_time_s"]
    if r["used"] == "milp" and r["flight"] <= (1 + share) * best:
        return r["plan"]
    return None


def _anytime_rows(sc: Path, cases: list[tuple[str, str]], args: argparse.Namespace) -> list[dict]:
    print("| case | first answer: s / flight s | auto: planner, s, flight s | within 1 % at s "
          "| long-run best flight s (from) | auto / best | coverage % | stopped because |")
    print("|---|---|---|---|---|---|---|---|")
    out = []
    for name, label in cases:
        h = _run(sc / name, "heuristic", args.time_limit)
        a = _run(sc / name, "auto", args.time_limit) if not args.no_milp else h
        long = _run(sc / name, "milp", args.long_limit) if not args.no_milp else {"error": "skipped"}
        best, source = h["flight"], "tour"
        if "error" not in long and long["flown"] < best - 0.5 and long["milp"]["coverage"] >= 0.995:
            best, source = long["flown"], f"MILP {args.long_limit:g} s"
        within = _within(a, best) if "error" not in a else None
        stopped = ((a.get("milp") or {}).get("stopped") or "-") if "error" not in a else a["error"]
        print(f"| {label} | {h['plan']:.2f} / {h['flight']:.1f} | {a.get('used')}, {a.get('plan', 0):.2f}, "
              f"{a.get('flight', float('nan')):.1f} | {'-' if within is None else f'{within:.2f}'} | "
              f"{best:.1f} ({source}) | {a.get('flight', float('nan')) / best:.3f} | "
              f"{100 * a.get('cov', 0):.2f} | {stopped} |", flush=True)
        out.append({"name": name, "heuristic": h, "auto": a, "best": best, "within": within})
    return out


def _with_bases(problem: Problem, spec: SearchSpec, k: int) -> Problem:
    """`problem` with k UAVs, their bases spread evenly 50 m off the area, along its west edge."""
    x0, y0, x1, _ = spec.area.bounds
    uavs = []
    for i in range(k):
        at = (x0 + (i + 0.5) * (x1 - x0) / k, y0 - 50.0)
        uavs.append(Uav(name=f"uav{i + 1}", start=(at[0], at[1], 0.0, 0.0), base=at))
    return replace(problem, uavs=tuple(uavs))


def _speedups(sc: Path, names: list[str], args: argparse.Namespace) -> None:
    print("\n| area | UAVs | planner | plan s | flight s | sooner than one UAV | goal |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        problem, spec = _search_scenario(sc / name)
        one = None
        for k in (1, 2, 3):
            r = _run((_with_bases(problem, spec, k), spec), "auto" if not args.no_milp else "heuristic",
                     args.time_limit)
            if "error" in r:
                print(f"| {name} | {k} | no plan: {r['error']} | | | | |")
                continue
            one = r["flight"] if k == 1 else one
            sooner = 1 - r["flight"] / one if one else float("nan")
            goal = {1: "", 2: ">= 45 %", 3: ">= 60 %"}[k]
            met = "" if k == 1 else (" met" if sooner >= {2: 0.45, 3: 0.60}[k] else " NOT met")
            area = name.removeprefix("search_").removesuffix(".toml")
            print(f"| {area} | {k} | {r['used']} | {r['plan']:.2f} | {r['flight']:.1f} "
                  f"| {100 * sooner:.0f} % | {goal}{met} |", flush=True)


def _row(label: str, how: str, r: dict, ref: str = "") -> str:
    if "error" in r:
        return f"| {label} | {how} | no plan: {r['error']} | | | | | {ref} |"
    return (f"| {label} | {how} ({r['used']}, {r['status']}) | {r['plan']:.2f} | {r['flight']:.0f} | "
            f"{r['total']:.0f} | {100 * r['cov']:.2f} | {100 * r['ovl']:.1f} | {ref} |")


def _printed_spiral(path: Path) -> str:
    from planning.plan import UavPath
    from planning.search import spiral
    from planning.search.coverage import certify
    from planning.search.plan_search import limits_of
    from planning.search.timing import timed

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
    ap.add_argument("--long-limit", type=float, default=60.0,
                    help="the long MILP run that sets the best known, s")
    ap.add_argument("--no-milp", action="store_true")
    args = ap.parse_args()
    sc = ROOT / "scenarios"
    cases = [(name, label) for name, label, _, _ in THESIS] + [("search_polygon_lawnmower.toml",
                                                               "polygon 2 UAV free")]
    rows = _anytime_rows(sc, cases, args)
    print("\nthesis (Gurobi, solve s / flight s): " + "; ".join(
        f"{label.split()[0]} {t_solve:g} / {t_flight or '-'}" for _, label, t_solve, t_flight in THESIS))
    _speedups(sc, ["search_thesis_case3.toml", "search_polygon_lawnmower.toml"], args)
    print("\n| pattern | planner | plan s | flight s | total s | coverage % | overlap % | |")
    print("|---|---|---|---|---|---|---|---|")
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

    fast = [r for r in rows if r["within"] is not None and r["within"] < 5.0]
    never_worse = all(r["auto"].get("flight", 1e9) <= r["heuristic"]["flight"] + 1e-6 for r in rows)
    print(f"goal: best plan (within 1 %) in under 5 s: {len(fast)}/{len(rows)} cases; "
          f"never worse than the tour: {'met' if never_worse else 'NOT met'}")
    results = {r["name"]: r["auto"] for r in rows}
    for w in WARM_START_FAILURES:
        print(f"MILP warm start raised ({w}); that case was solved without a warm start")
    for k, r in results.items():
        if r.get("notes"):
            print(f"{k}: {' | '.join(r['notes'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
