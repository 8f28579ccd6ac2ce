"""Radar re-planning measured: latency, planning time, and what not knowing the obstacles costs.

For each seeded random obstacle field (none known in advance) the simulated autopilot flies it
twice over real loopback TCP: once with the ground station re-planning on radar contacts
(`gcs fly --replan`), once with the a-priori optimal plan (every obstacle known, as thesis fig. 4.9).
Measured per field:
  - re-plan latency: contact received -> new mission verified on the vehicle (wall seconds), for
    the sighting that led to the verified mission, and from the first sighting of that contact in
    the way (so a failed try, the fallback rungs and a retry on a later sighting are counted in);
  - planning time per re-plan (solver wall seconds inside that latency);
  - which rung of the fallback ladder (gcs/flight/ladder.py) produced each verified mission, and holds;
  - flown path length and fuel of the simulator's true track up to the goal, for both flights.
Fuel of a track is the thesis's objective sum(|fx| + |fy|) with f = m * dv / dt, from the track
resampled every dt; both flights are measured the same way (the take-off leg included), so the
ratio is the sub-optimality of radar planning (thesis 4.3.1) as flown.

Usage: python bench/replan_bench.py [--quick] [--fields N] [--speedup K] [--seed S]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gcs.demo import clearance, goal_time
from gcs.flight import EventLog
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, load, plan_problem
from sitl import Sitl, SitlConfig

GOAL = (0.0, 400.0)
TEMPLATE = """# replan_bench field, seed {seed}
[home]
lat = 63.4186
lon = 10.4020
alt = 50.0
[vehicle]
mass = 2.8
v_max = 20.0
v_min = 12.0
f_max = 16.8
altitude = 40.0
[planner]
dt = 3.0
cost = "fuel"
waypoint_tolerance = 5.0
time_limit = 20.0
[[uav]]
name = "uav1"
start = [0.0, 0.0, 0.0, 0.0]
goal = [{gx}, {gy}]
{obstacles}
[radar]
range = 130.0
rate_hz = 2.0
"""


def field(seed: int) -> str:
    """2-4 squares between start and goal, none within reach of either end."""
    rng = random.Random(seed)
    squares: list[tuple[float, float, float]] = []
    n = rng.randint(2, 4)
    while len(squares) < n:
        x, y, h = rng.uniform(-100, 100), rng.uniform(110, 300), rng.uniform(25, 45)
        if any(math.dist((x, y), p) < h + 60 for p in ((0.0, 0.0), GOAL)):
            continue
        if any(math.dist((x, y), (a, b)) < h + g + 25 for a, b, g in squares):
            continue  # leave a gap a fixed-wing can use
        squares.append((x, y, h))
    obstacles = "".join(f"[[obstacle]]\nat = [{x:.1f}, {y:.1f}]\nhalf_size = {h:.1f}\nknown = false\n"
                        for x, y, h in squares)
    return TEMPLATE.format(seed=seed, gx=GOAL[0], gy=GOAL[1], obstacles=obstacles)


def track_metrics(track: list[tuple[float, float, float]], mass: float, dt: float) -> tuple[float, float]:
    """(length m, fuel N) of a (t, x, y) track."""
    a = np.asarray(track, dtype=float)
    length = float(np.sum(np.hypot(np.diff(a[:, 1]), np.diff(a[:, 2]))))
    ts = np.arange(a[0, 0], a[-1, 0], dt)
    if len(ts) < 3:
        return length, 0.0
    x, y = np.interp(ts, a[:, 0], a[:, 1]), np.interp(ts, a[:, 0], a[:, 2])
    vx, vy = np.diff(x) / dt, np.diff(y) / dt
    fuel = float(mass / dt * np.sum(np.abs(np.diff(vx)) + np.abs(np.diff(vy))))
    return length, fuel


def timed_track(sitl_log: Path, until: float | None) -> list[tuple[float, float, float]]:
    import json

    out = []
    for line in sitl_log.read_text().splitlines():
        r = json.loads(line)
        if r.get("type") == "state" and (until is None or r["t"] <= until):
            out.append((r["t"], r["x"], r["y"]))
    return out


@dataclasses.dataclass
class Flown:
    complete: bool
    length: float
    fuel: float
    clearance: float
    replans: list  # (status, latency_s, plan_time_s)
    events: list  # the flight log's replan and hold events


def fly_once(world: Path, out: Path, speedup: float, known: bool) -> Flown:
    """Fly the field; known=True flies the a-priori plan (every obstacle known, no re-planning)."""
    sc = load(world)
    plan = None
    if known:
        problem = dataclasses.replace(sc.problem, obstacles=tuple(
            dataclasses.replace(o, known=True) for o in sc.problem.obstacles))
        plan = plan_problem(problem)
    sitl_log = out / "sitl.jsonl"
    log = EventLog(out / "flight.jsonl")
    config = SitlConfig(listen="tcpin:127.0.0.1:0", world=str(world), log=str(sitl_log), speedup=speedup,
                        boot_no_space_s=0.0)
    with Sitl(config) as sim:
        upload = UploadOptions(connect=sim.connect_url, timeout_s=10.0, state_dir=out, takeoff_alt=10.0)
        r = fly(world, upload, FlyOptions(replan=not known), log, plan=plan)
    log.close()
    f = r.flight
    until = goal_time(sitl_log, max(f.index_map)) if r.complete else None
    track = timed_track(sitl_log, until)
    length, fuel = track_metrics(track, sc.problem.vehicle.mass, sc.problem.planner.dt)
    truth = [o.polygon for o in sc.problem.obstacles]
    events = [e for e in log.events if e["type"] in ("replan", "hold", "stuck")]
    return Flown(complete=r.complete, length=length, fuel=fuel,
                 clearance=clearance([(x, y) for _, x, y in track], truth),
                 replans=[(x.status, x.latency_s, x.plan_time_s) for x in f.replans], events=events)


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="5 fields instead of 50")
    ap.add_argument("--fields", type=int, help="number of fields (default 50, --quick 5)")
    ap.add_argument("--speedup", type=float, default=3.0, help="simulator speed-up of the radar flight")
    ap.add_argument("--seed", type=int, default=1, help="first field seed")
    args = ap.parse_args(argv)
    n = args.fields or (5 if args.quick else 50)
    root = Path(tempfile.mkdtemp(prefix="replan-bench-"))
    latencies, since_first, plan_times, rows, skipped = [], [], [], [], []
    rungs: dict[str, int] = {}
    holds = 0
    t0 = time.monotonic()
    for seed in range(args.seed, args.seed + n):
        d = root / f"s{seed}"
        (d / "radar").mkdir(parents=True)
        (d / "known").mkdir()
        world = d / "world.toml"
        world.write_text(field(seed), encoding="utf-8")
        try:
            apriori = fly_once(world, d / "known", speedup=10.0, known=True)
            radar = fly_once(world, d / "radar", speedup=args.speedup, known=False)
        except Exception as exc:  # a field the planner cannot solve is reported, not hidden
            skipped.append((seed, str(exc).splitlines()[0][:100]))
            continue
        ok = [(lat, pt) for st, lat, pt in radar.replans if st == "verified"]
        latencies += [lat for lat, _ in ok]
        plan_times += [pt for _, pt, in ok]
        for e in radar.events:
            if e["type"] == "replan" and e["status"] == "verified":
                rungs[e["rung"] + (" (from a hold)" if e.get("resume") else "")] = \
                    rungs.get(e["rung"] + (" (from a hold)" if e.get("resume") else ""), 0) + 1
                if "since_first_s" in e:
                    since_first.append(e["since_first_s"])
        held = sum(e["type"] == "hold" for e in radar.events)
        holds += held
        rows.append((seed, radar, apriori))
        print(f"seed {seed:3d}: re-plans {len(radar.replans)} ({len(ok)} verified), "
              f"radar {radar.length:6.0f} m {radar.fuel:7.1f} N, a priori {apriori.length:6.0f} m "
              f"{apriori.fuel:7.1f} N, clearance {radar.clearance:5.1f} m, holds {held}, "
              f"{'complete' if radar.complete else 'INCOMPLETE'}", file=sys.stderr, flush=True)
    flown = [(r, a) for _, r, a in rows if r.complete and a.complete]
    len_ratio = [r.length / a.length for r, a in flown if a.length > 0]
    fuel_ratio = [r.fuel / a.fuel for r, a in flown if a.fuel > 0]
    inside = sum(1 for _, r, _ in rows if r.clearance <= 0)
    entered = [seed for seed, r, _ in rows if r.clearance <= 0]
    failed = sum(1 for _, r, _ in rows for st, _, _ in r.replans if st != "verified")
    seeds = f"seeds {args.seed}..{args.seed + n - 1}"
    print(f"\nRadar re-planning over {len(rows)} seeded random fields ({seeds}),"
          f" simulator speed-up {args.speedup:g}, {time.monotonic() - t0:.0f} s"
          " (2 cores shared with other work: times may be inflated)")
    print("| measure                                   | median | p95    | max    |")
    print("|-------------------------------------------|--------|--------|--------|")
    for name, vals in (("re-plan latency, contact -> verified (s)", latencies),
                       ("first sighting in the way -> verified (s)", since_first),
                       ("planning time per re-plan (s)", plan_times),
                       ("flown length radar / a priori", len_ratio),
                       ("flown fuel radar / a priori", fuel_ratio)):
        top = max(vals, default=math.nan)
        print(f"| {name:41s} | {pct(vals, 50):6.3f} | {pct(vals, 95):6.3f} | {top:6.3f} |")
    print(f"verified re-plans: {len(latencies)}; not verified: {failed}; flights complete: "
          f"{sum(r.complete for _, r, _ in rows)}/{len(rows)}; true track inside an obstacle: {inside}; "
          f"fields skipped: {len(skipped)}")
    print(f"verified missions by rung: {', '.join(f'{k} {v}' for k, v in sorted(rungs.items())) or 'none'}; "
          f"holds commanded: {holds}; flights left holding: "
          f"{sum(any(e['type'] == 'stuck' for e in r.events) for _, r, _ in rows)}")
    if latencies:
        fast = "met" if pct(latencies, 95) < 1 else "NOT met"
        short = "met" if statistics.median(len_ratio or [9.0]) <= 1.15 else "NOT met"
        print(f"goals: p95 latency < 1 s: {fast}; flown length within 15% of a priori (median): {short}")
    if entered:
        print(f"  true track inside an obstacle: seeds {', '.join(map(str, entered))}")
    for seed, why in skipped:
        print(f"  skipped seed {seed}: {why}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
