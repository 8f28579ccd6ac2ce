"""`gcs demo`: the thesis's figure 4.10 case flown end to end against the simulated autopilot.

The simulator runs in-process on a free loopback port with the bundled scenario as its world (so
its radar sees the obstacles the planner is not told about); the ground station plans, uploads,
arms, flies it at a speed-up and re-plans on each radar contact in the way. The result is a
summary and a PNG like figure 4.11: planned, re-planned and flown paths, obstacles, and where
each contact was made.

With `arduplane` (`gcs demo --arduplane [PATH]`) the vehicle is ArduPilot's own ArduPlane SITL
instead, standing at the scenario's home pointed at the goal. It has no radar, so the simulator's
radar model is swept from the position the vehicle reports (OnboardRadar), and the flown track
is the vehicle's own telemetry.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from shapely.geometry import LineString, Point, Polygon

from gcs.arduplane_sitl import arduplane_sitl, find_binary
from gcs.contacts import Contact
from gcs.flight import EventLog, LiveFlight, ReplanSettings, ReplanStatus
from gcs.fly_pipeline import FlightResult, FlyOptions, fly
from gcs.pipeline import UploadOptions, load
from gcs.transfer.base import TransferConfig
from planning.plot import Contact as PlotContact
from planning.plot import render_plan
from planning.radar_spec import RadarSpec
from planning.scenario_spec import ScenarioSpec
from sitl import Sitl, SitlConfig
from sitl.radar import Radar

DEMO_SCENARIO = "demo_fig4_10.toml"
DEMO_SPEEDUP = 3.0
DEMO_TAKEOFF_ALT_M = 10.0
# The figure 4.10 goal lies 7 m from an obstacle: a wider margin than this would swallow it.
DEMO_MARGIN_M = 5.0


@dataclass(kw_only=True)
class DemoResult:
    flight: FlightResult
    out_dir: Path
    png: Path
    flight_log: Path
    sitl_log: Path | None  # the simulator's truth; None on a real autopilot
    true_track: list[tuple[float, float]]  # until the goal was reached: the simulator's truth, or
    # on a real autopilot the position it reported
    vehicle: str = "the simulator"
    min_clearance_m: float  # of the true track from every true obstacle (negative: inside one)
    goal_miss_m: float  # closest the true track came to the goal


def bundled_scenario() -> Path:
    return Path(str(resources.files("gcs.data").joinpath(DEMO_SCENARIO)))


def true_track(sitl_log: Path, until_s: float | None = None) -> list[tuple[float, float]]:
    """The simulator's true positions (local metres) from its JSON-lines log."""
    track = []
    for line in sitl_log.read_text(encoding="utf-8").splitlines():
        rec = json.loads(line)
        if rec.get("type") == "state" and "x" in rec and (until_s is None or rec["t"] <= until_s):
            track.append((float(rec["x"]), float(rec["y"])))
    return track


def goal_time(sitl_log: Path, seq: int) -> float | None:
    """Simulated time the vehicle itself logged reaching item `seq` of the mission it was last
    given (or completing that mission); None if it never did."""
    records = [json.loads(line) for line in sitl_log.read_text(encoding="utf-8").splitlines()]
    events = [r for r in records if r.get("type") == "event"]
    stored = [i for i, r in enumerate(events)
              if r.get("event") == "mission_stored" and r.get("mission_type") == 0]
    start = stored[-1] if stored else 0
    for r in events[start:]:
        if (r.get("event") == "item_reached" and r.get("seq") == seq) or r.get("event") == "mission_complete":
            return float(r["t"])
    return None


def nearest_pass(track: list[tuple[float, float]], point: tuple[float, float]) -> float:
    """How close the track, as a polyline, came to `point`. The simulator logs its state once a
    simulated second, 20 m apart at cruise, so the nearest logged sample alone overstates a miss
    by up to several metres."""
    if not track:
        return math.inf
    line = LineString(track) if len(track) > 1 else Point(track[0])
    return float(line.distance(Point(point)))


