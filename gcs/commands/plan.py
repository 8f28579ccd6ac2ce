"""`gcs plan SCENARIO.toml --out plan.json [--plot plan.png] [--time-limit S]`.

Loads the scenario, runs the planner with a live progress line on stderr, writes plan.json, and
exits non-zero with a sentence when the plan is infeasible, missing or unsafe.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from gcs.commands.argtypes import SECONDS
from gcs.commands.status_line import StatusLine
from gcs.errors import GcsError
from gcs.read_and_plan import plan_scenario, read_scenario
from planning.launch import launch_lines
from planning.milp import SolveProgress
from planning.plan import Plan
from planning.problem import Problem


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("plan", help="plan an optimal obstacle-free mission from a scenario file")
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="where to write plan.json")
    p.add_argument("--plot", type=Path, help="also draw the plan as a PNG")
    p.add_argument("--time-limit", type=SECONDS,
                   help="solver time limit in seconds (default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    scenario = read_scenario(args.scenario)
    outputs = [args.out] + ([args.plot] if args.plot else [])
    for path in outputs:  # before minutes of planning, not after
        writable(path)
    line = None if args.quiet else _Line()
    try:
        plan = plan_scenario(scenario, time_limit=args.time_limit, progress=line)
    finally:
        if line is not None:
            line.done()
    # Both files or neither: each is written beside its target, then both are moved into place.
    staged = [_staging(path) for path in outputs]
    try:
        _write(staged[0], plan.to_json() + "\n", args.out)
        if args.plot:
            try:
                _plot(plan, scenario.problem, staged[1])
            except OSError as exc:
                why = exc.strerror or exc
                raise GcsError(f"cannot write {args.plot}: {why}; nothing was written.") from exc
        for tmp, path in zip(staged, outputs, strict=True):
            tmp.replace(path)
    finally:
        for tmp in staged:
            tmp.unlink(missing_ok=True)
    return verdict(plan)


def writable(path: Path) -> None:
    """GcsError unless a file can be created at `path` (its folder exists and takes new files)."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise GcsError(f"cannot write {path}: the folder {folder} does not exist.")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise GcsError(f"cannot write {path}: the folder {folder} does not take new files.")


def _staging(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")


def _write(tmp: Path, text: str, shown: Path) -> None:
    try:
        tmp.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"cannot write {shown}: {exc.strerror}; nothing was written.") from exc


def verdict(plan: Plan) -> int:
    """Exit status and a sentence for the operator on anything short of a safe plan."""
    if plan.status == "infeasible":
        raise GcsError(f"no plan exists: {plan.extra.get('infeasible_reason', 'the problem is infeasible')}.")
    if plan.extra.get("stopped"):
        raise GcsError(f"no plan: {plan.extra['stopped']}; allow more with --time-limit, or make the "
                       "model smaller (a larger planner.dt, a shorter horizon, fewer obstacles or UAVs).")
    if not plan.status.usable:
        raise GcsError(f"no plan found within the time limit ({plan.status}); allow more with --time-limit.")
    if not plan.safe:
        raise GcsError(f"the plan is unsafe and must not be flown: {plan.extra.get('safety', 'unchecked')}.")
    gap = "" if plan.mip_gap is None else f", gap {100 * plan.mip_gap:.1f} %"
    print(f"{plan.status} plan, objective {plan.objective:.3f}{gap}, {plan.solve_time_s:.1f} s, safe",
          file=sys.stderr)
    for line in launch_lines(plan):
        print(line, file=sys.stderr)
    return 0


def _plot(plan: Plan, problem: Problem, path: Path) -> None:
    from planning.plot import render_plan

    layers = {}
    if "search_area" in plan.extra:  # search plans: the area, camera circles and pattern points
        layers = {"search_area": plan.extra["search_area"], "camera_range": plan.extra["camera_range"],
                  "waypoints": plan.extra["search_waypoints"]}
    render_plan(plan, path, problem=problem, **layers)


class _Line:
    """The solve's progress on stderr: time, incumbent, bound, gap (see StatusLine)."""

    def __init__(self) -> None:
        self.line = StatusLine(every_s=2.0)

    def __call__(self, p: SolveProgress) -> None:
        inc = "-" if p.incumbent is None else f"{p.incumbent:.3f}"
        bound = "-" if p.bound is None else f"{p.bound:.3f}"
        gap = "-" if p.gap is None or p.incumbent is None else f"{100 * p.gap:.1f} %"
        self.line.show(f"{p.elapsed_s:7.1f} s  incumbent {inc:>10}  bound {bound:>10}  gap {gap:>8}")

    def done(self) -> None:
        self.line.end()
