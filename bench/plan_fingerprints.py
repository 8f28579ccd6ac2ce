"""A fingerprint of every scenario's plan, to show a refactor changed no trajectory.

    .venv/bin/python bench/plan_fingerprints.py [--out FILE] [--check FILE] [SCENARIO ...]

Plans each scenario (default: every `scenarios/*.toml`) as `gcs plan` does and prints one line per
scenario: its status, objective, sample count and a SHA-256 of the samples (t, x, y, vx, vy, fx, fy
of every UAV, rounded to a micrometre). `--out` writes those lines; `--check` compares them with a
file written before and exits 1 on any difference. A plan cut short by a wall-clock limit can
differ between two runs of the same code: run the baseline twice to see which scenarios are
deterministic on this machine (the report marks a differing one, it does not judge why).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.read_and_plan import plan_scenario, read_scenario  # noqa: E402
from planning.plan import Plan  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def fingerprint(plan: Plan) -> str:
    h = hashlib.sha256()
    for path in plan.uavs:
        h.update(path.name.encode())
        for s in path.samples:
            h.update(",".join(f"{v:.6f}" for v in (s.t, s.x, s.y, s.vx, s.vy, s.fx, s.fy)).encode())
    return h.hexdigest()[:16]


def line(path: Path) -> str:
    with contextlib.redirect_stderr(io.StringIO()):  # the search summary: not part of the plan
        plan = plan_scenario(read_scenario(path))
    samples = sum(len(p.samples) for p in plan.uavs)
    objective = "-" if plan.objective is None else f"{plan.objective:.6g}"
    return f"{path.name} {plan.status.value} {objective} {samples} {fingerprint(plan)}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenarios", nargs="*", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--check", type=Path)
    args = ap.parse_args(argv)
    paths = args.scenarios or sorted((ROOT / "scenarios").glob("*.toml"))
    lines = []
    for p in paths:
        t0 = time.monotonic()
        lines.append(line(p))
        print(f"{lines[-1]}  ({time.monotonic() - t0:.1f} s)", flush=True)
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")
    if args.check:
        before = {ln.split()[0]: ln for ln in args.check.read_text().splitlines() if ln.strip()}
        changed = [ln for ln in lines if before.get(ln.split()[0]) != ln]
        for ln in changed:
            print(f"differs: {ln}\n    was: {before.get(ln.split()[0], '(not in the file)')}")
        print(f"{len(lines) - len(changed)} of {len(lines)} plans identical to {args.check}")
        return 1 if changed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
