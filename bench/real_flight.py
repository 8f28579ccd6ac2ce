"""Plans flown on ArduPilot's own ArduPlane SITL: do they hold as the real autopilot flies them?

    GCS_ARDUPLANE=../shared/ardupilot/arduplane .venv/bin/python bench/real_flight.py \\
        [--fields N] [--kinds known,radar,search,lawnmower] [--speedup K] [--seed S] [--wind SPEED/FROM ...]
        [--airborne | --starts ground,air] [--radar-range M] [--out DIR]

For each seed and kind a field is drawn (never hand-picked) and flown with `gcs fly` on a fresh
ArduPlane, standing at home on a runway whose heading is drawn too:
  - known:  3-5 square obstacles between the start and a goal 1.2-1.8 km away, all known;
  - radar:  the same kind of field, none known: contacts come from the simulator's radar model
            swept from the position the plane reports, and `gcs fly --replan` re-plans on them;
  - search: a spiral or a lawnmower (parallel track) over an area near home, ending in a landing;
  - lawnmower: the chapter-6 lawnmower over a rectangle or a five-sided field there, planned by
            `auto` (the tour with its row sweeps and local search; the MILP checks it from the air).
`--wind 8/270` sets the simulator's wind (SIM_WIND_SPD / SIM_WIND_DIR, blowing from 270 deg) over
PARAM_SET and writes the same into the scenario's [wind]; `--airborne` first has the plane take
off in ArduPlane's TAKEOFF mode and circle, so that `gcs fly` plans from its measured state.

Printed per flight and in all: entries into true obstacles (the plan's own polygons, not grown by
any margin; goal 0), the smallest clearance, the p95 and worst cross-track error (each fix's
distance from the plan the vehicle was flying then), the goal reached, re-plan latency from
contact to verified mission, coverage of the search area along the flown track (goal >= 99.5 %)
and the flown time against the plan's.

Run it alone on the machine: at speed-up 10 a wall second of re-planning delayed by other work is
ten vehicle seconds, and flights run beside a test suite entered obstacles that alone they clear.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shapely.geometry import LineString, Point, Polygon  # noqa: E402

from gcs.demo import OnboardRadar, clearance, nearest_pass  # noqa: E402
from gcs.errors import GcsError  # noqa: E402
from gcs.flight import EventLog  # noqa: E402
from gcs.fly_pipeline import FlyOptions, fly  # noqa: E402
from gcs.pipeline import UploadOptions, load  # noqa: E402
from missions.as_flown import as_flown  # noqa: E402
from planning.search.coverage import footprint  # noqa: E402
from tests.real.autopilots import arduplane  # noqa: E402
from tests.real.in_flight import set_params, take_off_and_circle  # noqa: E402

INSTANCE = 7  # tests/real use 0-5, 8 and 9
HOME = (63.4305, 10.3951, 10.0)
GOAL_REACHED_M = 100.0

VEHICLE = """[home]
lat = {lat}
lon = {lon}
alt = {alt}
heading = {heading:.1f}

[vehicle]
mass = 2.8
v_max = 24.0
v_min = 16.0
f_max = 16.0
altitude = 60.0

