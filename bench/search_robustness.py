"""Search planner robustness: seeded random search scenarios nobody tuned the planner on.

Each seed writes a scenario as TOML text and plans it through the same loader and planner choice
as `gcs plan` (planning.scenario_spec.parse_scenario, planning.choose.plan). It draws:
  * an area: a rectangle (sides 300-3000 m), a rotated rectangle, a thin strip, a random convex
    polygon, an L or a U shape;
  * a camera: camera_range 30-400 m, or camera_half_angle_deg + altitude; gamma 0.5-1.0;
  * 1-3 UAVs, each with its own base, inside or outside the area;
  * 0-4 known obstacles (rectangles), some inside the area, some next to a base;
  * one of the six patterns; the thesis vehicle (f_max 1.5 N) or an agile one (15 N);
  * the heuristic tour, or on a few lawnmower seeds planner "auto" with a 5 s MILP limit.

For each plan it measures, independently of what the planner says about itself: plan time,
status, safety (planning.safety.check_plan against every obstacle), the largest force a step
between samples implies (against f_max), coverage and overlap
(planning.search.coverage.certify on the flown samples), the upper bound on coverage the area
allows (what lies deeper than r_cam inside an obstacle grown by the routing margin cannot be
seen), whether every UAV ends at rest on its base, and the closest airborne approach of two UAVs.
A SearchPlanError is an accepted "infeasible" when its message gives a reason; any other
exception is a crash (a bug).

Usage: python bench/search_robustness.py [--seeds 0-79] [--quick] [--verbose]
(--quick: seeds 0-19 and no MILP). About 3-6 minutes for 80 seeds on 2 cores.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
import traceback
from dataclasses import dataclass, field

from shapely.geometry import Point, Polygon
from shapely.ops import unary_union

from planning import choose
from planning.safety import check_plan
from planning.scenario_spec import parse_scenario
from planning.search.coverage import certify
from planning.search.plan_search import below_v_min
from planning.search.routing import SearchPlanError, flight_time, limits_of, route_margin
from planning.search.separation import closest_approach
from planning.search.spec import PATTERNS

COVERAGE_OK = 0.99
BASE_TOL_M = 10.0  # a UAV "ends at its base" within this distance, at rest


@dataclass
class Case:
    seed: int
    toml: str
    label: str
    area: Polygon
    obstacles: list[Polygon] = field(default_factory=list)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.1f}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return str(v)


def _rotate(pts: list[tuple[float, float]], ang: float,
            about: tuple[float, float]) -> list[tuple[float, float]]:
    c, s = math.cos(ang), math.sin(ang)
    return [(about[0] + c * (x - about[0]) - s * (y - about[1]),
             about[1] + s * (x - about[0]) + c * (y - about[1])) for x, y in pts]


def _area(rng: random.Random) -> tuple[str, list[tuple[float, float]]]:
    kind = rng.choice(["rect", "rect", "rotated", "strip", "convex", "L", "U"])
    w, h = rng.uniform(300, 3000), rng.uniform(300, 3000)
    x0, y0 = rng.uniform(-500, 800), rng.uniform(-500, 800)
    if kind == "rect":
        pts = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]
    elif kind == "rotated":
        pts = _rotate([(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)],
                      rng.uniform(0, math.pi), (x0, y0))
    elif kind == "strip":
        long, thin = rng.uniform(1500, 3000), rng.uniform(60, 250)
        pts = _rotate([(x0, y0), (x0 + long, y0), (x0 + long, y0 + thin), (x0, y0 + thin)],
                      rng.uniform(0, math.pi), (x0, y0))
    elif kind == "convex":
        cloud = [(x0 + rng.uniform(0, w), y0 + rng.uniform(0, h)) for _ in range(rng.randint(5, 12))]
        hull = Polygon(cloud).convex_hull
        if hull.geom_type != "Polygon" or hull.area < 20000:
            return _area(rng)
        pts = list(hull.exterior.coords)[:-1]
    elif kind == "L":
        a, b = rng.uniform(0.25, 0.7) * w, rng.uniform(0.25, 0.7) * h
        pts = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + b), (x0 + a, y0 + b), (x0 + a, y0 + h), (x0, y0 + h)]
        pts = _rotate(pts, rng.choice([0.0, rng.uniform(0, math.pi)]), (x0, y0))
    else:  # U: a notch cut into one side
        a, c, d = rng.uniform(0.2, 0.4) * w, rng.uniform(0.6, 0.8) * w, rng.uniform(0.3, 0.8) * h
        pts = [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0 + c, y0 + h), (x0 + c, y0 + h - d),
               (x0 + a, y0 + h - d), (x0 + a, y0 + h), (x0, y0 + h)]
        pts = _rotate(pts, rng.choice([0.0, rng.uniform(0, math.pi)]), (x0, y0))
    return kind, [(round(x, 1), round(y, 1)) for x, y in pts]


def _box(cx: float, cy: float, hx: float, hy: float) -> list[tuple[float, float]]:
    return [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)]


def scenario(seed: int, *, milp: bool) -> Case:
    rng = random.Random(seed)
    kind, pts = _area(rng)
    area = Polygon(pts)
    pattern = PATTERNS[seed % len(PATTERNS)] if rng.random() < 0.7 else rng.choice(PATTERNS)
    # Camera: log-uniform 30-400 m, but never so small that the lawnmower needs > ~4000 waypoints.
    r_cam = math.exp(rng.uniform(math.log(30), math.log(400)))
    r_cam = max(r_cam, math.sqrt(area.area / 4000.0) / 1.2)
    gamma = round(rng.uniform(0.5, 1.0), 2)
    search: dict[str, object] = {"pattern": pattern}
    if rng.random() < 0.75:
        search["camera_range"] = round(r_cam, 1)
    else:
        alt = rng.uniform(60, 400)
        phi = math.degrees(math.atan(r_cam / alt))
        search["camera_half_angle_deg"] = round(min(phi, 80.0), 1)
        search["altitude"] = round(alt, 1)
    search["gamma"] = gamma
    if rng.random() < 0.3:
        search["order"] = "fixed"
    if kind in ("rect",) and rng.random() < 0.5:
        x0, y0 = pts[0]
        x1, y1 = pts[2]
        search["area"] = [x0, y0, x1, y1]
    else:
        search["polygon"] = [list(p) for p in pts]
    if pattern in ("spiral", "expanding_square", "sector") and rng.random() < 0.4:
        # A datum and radius of their own (the area then is the disc), else from the area.
        del search["polygon" if "polygon" in search else "area"]
        c = area.centroid
        search["center"] = [round(c.x, 1), round(c.y, 1)]
        search["radius"] = round(rng.uniform(150, 1200), 1)
        area = Point(c.x, c.y).buffer(float(search["radius"]), quad_segs=64)
    if pattern == "spiral" and rng.random() < 0.3:
        search["target_speed"] = round(rng.uniform(0.2, 1.5), 2)
    agile = rng.random() < 0.6
    planner = "heuristic"
    if milp and pattern == "lawnmower" and seed % 4 == 0:
        planner = "auto"
    search["planner"] = planner

    n_uav = rng.choice([1, 1, 2, 2, 3])
    minx, miny, maxx, maxy = area.bounds
    bases: list[tuple[float, float]] = []
    while len(bases) < n_uav:
        if rng.random() < 0.3:  # inside the area
            p = (rng.uniform(minx, maxx), rng.uniform(miny, maxy))
            if not area.contains(Point(p)):
                continue
        else:  # outside, up to 1.5 km off the area
            ang = rng.uniform(0, 2 * math.pi)
            c = area.centroid
            d = rng.uniform(0, 1500) + math.hypot(maxx - minx, maxy - miny) / 2
            p = (c.x + d * math.cos(ang), c.y + d * math.sin(ang))
        if all(math.dist(p, q) > 60 for q in bases):
            bases.append((round(p[0], 1), round(p[1], 1)))
    if rng.random() < 0.2 and n_uav > 1:
        bases[1] = bases[0]  # a shared base (UAVs stagger their take-offs)
    obstacles: list[list[tuple[float, float]]] = []
    for _ in range(rng.choice([0, 0, 1, 2, 3, 4])):
        for _try in range(30):
            hx, hy = rng.uniform(20, 200), rng.uniform(20, 200)
            if rng.random() < 0.65:  # inside the area
                cx, cy = rng.uniform(minx, maxx), rng.uniform(miny, maxy)
                if not area.contains(Point(cx, cy)):
                    continue
            else:  # near a base
                b = rng.choice(bases)
                ang, d = rng.uniform(0, 2 * math.pi), rng.uniform(max(hx, hy) + 40, max(hx, hy) + 300)
                cx, cy = b[0] + d * math.cos(ang), b[1] + d * math.sin(ang)
            poly = Polygon(_box(cx, cy, hx, hy))
            if any(poly.buffer(30).contains(Point(b)) for b in bases):
                continue
            if any(poly.buffer(30).intersects(Polygon(o)) for o in obstacles):
                continue
            obstacles.append([(round(x, 1), round(y, 1)) for x, y in _box(cx, cy, hx, hy)])
            break

    lines = ["[home]", "lat = 67.28", "lon = 14.40", "alt = 0.0", "", "[vehicle]",
             "mass = 2.8", "v_max = 20.0", "v_min = 5.0", f"f_max = {15.0 if agile else 1.5}",
             "altitude = 100.0", "", "[planner]", "dt = 3.0", "time_limit = 5.0", "separation = 20.0",
             "", "[search]"]
    lines += [f"{k} = {_fmt(v)}" for k, v in search.items()]
    for i, b in enumerate(bases):
        lines += ["", "[[uav]]", f'name = "uav{i + 1}"', f"start = [{b[0]}, {b[1]}, 0.0, 0.0]",
                  f"base = [{b[0]}, {b[1]}]"]
    for o in obstacles:
        lines += ["", "[[obstacle]]", f"polygon = {_fmt([list(p) for p in o])}"]
    inside = sum(Polygon(o).intersects(area) for o in obstacles)
    label = (f"{pattern[:10]:10s} {kind:7s} r{r_cam:4.0f} g{gamma:.2f} u{n_uav} o{len(obstacles)}/{inside} "
             f"{'15N' if agile else '1.5N'} {planner[:4]}")
    return Case(seed=seed, toml="\n".join(lines) + "\n", label=label, area=area,
                obstacles=[Polygon(o) for o in obstacles])


@dataclass
class Result:
    seed: int
    label: str
    outcome: str  # ok | crash | unsafe | low_cov | infeasible | base | sep | force
    plan_s: float = 0.0
    coverage: float | None = None
    reachable: float | None = None
    overlap: float | None = None
    sep_m: float | None = None
    force_n: float | None = None
    slow_s: float | None = None  # airborne seconds below v_min (reported, not a failure)
    v_low: float | None = None  # lowest airborne speed, m/s
    flight_s: float | None = None  # until the last UAV is home
    planner: str = ""
    detail: str = ""


def _seeable(case: Case, r_cam: float, margin: float) -> float:
    """Upper bound on the coverage fraction: spots deeper than r_cam inside an obstacle grown by the
    routing margin cannot be within camera range of any flyable point."""
    if not case.obstacles:
        return 1.0
    blind = unary_union([o.buffer(margin).buffer(-r_cam) for o in case.obstacles])
    return 1.0 - blind.intersection(case.area).area / case.area.area


def run(case: Case) -> Result:
    res = Result(seed=case.seed, label=case.label, outcome="ok")
    t0 = time.perf_counter()
    try:
        spec = parse_scenario(case.toml, f"seed{case.seed}.toml")
        assert spec.search is not None
        plan = choose.plan(spec.problem, spec.search)
    except SearchPlanError as exc:
        res.plan_s = time.perf_counter() - t0
        res.outcome = "infeasible" if len(str(exc)) > 20 else "crash"
        res.detail = str(exc)
        return res
    except Exception:  # noqa: BLE001 - any other exception is a bug to report
        res.plan_s = time.perf_counter() - t0
        res.outcome = "crash"
        res.detail = traceback.format_exc(limit=-3).strip().replace("\n", " | ")
        return res
    res.plan_s = time.perf_counter() - t0
    problem, search = spec.problem, spec.search
    res.planner = str(plan.extra.get("planner_used", "?"))
    if not plan.status.usable:
        res.outcome, res.detail = "infeasible", f"status {plan.status}"
        return res
    problems = []
    report = check_plan(plan, [o.polygon for o in problem.obstacles])
    if not report.safe:
        problems.append(("unsafe", report.summary().splitlines()[1].strip()))
    cov = certify(plan.uavs, search.area, search.camera_range)
    res.coverage, res.overlap = cov.fraction, cov.overlap_fraction
    res.reachable = _seeable(case, search.camera_range, route_margin(limits_of(problem)))
    if cov.fraction < COVERAGE_OK * res.reachable:
        problems.append(("low_cov", f"coverage {100 * cov.fraction:.2f} % of a possible "
                         f"{100 * res.reachable:.2f} %; notes: {'; '.join(plan.extra.get('notes', []))}"))
    for u, p in zip(problem.uavs, plan.uavs, strict=True):
        if u.base is None:
            continue
        k = p.arrival_index if p.arrival_index is not None else len(p.samples) - 1
        last = p.samples[k]
        off = math.dist((last.x, last.y), u.base)
        end = p.samples[-1]
        if off > BASE_TOL_M or math.hypot(end.vx, end.vy) > 1.0:
            problems.append(("base", f"{u.name} ends {off:.0f} m from its base at "
                             f"{math.hypot(end.vx, end.vy):.1f} m/s"))
    # What the vehicle must do between samples (zero-order hold, as the MILP's): |m dv/dt| <= f_max,
    # with a quarter for the 1 s sampling of curves flown at the limit.
    m, f_max = problem.vehicle.mass, problem.vehicle.f_max
    res.force_n = max((m * math.hypot(b.vx - a.vx, b.vy - a.vy) / (b.t - a.t)
                       for p in plan.uavs for a, b in zip(p.samples, p.samples[1:], strict=False)
                       if b.t > a.t), default=0.0)
    if res.force_n > 1.25 * f_max:
        problems.append(("force", f"implied force {res.force_n:.2f} N > 1.25 f_max ({f_max:g} N)"))
    # Measured on the samples, not taken from the plan's own note.
    res.slow_s, res.v_low = below_v_min(list(plan.uavs), problem.vehicle.v_min)
    res.flight_s = flight_time(plan.uavs)
    if len(plan.uavs) > 1:
        res.sep_m = closest_approach(plan.uavs)
        if res.sep_m < problem.planner.separation - 1e-6:
            problems.append(("sep", f"closest approach {res.sep_m:.1f} m"))
    if problems:
        res.outcome = problems[0][0]
        res.detail = "; ".join(d for _, d in problems)
    return res


def long_run(case: Case, limit: float) -> str:
    """The seed's lawnmower MILP given `limit` seconds, its visiting order flown by the tour's
    timing model (the one `auto` judges on): the best known plan, against which `auto` is measured."""
    from dataclasses import replace

    from planning.milp import solve
    from planning.search.plan_search import plan_search
    from planning.site import ProblemError

    spec = parse_scenario(case.toml, f"seed{case.seed}.toml")
    assert spec.search is not None
    try:
        plan = plan_search(spec.problem, replace(spec.search, planner="milp"), solver=solve, time_limit=limit)
    except (SearchPlanError, ProblemError) as exc:
        return f"MILP {limit:g} s: no plan ({exc})"
    m, tour = plan.extra["milp"], plan.extra["heuristic"]["flight_time_s"]
    better = m["flight_time_s"] < tour - 0.5 and m["coverage"] >= spec.search.coverage_goal
    verdict = (f"its order is the best known, {100 * (1 - m['flight_time_s'] / tour):.1f} % sooner"
               if better else "the tour is the best known")
    return (f"MILP {limit:g} s: its order flies {m['flight_time_s']:.0f} s as the tour is "
            f"({m['model_flight_s']:.0f} s by its own model), seeing {100 * m['coverage']:.2f} %; "
            f"the tour {tour:.0f} s: {verdict}")


def case_fmax(case: Case) -> float:
    return 15.0 if "15N" in case.label else 1.5


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-79", help="range A-B (inclusive)")
    ap.add_argument("--quick", action="store_true", help="seeds 0-19, no MILP")
    ap.add_argument("--no-milp", action="store_true", help="never use the MILP")
    ap.add_argument("--verbose", action="store_true", help="print each scenario's TOML on failure")
    ap.add_argument("--long-limit", type=float, default=0.0,
                    help="also give each lawnmower seed's MILP this many seconds, for the best known plan")
    ap.add_argument("--show", type=int, default=None, help="print the TOML of this seed and exit")
    args = ap.parse_args(argv)
    seeds = _seeds("0-19") if args.quick else _seeds(args.seeds)
    milp = not (args.quick or args.no_milp)
    if args.show is not None:
        print(scenario(args.show, milp=milp).toml)
        return 0
    print(f"{'seed':>4} {'scenario':52s} {'outcome':10s} {'plan s':>7} {'cov %':>7} {'max %':>7} "
          f"{'ovl %':>6} {'sep m':>6} {'F/fmax':>6} {'<vmin s':>7} {'v low':>5} {'flight s':>8} planner")
    results = []
    for s in seeds:
        case = scenario(s, milp=milp)
        r = run(case)
        results.append(r)
        cov = f"{100 * r.coverage:7.2f}" if r.coverage is not None else "      -"
        mx = f"{100 * r.reachable:7.2f}" if r.reachable is not None else "      -"
        ovl = f"{100 * r.overlap:6.1f}" if r.overlap is not None else "     -"
        sep = f"{r.sep_m:6.0f}" if r.sep_m is not None and math.isfinite(r.sep_m) else "     -"
        frc = f"{r.force_n / case_fmax(case):6.2f}" if r.force_n is not None else "     -"
        slow = f"{r.slow_s:7.0f}" if r.slow_s is not None else "      -"
        slow += f" {r.v_low:5.2f}" if r.v_low is not None else "     -"
        slow += f" {r.flight_s:8.0f}" if r.flight_s is not None else "        -"
        print(f"{s:4d} {r.label:52s} {r.outcome:10s} {r.plan_s:7.2f} {cov} {mx} {ovl} {sep} {frc} {slow} "
              f"{r.planner}")
        if args.long_limit > 0 and r.outcome == "ok" and 'pattern = "lawnmower"' in case.toml:
            print(f"     {long_run(case, args.long_limit)}")
        if r.outcome != "ok":
            print(f"     {r.detail[:400]}")
            if args.verbose:
                print(case.toml)
        sys.stdout.flush()
    counts: dict[str, int] = {}
    for r in results:
        counts[r.outcome] = counts.get(r.outcome, 0) + 1
    times = sorted(r.plan_s for r in results)
    print()
    print(f"{len(results)} scenarios: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print("  crash = exception (a bug); unsafe = check_plan violation; low_cov = coverage < 99 % of what "
          "the obstacles leave seeable; base = a UAV not at rest on its base; sep = UAVs too close; "
          "force = a step needs more than 1.25 f_max; "
          "infeasible = SearchPlanError with its reason")
    print(f"  plan time median {times[len(times) // 2]:.2f} s, max {times[-1]:.2f} s")
    slow = [r for r in results if r.slow_s]
    print(f"  {len(slow)} plans slow below v_min between take-off and landing, "
          f"{sum(r.slow_s or 0 for r in results):.0f} s in all"
          + (f", down to {min(r.v_low for r in slow if r.v_low is not None):.1f} m/s" if slow else ""))
    done = [r for r in results if r.coverage is not None]
    if done:
        print(f"  coverage mean {100 * sum(r.coverage for r in done) / len(done):.2f} %, "
              f"{sum(r.coverage < COVERAGE_OK for r in done)} of {len(done)} plans below "
              f"{100 * COVERAGE_OK:.0f} %; plan time total {sum(r.plan_s for r in results):.1f} s, "
              f"flight time total {sum(r.flight_s or 0.0 for r in done):.0f} s")
    bad = sum(counts.get(k, 0) for k in ("crash", "unsafe", "low_cov", "base", "sep", "force"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