def clearance(track: list[tuple[float, float]], polygons: list[tuple[tuple[float, float], ...]]) -> float:
    """Smallest signed distance of the track (as a polyline) to the polygons; negative inside."""
    if not track or not polygons:
        return math.inf
    line = LineString(track) if len(track) > 1 else Point(track[0])
    worst = math.inf
    for poly in polygons:
        p = Polygon(poly)
        if line.intersects(p):
            depth = max(p.exterior.distance(Point(q)) for q in track if p.contains(Point(q))) \
                if any(p.contains(Point(q)) for q in track) else 0.0
            worst = min(worst, -depth)
        else:
            worst = min(worst, line.distance(p))
    return worst


class OnboardRadar:
    """The simulator's radar model (sitl/radar.py) swept from where the vehicle reports it is, at
    the world's rate in vehicle time: for an autopilot that has no radar of its own."""

    def __init__(self, scenario: ScenarioSpec, seed: int = 0) -> None:
        self.radar = Radar.from_problem(scenario.problem, scenario.radar or RadarSpec(), seed=seed)

    def __call__(self, f: LiveFlight) -> list[Contact]:
        if f.pose is None or not self.radar.due(f.vehicle_now()):
            return []
        return self._sweep(f.pose.x, f.pose.y, f.clock())

    def seen_from(self, at: tuple[float, float]) -> list[Contact]:
        """One sweep from `at` (before the flight: FlyOptions.sighted)."""
        return self._sweep(at[0], at[1], 0.0)

    def _sweep(self, x: float, y: float, t: float) -> list[Contact]:
        return [Contact(id=f"radar:{ob.index}", x=cx, y=cy, t=t, source="radar", half_size=ob.half_extent)
                for ob, _distance, (cx, cy) in self.radar.sweep(x, y)]


def run_demo(*, out_dir: Path | None = None, speedup: float = DEMO_SPEEDUP, scenario: Path | None = None,
             options: FlyOptions | None = None, loss: float = 0.0, seed: int = 1,
             status: Any = None, transfer: TransferConfig | None = None,
             arduplane: Path | str | None = None) -> DemoResult:
    """`arduplane`: fly ArduPilot's ArduPlane SITL at that path ("" : $GCS_ARDUPLANE) instead of
    the simulator (`loss` is then unused; `seed` still seeds the radar model)."""
    scenario = scenario or bundled_scenario()
    options = options or FlyOptions()
    if options.settings.margin == ReplanSettings().margin:  # not chosen by the caller
        options = replace(options, settings=replace(options.settings, margin=DEMO_MARGIN_M))
    exe = find_binary(arduplane or None) if arduplane is not None else None
    out = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="gcs-demo-"))
    out.mkdir(parents=True, exist_ok=True)
    sitl_log, flight_log = out / "sitl.jsonl", out / "flight.jsonl"
    sc = load(scenario)
    log = EventLog(flight_log)
    try:
        with _vehicle(exe, scenario, sc, out, speedup=speedup, loss=loss, seed=seed,
                      sitl_log=sitl_log) as (url, connect_s):
            if exe is not None:
                radar = OnboardRadar(sc, seed=seed)
                options = replace(options, contact_source=radar, sighted=radar.seen_from)
            upload = UploadOptions(connect=url, timeout_s=connect_s, state_dir=out / "backups",
                                   takeoff_alt=DEMO_TAKEOFF_ALT_M, transfer=transfer)
            result = fly(scenario, upload, options, log, status=status, scenario=sc)
    finally:
        log.close()
    f = result.flight
    if exe is None:
        # After its last planned item the vehicle does what the mission's end says (RTL), which no
        # plan covers: judge the flight up to the goal (plus one state record).
        until = goal_time(sitl_log, max(f.index_map)) if f.complete else None
        track = true_track(sitl_log, until)
    else:
        track = list(f.track)  # the follow loop ends when the plan is flown
    truth = [o.polygon for o in sc.problem.obstacles]
    goal = sc.problem.uavs[0].target or (0.0, 0.0)
    miss = nearest_pass(track, goal)
    png = out / "demo.png"
    _plot(result, sc.problem, track, png)
    return DemoResult(flight=result, out_dir=out, png=png, flight_log=flight_log,
                      sitl_log=sitl_log if exe is None else None, true_track=track,
                      min_clearance_m=clearance(track, truth), goal_miss_m=miss,
                      vehicle="the simulator" if exe is None else "real ArduPlane SITL")


