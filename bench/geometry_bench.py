"""Speed of the geometry the planners lean on: safety check, visibility routes, cost-to-go, warm start.

Seeded random fields (squares and random convex polygons), each measured against a plain
shapely loop doing the same job, so the ratio shows what the vectorised code buys.
Run: .venv/bin/python bench/geometry_bench.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from functools import partial

import numpy as np
import shapely
from shapely.strtree import STRtree

from planning.milp.route_warm_start import warm_start_trajectory
from planning.plan import Plan, Sample, UavPath
from planning.safety import check_plan
from planning.site import Home
from planning.visibility import _adjacency, build_graph, cost_to_go, shortest_path


def field(seed: int, n: int, size: float = 2000.0) -> list[list[tuple[float, float]]]:
    rng = np.random.default_rng(seed)
    out = []
    for cx, cy in rng.uniform(0, size, (n, 2)):
        k = int(rng.integers(4, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(20, 60)
        out.append([(float(cx + r * np.cos(a)), float(cy + r * np.sin(a))) for a in ang])
    return [p for p in out if shapely.Polygon(p).is_valid and shapely.Polygon(p).area > 1]


def plan_of(tracks: list[np.ndarray]) -> Plan:
    uavs = tuple(
        UavPath(name=f"u{i}", samples=tuple(Sample(t=3.0 * k, x=float(x), y=float(y), vx=0.0, vy=0.0)
                                            for k, (x, y) in enumerate(xy)))
        for i, xy in enumerate(tracks)
    )
    return Plan(status="feasible", objective=None, bound=None, mip_gap=None, solve_time_s=0.0, dt=3.0,
                home=Home(lat=0.0, lon=0.0, alt=0.0), altitude=100.0, uavs=uavs)


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def naive_check(tracks, polys) -> int:
    """One shapely call per segment and obstacle: what the check would be without the tree."""
    shapes = [shapely.Polygon(p) for p in polys]
    hits = 0
    for xy in tracks:
        for k in range(len(xy) - 1):
            seg = shapely.LineString([xy[k], xy[k + 1]])
            for s in shapes:
                if seg.intersects(s) and not seg.touches(s):
                    hits += 1
    return hits


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller sizes, one repeat")
    args = ap.parse_args()
    rep = 1 if args.quick else 3
    print("check_plan (segments of random walks against obstacles, +separation of all UAV pairs)")
    print(f"{'uavs':>4} {'segments':>8} {'obst':>5} {'violations':>10} {'check s':>8} {'naive s':>8}"
          f" {'ratio':>6} {'with sep s':>10}")
    cases = ((1, 1000, 50), (4, 1000, 50), (4, 5000, 100)) if not args.quick else ((1, 1000, 50),)
    for n_uav, n_seg, n_obs in cases:
        rng = np.random.default_rng(n_seg + n_uav)
        polys = field(3, n_obs)
        tracks = [np.cumsum(rng.normal(0, 15, (n_seg // n_uav + 1, 2)), axis=0) + rng.uniform(0, 2000, 2)
                  for _ in range(n_uav)]
        plan = plan_of(tracks)
        t_check = best_of(partial(check_plan, plan, polys), rep)
        t_sep = best_of(partial(check_plan, plan, polys, separation=20.0), rep)
        t_naive = best_of(partial(naive_check, tracks, polys), 1)
        nv = len(check_plan(plan, polys).violations)
        print(f"{n_uav:>4} {n_seg:>8} {len(polys):>5} {nv:>10} {t_check:>8.3f} {t_naive:>8.3f}"
              f" {t_naive / t_check:>6.1f} {t_sep:>10.3f}")

    print("\nshortest_path / cost_to_go on a 2 km field (numpy separating-axis test vs shapely predicates)")
    print(f"{'obst':>5} {'nodes':>5} {'route m':>8} {'path s':>7} {'ctg s':>7} {'graph numpy s':>13}"
          f" {'graph shapely s':>15} {'ratio':>6}")
    for n_obs in (20, 50, 100) if not args.quick else (50,):
        polys = field(11, n_obs)
        start, goal = (-50.0, -50.0), (2050.0, 2050.0)
        t_path = best_of(partial(shortest_path, start, goal, polys, margin=10.0), rep)
        route = shortest_path(start, goal, polys, margin=10.0)
        t_ctg = best_of(partial(cost_to_go, goal, polys, margin=10.0), rep)
        g = build_graph(polys, margin=10.0)
        idx = np.arange(len(g.nodes))
        # the same graph with every blocking test done by shapely predicates on the merged shapes
        slow = dataclasses.replace(g, convex=None, other=g.obstacles, other_tree=STRtree(list(g.obstacles)),
                                   seams=(), seam_tree=None)
        t_fast = best_of(partial(_adjacency, g.nodes, g, idx), rep)
        t_slow = best_of(partial(_adjacency, g.nodes, slow, idx), 1)
        edges_fast = np.isfinite(_adjacency(g.nodes, g, idx))
        same = np.array_equal(edges_fast, np.isfinite(_adjacency(g.nodes, slow, idx)))
        length = sum(math.dist(a, b) for a, b in zip(route, route[1:], strict=False))
        print(f"{len(polys):>5} {len(g.nodes):>5} {length:>8.1f} {t_path:>7.3f} {t_ctg:>7.3f} {t_fast:>13.3f}"
              f" {t_slow:>15.3f} {t_slow / t_fast:>6.1f}" + ("" if same else "  EDGES DIFFER"))

    print("\nwarm_start_trajectory (thesis vehicle: 2.8 kg, 1.5 N, 5-20 m/s, dt 3 s)")
    print(f"{'route pts':>9} {'steps':>5} {'time s':>7} {'arrival':>7} {'max hit err m':>13}")
    polys = field(11, 50)
    route = shortest_path((-50.0, -50.0), (2050.0, 2050.0), polys, margin=25.0)
    for steps in (100, 400):
        fly = partial(warm_start_trajectory, route, start_velocity=(4.0, 4.0), v_max=20.0, v_min=5.0,
                      f_max=1.5, mass=2.8, dt=3.0, steps=steps, polygon_sides=10, corner_tolerance=15.0)
        t = best_of(fly, rep)
        ws = fly()
        print(f"{len(route):>9} {steps:>5} {t:>7.3f} {str(ws.arrival_index):>7} {max(ws.hit_errors):>13.2f}")


if __name__ == "__main__":
    main()
