"""MILP robustness: many seeded random scenarios, not the handful the speed benchmark tunes on.

Each seed draws a scenario the way an operator might: 3-7 rectangles (some close beside
waypoints), 1-3 waypoints, a start with a random velocity (heading into the area), a goal or a
final state, the thesis vehicle (f_max 1.5 N) or a nimbler one (3 N), min-fuel or min-time cost,
in about a quarter of them a second UAV sharing the waypoints, horizon sized automatically. For
each time limit the table gives how often `solve` returned a safe plan, how often it proved it
optimal, the time to the first plan and how many plans were unsafe (never acceptable) or missing.

Usage: python bench/milp_robustness.py [--seeds N] [--first K] [--limits 1,10]
(--first: start at seed K, e.g. 31 for thirty seeds the planner was never tuned on)
About 2-5 minutes with the defaults on 2 cores.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import sys
import time

from planning.milp import solve
from planning.problem import Obstacle, PlannerSettings, Problem, Uav, Vehicle, Waypoint
from planning.site import Bounds, Home

SIZE = 800.0


def _clear(p: tuple[float, float], rects: list[tuple[float, float, float, float]], gap: float) -> bool:
    return all(not (r[0] - gap <= p[0] <= r[2] + gap and r[1] - gap <= p[1] <= r[3] + gap) for r in rects)


def scenario(seed: int) -> Problem:
    rng = random.Random(seed)
    start = (rng.uniform(20, 120), rng.uniform(20, 120))
    rects: list[tuple[float, float, float, float]] = []
    while len(rects) < rng.randint(3, 7):
        cx, cy = rng.uniform(150, SIZE - 150), rng.uniform(150, SIZE - 150)
        hx, hy = rng.uniform(15, 60), rng.uniform(15, 60)
        r = (cx - hx, cy - hy, cx + hx, cy + hy)
        if not _clear(start, [r], 40):
            continue
        apart = [r[2] + 25 < q[0] or q[2] + 25 < r[0] or r[3] + 25 < q[1] or q[3] + 25 < r[1] for q in rects]
        if not all(apart):
            continue
        rects.append(r)
    pts: list[tuple[float, float]] = []
    while len(pts) < rng.randint(1, 3) + 1:
        p = (rng.uniform(100, SIZE - 60), rng.uniform(100, SIZE - 60))
        gap = rng.choice((10.0, 20.0, 40.0))  # some waypoints sit close beside an obstacle
        if _clear(p, rects, gap) and all(math.dist(p, q) > 120 for q in pts + [start]):
            pts.append(p)
    *wps, goal = pts
    # The start heading is within 90 degrees of the way into the area: a start that points out of it
    # near its edge is doomed with 1.5 N (turn radius 47-190 m at 5-10 m/s) and tests nothing else.
    inward = math.atan2(SIZE / 2 - start[1], SIZE / 2 - start[0])
    speed, heading = rng.uniform(5.5, 10.0), inward + rng.uniform(-math.pi / 2, math.pi / 2)
    s = (start[0], start[1], speed * math.cos(heading), speed * math.sin(heading))
    cost = rng.choice(("fuel", "fuel", "time"))
    if cost == "fuel" and rng.random() < 0.4:
        fh = rng.uniform(0, 2 * math.pi)
        uav = Uav(name="u", start=s, final=(goal[0], goal[1], 6 * math.cos(fh), 6 * math.sin(fh)))
    else:
        uav = Uav(name="u", start=s, goal=goal)
    uavs = (uav,)
    if rng.random() < 0.25:  # a second UAV from nearby, sharing the waypoints, kept 20 m apart
        s2 = (s[0] + rng.uniform(60, 150), s[1] + rng.uniform(-50, 50), s[2], s[3])
        if uav.goal is not None:
            g2 = (min(max(goal[0] + rng.choice((-1, 1)) * rng.uniform(60, 150), 20.0), SIZE - 20), goal[1])
            if _clear(g2, rects, 15.0) and math.dist(g2, goal) > 40.0:  # both home 20 m apart at the end
                uavs = (uav, Uav(name="v", start=s2, goal=g2))
        else:
            uavs = (uav, Uav(name="v", start=s2, base=s2[:2]))
    return Problem(
        home=Home(lat=67.28, lon=14.40, alt=0.0),
        vehicle=Vehicle(f_max=rng.choice((1.5, 3.0)), v_min=5.0),
        planner=PlannerSettings(dt=3.0, horizon=None, cost=cost, corner_cutting="inter_sample",
                                separation=20.0 if len(uavs) > 1 else 0.0),
        uavs=uavs,
        waypoints=tuple(Waypoint(at=w) for w in wps),
        obstacles=tuple(Obstacle(polygon=((r[0], r[1]), (r[2], r[1]), (r[2], r[3]), (r[0], r[3])))
                        for r in rects),
        bounds=Bounds(x_min=0.0, y_min=0.0, x_max=SIZE, y_max=SIZE),
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--limits", default="1,10")
    args = ap.parse_args(argv)
    limits = [float(v) for v in args.limits.split(",")]
    print(f"{'limit_s':>7} {'n':>3} {'safe':>5} {'optimal':>7} {'infeas':>6} {'none':>5} {'unsafe':>6} "
          f"{'first_med_s':>11} {'first_max_s':>11} {'wall_max_s':>10}")
    for limit in limits:
        counts = dict(safe=0, optimal=0, infeasible=0, none=0, unsafe=0)
        firsts, walls, missing = [], [], []
        for seed in range(args.first, args.first + args.seeds):
            pr = scenario(seed)
            t0 = time.monotonic()
            plan = solve(pr, time_limit=limit)
            walls.append(time.monotonic() - t0)
            if plan.status == "infeasible":
                counts["infeasible"] += 1
                missing.append(f"{seed}:infeasible({plan.extra.get('infeasible_family')})")
            elif not plan.uavs:
                counts["none"] += 1
                missing.append(f"{seed}:none")
            elif not plan.safe:
                counts["unsafe"] += 1
                missing.append(f"{seed}:unsafe")
            else:
                counts["safe"] += 1
                counts["optimal"] += plan.status == "optimal"
                f = plan.extra.get("first_feasible_s")
                if f is not None:
                    firsts.append(f)
        med = statistics.median(firsts) if firsts else math.nan
        c = counts
        print(f"{limit:>7.1f} {args.seeds:>3} {c['safe']:>5} {c['optimal']:>7} {c['infeasible']:>6} "
              f"{c['none']:>5} {c['unsafe']:>6} {med:>11.2f} {max(firsts, default=math.nan):>11.2f} "
              f"{max(walls):>10.2f}", flush=True)
        if missing:
            print("        without a safe plan:", " ".join(missing), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