@contextmanager
def _vehicle(exe: Path | None, scenario: Path, sc: ScenarioSpec, out: Path, *, speedup: float,
             loss: float, seed: int, sitl_log: Path) -> Iterator[tuple[str, float]]:
    """(connect URL, seconds to wait for its heartbeat) of the simulator with `scenario` as its
    world, or of ArduPlane SITL at `exe`, on the runway at home: along the scenario's [home]
    heading, else pointed at the goal."""
    goal = sc.problem.uavs[0].target or (1.0, 0.0)
    heading = sc.problem.home.heading  # a plane takes off the way it points: its runway
    if heading is None:
        heading = math.degrees(math.atan2(goal[1], goal[0])) % 360.0
    if exe is None:
        config = SitlConfig(listen="tcpin:127.0.0.1:0", world=str(scenario), log=str(sitl_log),
                            speedup=speedup, loss=loss, seed=seed, boot_no_space_s=0.0, heading_deg=heading)
        with Sitl(config) as sim:
            yield sim.connect_url, 10.0
        return
    home = sc.problem.home
    with arduplane_sitl(exe, out / "arduplane", home=(home.lat, home.lon, home.alt, heading),
                        speedup=max(1, round(speedup))) as ap:
        yield ap.connect_url, 60.0  # a real autopilot boots slower


def _plot(result: FlightResult, problem: Any, track: list[tuple[float, float]], png: Path) -> None:
    f: LiveFlight = result.flight
    first = f.plans[0]
    contacts = [PlotContact(at=where, obstacle=c.position, label=c.id) for c, where in f.contacts]
    render_plan(first, png, flown=track, contacts=contacts, replans=f.plans[1:],
                unknown_obstacles=[o.polygon for o in problem.obstacles if not o.known],
                waypoints=[w.at for w in problem.waypoints], v_max=problem.vehicle.v_max,
                v_min=problem.vehicle.v_min, f_max=problem.vehicle.f_max,
                title="Radar re-planning (thesis fig. 4.10/4.11): planned, re-planned and flown")


def summary(d: DemoResult) -> str:
    f = d.flight.flight
    done = "goal reached" if d.flight.complete else "NOT complete"
    inside = "clear" if d.min_clearance_m > 0 else "INSIDE AN OBSTACLE"
    lines = [
        f"Flew the thesis figure 4.10 case on {d.vehicle} ({done}, {d.flight.wall_s:.1f} s wall).",
        f"A-priori plan: {f.plans[0].status}, solved in {f.plans[0].solve_time_s:.2f} s.",
        f"Radar contacts: {len(f.contacts)}; re-plans: {len(f.replans)} "
        f"({sum(r.status == ReplanStatus.VERIFIED for r in f.replans)} verified on the vehicle).",
    ]
    for r in f.replans:
        lines.append(f"  contact {r.contact.id} at ({r.contact.x:.0f}, {r.contact.y:.0f}) seen from "
                     f"({r.vehicle_at[0]:.0f}, {r.vehicle_at[1]:.0f}): {r.status} ({r.rung}"
                     f"{', from a hold' if r.resume else ''}), "
                     f"latency {r.latency_s:.2f} s "
                     f"(planning {r.plan_time_s:.2f} s)")
    for e in f.log.events:
        if e["type"] in ("hold", "stuck"):
            lines.append(f"  {e['type']}: {e['message']}")
    lines += [
        f"{'True' if d.sitl_log else 'Reported'} track: closest approach to any obstacle "
        f"{d.min_clearance_m:.1f} m ({inside}); goal missed by {d.goal_miss_m:.1f} m.",
        f"Logs: {d.flight_log} (flight), "
        + (f"{d.sitl_log} (simulator truth)." if d.sitl_log else f"{d.out_dir / 'arduplane'} (ArduPlane)."),
        f"Picture: {d.png}",
    ]
    return "\n".join(lines)