[planner]
dt = 3.0
cost = "{cost}"
waypoint_tolerance = 10.0
time_limit = 30.0
{wind}"""


@dataclass(frozen=True)
class Wind:
    speed: float  # m/s
    from_deg: float  # degrees true, where it blows from

    @classmethod
    def parse(cls, text: str) -> Wind:
        speed, _, direction = text.partition("/")
        return cls(float(speed), float(direction or 0.0) % 360.0)

    def table(self) -> str:
        return f"\n[wind]\nspeed = {self.speed:g}\nfrom_deg = {self.from_deg:g}\n" if self.speed else ""

    def __str__(self) -> str:
        return f"{self.speed:g} m/s from {self.from_deg:03.0f}" if self.speed else "calm"


def _header(wind: Wind, cost: str, heading: float) -> str:
    return VEHICLE.format(lat=HOME[0], lon=HOME[1], alt=HOME[2], heading=heading, cost=cost,
                          wind=wind.table())


def obstacle_field(seed: int, *, known: bool, wind: Wind, radar_range: float = 400.0) -> str:
    """3-5 squares between (0, 0) and a goal 1.2-1.8 km away, none within 250 m of either end and
    with gaps a fixed-wing can use; the runway points within 60 deg of the goal."""
    rng = random.Random(seed)
    bearing = rng.uniform(0.0, 2 * math.pi)
    dist = rng.uniform(1200.0, 1800.0)
    goal = (dist * math.cos(bearing), dist * math.sin(bearing))
    heading = (math.degrees(bearing) + rng.uniform(-60.0, 60.0)) % 360.0
    squares: list[tuple[float, float, float]] = []
    n = rng.randint(3, 5)
    tries = 0
    while len(squares) < n and tries < 1000:
        tries += 1
        along, across, h = rng.uniform(0.2, 0.8) * dist, rng.uniform(-250.0, 250.0), rng.uniform(40.0, 90.0)
        x = along * math.cos(bearing) - across * math.sin(bearing)
        y = along * math.sin(bearing) + across * math.cos(bearing)
        if any(math.dist((x, y), p) < h * 1.5 + 250.0 for p in ((0.0, 0.0), goal)):
            continue
        if any(math.dist((x, y), (a, b)) < (h + g) * 1.5 + 120.0 for a, b, g in squares):
            continue
        squares.append((x, y, h))
    text = _header(wind, "time", heading)
    text += (f"\n[[uav]]\nname = \"uav1\"\nstart = [0.0, 0.0, 0.0, 0.0]\n"
             f"goal = [{goal[0]:.1f}, {goal[1]:.1f}]\n")
    for x, y, h in squares:
        text += (f"\n[[obstacle]]\nat = [{x:.1f}, {y:.1f}]\nhalf_size = {h:.1f}\n"
                 f"known = {'true' if known else 'false'}\n")
    if not known:
        text += f"\n[radar]\nrange = {radar_range:.1f}\nrate_hz = 2.0\n"
    return text


def search_field(seed: int, *, wind: Wind) -> str:
    """A spiral round a datum 500-900 m from home, or parallel tracks over a rectangle there."""
    rng = random.Random(seed)
    bearing = rng.uniform(0.0, 2 * math.pi)
    dist = rng.uniform(500.0, 900.0)
    cx, cy = dist * math.cos(bearing), dist * math.sin(bearing)
    heading = (math.degrees(bearing) + rng.uniform(-45.0, 45.0)) % 360.0
    text = _header(wind, "time", heading)
    if rng.random() < 0.5:
        radius = rng.uniform(200.0, 320.0)
        text += (f"\n[search]\npattern = \"spiral\"\ncenter = [{cx:.1f}, {cy:.1f}]\nradius = {radius:.1f}\n"
                 f"camera_range = {rng.uniform(70.0, 100.0):.1f}\n")
    else:
        a, b = rng.uniform(250.0, 400.0), rng.uniform(200.0, 320.0)
        corners = [(cx - a, cy - b), (cx + a, cy - b), (cx + a, cy + b), (cx - a, cy + b)]
        poly = ", ".join(f"[{x:.1f}, {y:.1f}]" for x, y in corners)
        text += (f"\n[search]\npattern = \"parallel_track\"\npolygon = [{poly}]\n"
                 f"camera_range = {rng.uniform(80.0, 110.0):.1f}\n")
    text += "\n[[uav]]\nname = \"uav1\"\nstart = [0.0, 0.0, 0.0, 0.0]\nbase = [0.0, 0.0]\n"
    return text


def lawnmower_field(seed: int, *, wind: Wind) -> str:
    """A lawnmower over a rectangle or a five-sided field 500-900 m from home, planned by `auto`
    (the tour, its row sweeps and local search, checked by the MILP from the air)."""
    rng = random.Random(10_000 + seed)  # its own stream: the other kinds' fields stay as they were
    bearing = rng.uniform(0.0, 2 * math.pi)
    dist = rng.uniform(500.0, 900.0)
    cx, cy = dist * math.cos(bearing), dist * math.sin(bearing)
    heading = (math.degrees(bearing) + rng.uniform(-45.0, 45.0)) % 360.0
    text = _header(wind, "time", heading)
    a, b = rng.uniform(200.0, 350.0), rng.uniform(200.0, 350.0)
    if rng.random() < 0.5:
        corners = [(cx - a, cy - b), (cx + a, cy - b), (cx + a, cy + b), (cx - a, cy + b)]
    else:
        corners = [(cx + r * a * math.cos(t), cy + r * b * math.sin(t))
                   for t, r in ((k * 2 * math.pi / 5 + rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.2))
                                for k in range(5))]
    poly = ", ".join(f"[{x:.1f}, {y:.1f}]" for x, y in corners)
    text += (f"\n[search]\npattern = \"lawnmower\"\npolygon = [{poly}]\n"
             f"camera_range = {rng.uniform(90.0, 130.0):.1f}\n")
    text += "\n[[uav]]\nname = \"uav1\"\nstart = [0.0, 0.0, 0.0, 0.0]\nbase = [0.0, 0.0]\n"
    return text


@dataclass
class Row:
    kind: str
    seed: int
    wind: str
    start: str  # "ground" or "airborne"
    outcome: str = ""  # "flown", or why not (a refusal is a result, not a crash)
    entries: int = 0
    clearance_m: float = math.inf
    predicted_m: float = math.inf  # the as-flown check's clearance for the first mission
    xtrack_p95_m: float = math.nan
    xtrack_max_m: float = math.nan
    goal: bool | None = None
    coverage: float | None = None
    latencies_s: list[float] = field(default_factory=list)
    flown_s: float = math.nan
    planned_s: float = math.nan
    notes: list[str] = field(default_factory=list)


def cross_track(track: list[tuple[float, float]], times: list[float], plans: list, plan_times: list[float],
                uav: int, since: float = -math.inf) -> tuple[list[float], float | None]:
    """Each fix's distance from the path of the plan the vehicle was flying at that fix, until the
    end of the last plan; and the vehicle time of the last such fix."""
    lines = []
    for i, p in enumerate(plans):
        pts = [(s.x, s.y) for s in p.uavs[uav if i == 0 else 0].samples]  # a re-plan holds its UAV alone
        lines.append(LineString(pts) if len(pts) > 1 else Point(pts[0]))
    out: list[float] = []
    last: float | None = None
    k = 0
    for (x, y), t in zip(track, times, strict=True):
        if t < since:
            continue  # before AUTO: on the ground, or circling to join the plan
        while k + 1 < len(plan_times) and plan_times[k + 1] <= t:
            k += 1
        line, here = lines[k], Point(x, y)
        if line.length and line.project(here) >= line.length - 1e-6 and k == len(lines) - 1:
            continue  # past the end of the last plan: the loiter, landing or RTL no plan covers
        out.append(line.distance(here))
        last = t
    return out, last


def fly_one(kind: str, seed: int, *, wind: Wind, airborne: bool, speedup: int, out: Path,
            radar_range: float = 400.0) -> Row:
    row = Row(kind, seed, str(wind), "airborne" if airborne else "ground")
    if kind == "search":
        text = search_field(seed, wind=wind)
    elif kind == "lawnmower":
        text = lawnmower_field(seed, wind=wind)
    else:
        text = obstacle_field(seed, known=kind == "known", wind=wind, radar_range=radar_range)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    sc = load(path)
    heading = sc.problem.home.heading or 0.0
    said: list[str] = []
    log = EventLog(out / "flight.jsonl")
    try:
        with arduplane(INSTANCE, out, speedup=speedup, home=(*HOME, heading)) as vehicle:
            if wind.speed:
                set_params(vehicle.second_url, {"SIM_WIND_SPD": wind.speed, "SIM_WIND_DIR": wind.from_deg})
            if airborne:
                # back over home, which every field keeps clear: ArduPlane's own take-off loiter is
                # wherever its climb ended, inside an obstacle in 2 of 42 fields
                take_off_and_circle(vehicle.second_url, loiter_at=HOME[:2])
            radar = OnboardRadar(sc, seed=seed) if kind == "radar" else None
            options = FlyOptions(replan=kind == "radar", contact_source=radar,
                                 sighted=radar.seen_from if radar is not None else None)
            upload = UploadOptions(connect=vehicle.connect_url, timeout_s=60.0, state_dir=out / "backups")
            result = fly(path, upload, options, log, say=said.append, scenario=sc)
    except (GcsError, TimeoutError) as exc:
        row.outcome = f"refused: {str(exc)[:160]}"
        row.notes = said
        return row
    finally:
        log.close()
        (out / "notes.txt").write_text("\n".join(said) + "\n", encoding="utf-8")
    f = result.flight
    row.outcome = "flown" if result.complete else f"not complete ({f.stuck or 'timeout'})"
    row.notes = said
    truth = [o.polygon for o in sc.problem.obstacles]
    track = list(f.track)
    row.clearance_m = clearance(track, truth)
    if len(track) > 1:
        row.entries = sum(1 for poly in truth if LineString(track).intersects(Polygon(poly)))
    missions, _ = result.run.converted[f.plans[0].uavs[f.uav_index].name]
    row.predicted_m = as_flown(f.plans[0], f.plans[0].uavs[f.uav_index].name, missions.mission).clearance_m
    auto = f.auto_time_s if f.auto_time_s is not None else -math.inf
    xt, on_plan_until = cross_track(track, f.track_times_s, f.plans, f.plan_times_s, f.uav_index, auto)
    if xt:
        row.xtrack_p95_m = float(sorted(xt)[int(0.95 * (len(xt) - 1))])
        row.xtrack_max_m = max(xt)
    target = sc.problem.uavs[0].target
    if kind not in ("search", "lawnmower") and target is not None:
        # ArduPlane passes a waypoint within WP_RADIUS and then circles it at its loiter radius
        row.goal = result.complete and nearest_pass(track, target) <= GOAL_REACHED_M
    if sc.search is not None and len(track) > 1:
        area = sc.search.area
        row.coverage = footprint(track, sc.search.camera_range).intersection(area).area / area.area
    row.latencies_s = [r.latency_s for r in f.replans if r.status == "verified"]
    moving = [t for (t, v) in zip(f.track_times_s, f.speeds, strict=True) if v > 1.0 and t >= auto]
    if moving and on_plan_until is not None and result.complete:
        row.flown_s = on_plan_until - moving[0]
    row.planned_s = f.plans[0].uavs[f.uav_index].samples[-1].t
    return row


def fmt(v: float | None, digits: int = 1) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}"


def report(rows: list[Row]) -> None:
    print(f"{'kind':7} {'seed':>4} {'wind':>14} {'start':9} {'in':>3} {'clear':>6} {'pred':>6} {'xt95':>5} "
          f"{'xtmax':>5} {'goal':>5} {'cover':>6} {'lat p50':>7} {'flown/plan':>10}  outcome")
    for r in rows:
        lat = fmt(statistics.median(r.latencies_s), 2) if r.latencies_s else "-"
        ratio = fmt(r.flown_s / r.planned_s, 2) if r.planned_s and math.isfinite(r.flown_s) else "-"
        goal = "-" if r.goal is None else ("yes" if r.goal else "NO")
        cover = "-" if r.coverage is None else f"{100 * r.coverage:.1f}%"
        print(f"{r.kind:7} {r.seed:4d} {r.wind:>14} {r.start:9} {r.entries:3d} {fmt(r.clearance_m):>6} "
              f"{fmt(r.predicted_m):>6} {fmt(r.xtrack_p95_m):>5} {fmt(r.xtrack_max_m):>5} {goal:>5} "
              f"{cover:>6} {lat:>7} {ratio:>10}  {r.outcome}")
    flown = [r for r in rows if r.outcome == "flown"]
    lats = sorted(x for r in rows for x in r.latencies_s)
    xts = [r.xtrack_p95_m for r in flown if math.isfinite(r.xtrack_p95_m)]
    covers = [r.coverage for r in flown if r.coverage is not None]
    goals = [r.goal for r in flown if r.goal is not None]
    print(f"\n{len(rows)} fields, {len(flown)} flown to the end; entries into true obstacles: "
          f"{sum(r.entries for r in rows)} (in {sum(r.entries > 0 for r in rows)} flights); "
          f"smallest clearance {fmt(min((r.clearance_m for r in flown), default=math.inf))} m")
    if xts:
        print(f"cross-track p95 per flight: median {statistics.median(xts):.1f} m, worst {max(xts):.1f} m")
    if goals:
        print(f"goals reached: {sum(goals)} of {len(goals)}")
    if covers:
        print(f"search coverage as flown: worst {100 * min(covers):.2f} %, "
              f"{sum(c >= 0.995 for c in covers)} of {len(covers)} at >= 99.5 %")
    if lats:
        p95 = lats[min(len(lats) - 1, int(0.95 * len(lats)))]
        print(f"re-plan latency, contact to verified mission: p50 {statistics.median(lats):.2f} s, "
              f"p95 {p95:.2f} s ({len(lats)} re-plans)")
    ratios = [r.flown_s / r.planned_s for r in flown if math.isfinite(r.flown_s) and r.planned_s]
    if ratios:
        print(f"flown time / planned time: median {statistics.median(ratios):.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fields", type=int, default=3, help="seeds per kind and condition")
    ap.add_argument("--kinds", default="known,radar,search")
    ap.add_argument("--speedup", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1, help="first seed")
    ap.add_argument("--wind", action="append", default=None, help="SPEED/FROM_DEG; repeat; 0 is calm")
    ap.add_argument("--airborne", action="store_true", help="also fly each field from the air")
    ap.add_argument("--starts", default=None, help="ground,air: which starts to fly (default ground)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--radar-range", type=float, default=400.0,
                    help="m the radar sees (short: contacts come later than a re-plan takes)")
    args = ap.parse_args(argv)
    winds = [Wind.parse(w) for w in (args.wind or ["0"])]
    names = args.starts.split(",") if args.starts else (["ground", "air"] if args.airborne else ["ground"])
    starts = [name == "air" for name in names]
    out = args.out or Path(tempfile.mkdtemp(prefix="real-flight-"))
    rows: list[Row] = []
    for wind in winds:
        for airborne in starts:
            for kind in args.kinds.split(","):
                for seed in range(args.seed, args.seed + args.fields):
                    t0 = time.monotonic()
                    name = f"{kind}_s{seed}_w{wind.speed:g}-{wind.from_deg:g}_{'air' if airborne else 'gnd'}"
                    row = fly_one(kind, seed, wind=wind, airborne=airborne, speedup=args.speedup,
                                  out=out / name, radar_range=args.radar_range)
                    rows.append(row)
                    print(f"# {name}: {row.outcome}, {row.entries} entries, clearance "
                          f"{fmt(row.clearance_m)} m, {time.monotonic() - t0:.0f} s wall",
                          file=sys.stderr, flush=True)
    print(f"ArduPlane 4.7 SITL at speed-up {args.speedup}, radar range {args.radar_range:g} m; "
          f"logs in {out}\n")
    report(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
