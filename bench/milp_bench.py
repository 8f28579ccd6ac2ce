"""MILP benchmark: thesis chapter-4 cases and seeded random fields, our formulation against the plain one.

For every case: time to the first feasible plan (from the call, build and warm start included), time
to a proven gap <= 1 %, objective, bound, gap, binaries, safety; then the plain thesis formulation
(no pruning, global big-M 1000, one binary per min-speed direction, no warm start, no cuts) on the
same scenario and time limit, and the ratio. Then each lever switched off in turn on three cases, and
the time-limit check: wall time of solve() at short limits (re-planning in flight relies on it).

Usage: python bench/milp_bench.py [--time-limit S] [--lever-time S] [--cases a,b] [--no-levers]
Whole run with defaults: about 11-12 minutes on 2 cores. `nodes` (branch-and-bound nodes) is the
work HiGHS did, which the machine's load does not change. On a machine shared with other work the
absolute times are inflated; the ratios between rows of one run are the fair figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from planning.milp import Formulation, SolveProgress, solve
from planning.scenario_spec import parse_scenario

SCEN = Path(__file__).resolve().parent.parent / "scenarios"
CASES = [  # name, file, thesis solve time (Gurobi, s)
    ("fig4.1", "thesis_fig4_1.toml", 110.0),
    ("fig4.3", "thesis_fig4_3.toml", 830.0),
    ("fig4.5", "thesis_fig4_5.toml", 72.0),
    ("fig4.6-time", "thesis_fig4_6_time.toml", 630.0),
    ("fig4.9", "thesis_fig4_9.toml", 680.0),
    ("field-s1", "random_field_s1.toml", None),
    ("field-s2", "random_field_s2.toml", None),
    ("field-s3", "random_field_s3.toml", None),
]
LEVER_CASES = ("fig4.1", "fig4.6-time", "fig4.9", "field-s1")
OURS = Formulation()  # the defaults, which `gcs plan` and live re-plans use
SHORT_LIMITS = (0.3, 1.0)


@dataclasses.dataclass
class Result:
    status: str
    first_s: float | None
    opt_s: float | None
    objective: float | None
    bound: float | None
    gap: float | None
    binaries: int
    safe: bool
    nodes: int


def measure(path: Path, formulation: Formulation, time_limit: float) -> Result:
    problem = parse_scenario(path.read_text(encoding="utf-8"), str(path)).problem
    first: list[float] = []
    reached: list[float] = []

    def on(p: SolveProgress) -> None:
        if p.incumbent is not None and not first:
            first.append(p.elapsed_s)
        if p.gap is not None and p.gap <= 0.01 and not reached:
            reached.append(p.elapsed_s)

    t0 = time.monotonic()
    plan = solve(problem, time_limit=time_limit, formulation=formulation, progress=on)
    wall = time.monotonic() - t0
    first_s = plan.extra.get("first_feasible_s")
    if first_s is None and first:
        first_s = first[0]
    opt_s = wall if plan.status == "optimal" else (reached[0] if reached else None)
    return Result(plan.status, first_s, opt_s, plan.objective, plan.bound, plan.mip_gap,
                  int(plan.extra.get("binaries", 0)), plan.safe, int(plan.extra.get("nodes", 0)))


def _f(v: float | None, fmt: str = "{:.1f}") -> str:
    return "-" if v is None else fmt.format(v)


def _ratio(ours: Result, plain: Result, limit: float) -> str:
    if ours.opt_s is not None and plain.opt_s is not None:
        return f"{plain.opt_s / ours.opt_s:.1f}x opt"
    if ours.opt_s is not None:
        return f">{limit / ours.opt_s:.1f}x opt"
    if ours.first_s is not None and plain.first_s is not None:
        return f"{plain.first_s / max(ours.first_s, 1e-3):.1f}x feas"
    if ours.first_s is not None:
        return f">{limit / max(ours.first_s, 1e-3):.0f}x feas"
    return "-"


def row(name: str, label: str, r: Result) -> str:
    gap = "-" if r.gap is None else f"{100 * r.gap:.1f}%"
    return (f"{name:<12} {label:<14} {r.status:<11} {_f(r.first_s, '{:.2f}'):>7} {_f(r.opt_s):>7} "
            f"{_f(r.objective, '{:.3f}'):>9} {_f(r.bound, '{:.3f}'):>9} {gap:>7} {r.binaries:>5} "
            f"{'yes' if r.safe else 'no':>4} {r.nodes:>6}")


HEADER = (f"{'case':<12} {'formulation':<14} {'status':<11} {'first_s':>7} {'opt_s':>7} {'objective':>9} "
          f"{'bound':>9} {'gap':>7} {'bins':>5} {'safe':>4} {'nodes':>6}")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=25.0)
    ap.add_argument("--lever-time", type=float, default=12.0)
    ap.add_argument("--cases", default="")
    ap.add_argument("--no-levers", action="store_true")
    args = ap.parse_args(argv)
    chosen = [c for c in CASES if not args.cases or c[0] in args.cases.split(",")]
    print(f"time limit per solve: {args.time_limit:.0f} s (first_s: first feasible incl. build and warm "
          "start; opt_s: gap <= 1 %)")
    print(HEADER)
    summary = []
    for name, fname, thesis_s in chosen:
        ours = measure(SCEN / fname, OURS, args.time_limit)
        print(row(name, "ours", ours), flush=True)
        plain = measure(SCEN / fname, Formulation.thesis(), args.time_limit)
        print(row(name, "plain-thesis", plain), flush=True)
        summary.append((name, thesis_s, ours, plain, _ratio(ours, plain, args.time_limit)))
    print()
    print(f"{'case':<12} {'thesis(Gurobi)':>14} {'ours first':>10} {'ours opt':>9} {'plain first':>11} "
          f"{'plain opt':>9}  ratio plain/ours")
    for name, thesis_s, ours, plain, ratio in summary:
        print(f"{name:<12} {_f(thesis_s, '{:.0f} s'):>14} {_f(ours.first_s, '{:.2f} s'):>10} "
              f"{_f(ours.opt_s, '{:.1f} s'):>9} {_f(plain.first_s, '{:.2f} s'):>11} "
              f"{_f(plain.opt_s, '{:.1f} s'):>9}  {ratio}")
    print()
    print("time-limit check: wall time of solve() (build included) at short limits")
    print(f"{'case':<12} {'limit_s':>7} {'wall_s':>7} {'build_s':>7} {'status':<11} {'objective':>9} "
          f"{'safe':>4}")
    for name, fname, _ in chosen:
        problem = parse_scenario((SCEN / fname).read_text(encoding="utf-8"), fname).problem
        for limit in SHORT_LIMITS:
            t0 = time.monotonic()
            plan = solve(problem, time_limit=limit, formulation=OURS)
            wall = time.monotonic() - t0
            print(f"{name:<12} {limit:>7.2f} {wall:>7.2f} {plan.extra.get('build_time_s', 0.0):>7.2f} "
                  f"{plan.status:<11} {_f(plan.objective, '{:.3f}'):>9} {'yes' if plan.safe else 'no':>4}",
                  flush=True)
    if args.no_levers:
        return 0
    levers = {
        "all levers": OURS,
        "+improve": dataclasses.replace(OURS, improve=True),
        "-prune": dataclasses.replace(OURS, prune=False),
        "-tight_big_m": dataclasses.replace(OURS, tight_big_m=False),
        "-log_minspeed": dataclasses.replace(OURS, min_speed_encoding="direction"),
        "-warm_start": dataclasses.replace(OURS, warm_start=False, improve=False),
        "-cuts": dataclasses.replace(OURS, cuts=False),
        "-tour_bound": dataclasses.replace(OURS, tour_bound=False),
        "-fuel_cap": dataclasses.replace(OURS, fuel_cap=False),
        "+heuristics": dataclasses.replace(OURS, solver_heuristics=True),
        "-horizon_search": dataclasses.replace(OURS, horizon_search=False),
    }
    print()
    print(f"levers, one switched off at a time ({args.lever_time:.0f} s each)")
    print(HEADER)
    for name, fname, _ in CASES:
        if name not in LEVER_CASES or (args.cases and name not in args.cases.split(",")):
            continue
        for label, f in levers.items():
            print(row(name, label, measure(SCEN / fname, f, args.lever_time)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
