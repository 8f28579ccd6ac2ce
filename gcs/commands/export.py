"""`gcs export SCENARIO.toml|plan.json --format plan|waypoints|geojson|kml --out FILE [--uav NAME]`.

A scenario is planned first (and refused unless the plan is feasible and safe); a saved plan.json
is converted as it is, with the scenario's bounds, bases and waypoint tolerance that `gcs plan`
stored in it (same files as from the scenario); a .plan or .waypoints mission file is rewritten in
another format. What is written is what `gcs plan-and-upload` sends to a vehicle for the same plan.

`.plan` and `.waypoints` hold one vehicle's mission with its geofence and rally points (WPL writes
them to NAME.fence.waypoints / NAME.rally.waypoints beside the mission). A plan with several UAVs
gives one file per UAV, named after it (--out m.plan: m-uav1.plan, m-uav2.plan), unless --uav picks
one; every UAV gets the same fence and all bases as rally points, its own base first (the fence's
breach return point). GeoJSON and KML draw every UAV's path and mission, the obstacles, areas, fence
and rally points in one file.

The geofence: each known obstacle an exclusion polygon; the scenario's bounds an inclusion polygon,
or for a search plan (whose area cannot be the fence: the UAVs fly to it and turn outside it) a
4-corner inclusion rectangle around the search area, every path and base, --fence-margin metres out.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any

from gcs.commands.argtypes import SECONDS, positive
from gcs.errors import GcsError
from gcs.read_and_plan import plan_scenario, read_scenario
from missions.convert import (
    AUTOPILOTS,
    ENDS,
    ConversionError,
    ConvertedMission,
    ConvertOptions,
    Loiter,
)
from missions.formats import (
    SUFFIXES,
    MissionFileError,
    geojson,
    kml,
    qgc_plan,
    read_mission_file,
    write_mission_file,
    write_text_atomic,
)
from missions.items import MissionSet
from missions.vehicle_missions import FenceOptions, all_uav_missions, inclusion_area
from planning.plan import Plan
from planning.site import Home

Area = list[tuple[float, float]] | None
FORMATS = {"plan": ".plan", "waypoints": ".waypoints", "geojson": ".geojson", "kml": ".kml"}
_SUFFIX_FORMAT = {suffix: fmt for fmt, suffix in FORMATS.items()}


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("export", help="write a plan as a QGC .plan, .waypoints, GeoJSON or KML file",
                       description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", type=Path,
                   help="scenario TOML (planned first), plan.json, or a .plan/.waypoints mission file")
    p.add_argument("--format", choices=sorted(FORMATS), help="file format (default: from the --out suffix)")
    p.add_argument("--out", type=Path, required=True, help="file to write")
    p.add_argument("--uav", help="only this UAV's mission (default: every UAV; .plan/.waypoints then get one "
                                 "file per UAV, OUT-NAME.plan)")
    p.add_argument("--autopilot", choices=AUTOPILOTS, default="ardupilot",
                   help="ardupilot: home at seq 0 (default); px4: no home item")
    p.add_argument("--terrain", action="store_true",
                   help="altitudes above terrain (frame 11) instead of above home")
    p.add_argument("--altitude", type=positive("metres above home"), metavar="M",
                   help="mission altitude above home (default: the plan's)")
    p.add_argument("--takeoff-alt", type=positive("metres above home"), metavar="M",
                   help="NAV_TAKEOFF altitude (default: mission's)")
    p.add_argument("--end", choices=ENDS, default="auto",
                   help="after the last sample: auto (land at a base, else RTL), rtl, land, loiter, none")
    p.add_argument("--loiter-turns", type=int, metavar="N", help="loiter N turns at each visited waypoint")
    p.add_argument("--loiter-time", type=float, metavar="S", help="loiter S seconds at each visited waypoint")
    p.add_argument("--loiter-radius", type=int, default=60, metavar="M",
                   help="loiter radius in whole metres, negative counter-clockwise (default 60)")
    p.add_argument("--speed-change", type=float, default=2.0, metavar="M/S",
                   help="a DO_CHANGE_SPEED where the planned speed moves more than this (default 2)")
    p.add_argument("--no-thin", action="store_true", help="one waypoint per plan sample")
    p.add_argument("--max-deviation", type=float, default=5.0, metavar="M",
                   help="thinned path stays within M metres of the plan (default 5)")
    p.add_argument("--clearance", type=float, default=2.0, metavar="M",
                   help="thinned shortcuts keep M metres from every obstacle (default 2)")
    p.add_argument("--no-fence", action="store_true", help="no geofence and rally points")
    p.add_argument("--fence-margin", type=float, default=100.0, metavar="M",
                   help="a search plan's inclusion fence lies M metres outside its area and paths "
                        "(default 100)")
    p.add_argument("--time-limit", type=SECONDS, metavar="S",
                   help="solver time limit when planning a scenario")
    p.add_argument("--allow-unsafe", action="store_true",
                   help="export a plan that is not marked safe (for inspection only, never to fly)")
    p.set_defaults(func=run_export)


def _plan_only_options(args: argparse.Namespace) -> list[tuple[str, object, object]]:
    """(flag, given, default) of the options that only a plan-to-mission conversion uses."""
    return [("--altitude", args.altitude, None), ("--takeoff-alt", args.takeoff_alt, None),
            ("--terrain", args.terrain, False), ("--end", args.end, "auto"),
            ("--loiter-turns", args.loiter_turns, None), ("--loiter-time", args.loiter_time, None),
            ("--no-thin", args.no_thin, False), ("--uav", args.uav, None),
            ("--time-limit", args.time_limit, None)]


def run_export(args: argparse.Namespace) -> int:
    fmt = args.format or _SUFFIX_FORMAT.get(args.out.suffix.lower())
    if fmt is None:
        raise GcsError(f"cannot tell the format from {args.out.name}; give --format "
                       f"({', '.join(sorted(FORMATS))}).")
    if fmt in ("plan", "waypoints") and args.out.suffix.lower() != FORMATS[fmt]:
        raise GcsError(f"a {fmt} file must be named *{FORMATS[fmt]} (other tools go by the suffix), "
                       f"not {args.out.name}.")
    if args.source.suffix.lower() in SUFFIXES:
        ignored = [flag for flag, value, default in _plan_only_options(args) if value != default]
        if ignored:
            raise GcsError(f"{', '.join(ignored)} shape a mission made from a plan; {args.source.name} is a "
                           "mission file already, converted as it is. Nothing was written; leave "
                           f"{'them' if len(ignored) > 1 else 'it'} out, or export the plan or scenario.")
        return _convert_file(args.source, args.out, fmt)
    plan = _load(args)
    _check_plan(plan, args.allow_unsafe)
    if args.loiter_turns and args.loiter_time:
        raise GcsError("give --loiter-turns or --loiter-time, not both.")
    try:
        loiter = None
        if args.loiter_turns:
            loiter = Loiter(kind="turns", turns=args.loiter_turns, radius_m=args.loiter_radius)
        elif args.loiter_time:
            loiter = Loiter(kind="time", time_s=args.loiter_time, radius_m=args.loiter_radius)
        options = ConvertOptions(
            autopilot=args.autopilot, terrain=args.terrain, altitude_m=args.altitude, end=args.end,
            takeoff_altitude_m=args.takeoff_alt, thin=not args.no_thin, speed_change_m_s=args.speed_change,
            max_deviation_m=args.max_deviation, clearance_m=args.clearance, loiter_at_visits=loiter)
        fence = FenceOptions(enabled=not args.no_fence, margin_m=args.fence_margin)
        built = all_uav_missions(plan, None if args.uav is None else [args.uav], options, fence=fence,
                                 drawing=fmt in ("geojson", "kml"))
        area = inclusion_area(plan, margin_m=args.fence_margin) if fence.enabled else (
            list(plan.bounds.corners()) if plan.bounds is not None else None)
    except ConversionError as exc:
        raise GcsError(f"the plan cannot become a mission: {exc}.") from exc
    for name, m in built.items():
        if m.note:
            print(f"{name}: {m.note}", file=sys.stderr)
    converted = {name: m.converted for name, m in built.items()}
    extra = {name: m.fence_and_rally for name, m in built.items()}
    written = _write(fmt, args.out, plan, converted, extra, area, args.autopilot)
    for name, m in converted.items():
        print(f"{name}: {len(m.items)} mission items from {len(plan.uavs[_index(plan, name)].samples)} plan "
              f"samples ({len(m.kept_samples)} waypoints kept), {len(extra[name].fence)} fence and "
              f"{len(extra[name].rally)} rally items", file=sys.stderr)
    print(" ".join(str(p) for p in written))
    return 0


def per_uav_path(out: Path, uav: str) -> Path:
    """m.plan -> m-NAME.plan (characters a file name should not hold become _)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", uav).strip(".") or "uav"
    return out.with_name(f"{out.stem}-{safe}{out.suffix}")


def _convert_file(source: Path, out: Path, fmt: str) -> int:
    """An existing mission file in another format (e.g. .waypoints -> .plan, or onto a map)."""
    try:
        ms = read_mission_file(source)
        home = _home_of(source, ms)
        firmware = 3  # a .waypoints file is ArduPilot's, home on line 0
        if source.suffix.lower() == ".plan":
            document = qgc_plan.parse_document(source.read_text(encoding="utf-8"))
            firmware = document.firmware_type
            if fmt == "waypoints":  # line 0 of a WPL file is home: a PX4 plan gets its planned home there
                ms, note = qgc_plan.for_autopilot(document, "ardupilot")
                if note:
                    print(f"{source.name}: {note}.", file=sys.stderr)
        if fmt in ("plan", "waypoints"):
            options: dict[str, Any] = {}
            if fmt == "plan":
                options = {"home": (home.lat, home.lon, home.alt), "firmware_type": firmware}
            written = write_mission_file(out, ms, **options)
        else:
            view = {"home": home, "missions": {source.stem: ms}}
            write_text_atomic(out, geojson.dump(**view) if fmt == "geojson" else kml.dump(**view))
            written = [out]
    except MissionFileError as exc:
        raise GcsError(f"{exc}.") from exc
    except OSError as exc:
        raise GcsError(f"cannot read or write a mission file: {exc.strerror} ({exc.filename}).") from exc
    except ValueError as exc:
        raise GcsError(f"{source.name} cannot be written as {fmt}: {exc}.") from exc
    print(" ".join(str(p) for p in written))
    return 0


def _home_of(source: Path, ms: MissionSet) -> Home:
    if source.suffix.lower() == ".plan":
        doc = qgc_plan.parse_document(source.read_text(encoding="utf-8"))
        if doc.home is not None:
            return Home(lat=doc.home[0], lon=doc.home[1], alt=doc.home[2])
    if not ms.mission:
        raise GcsError(f"{source.name} has no mission items to take a home position from.")
    first = ms.mission[0]  # ArduPilot's home line
    return Home(lat=first.lat_deg, lon=first.lon_deg, alt=first.z)


def _load(args: argparse.Namespace) -> Plan:
    """A scenario planned as `gcs plan` would (same loader, same choice of planner), or a plan.json;
    either way the plan carries the scenario's bounds, bases and tolerance when they are known."""
    source: Path = args.source
    if source.suffix.lower() == ".toml":
        scenario = read_scenario(source)
        print(f"planning {source.name} ...", file=sys.stderr)
        return plan_scenario(scenario, time_limit=args.time_limit)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise GcsError(f"cannot read {source}: {exc.strerror}.") from exc
    try:
        return Plan.from_json(text)
    except KeyError as exc:
        raise GcsError(f"{source} is not a plan.json: it has no {exc.args[0]!r} field.") from exc
    except (ValueError, TypeError) as exc:
        raise GcsError(f"{source} is not a plan.json: {str(exc).rstrip('.')}.") from exc


def _check_plan(plan: Plan, allow_unsafe: bool) -> None:
    if not plan.status.usable:
        reason = plan.extra.get("infeasible_reason")
        raise GcsError(f"the plan has no path to fly (status {plan.status}"
                       f"{': ' + str(reason) if reason else ''}).")
    if not plan.safe and not allow_unsafe:
        raise GcsError(f"the plan is not marked safe ({plan.extra.get('safety', 'never checked')}); "
                       "it must not be flown. Re-plan, or pass --allow-unsafe to look at it anyway.")


def _write(fmt: str, out: Path, plan: Plan, converted: dict[str, ConvertedMission],
           extra: dict[str, MissionSet], area: Area, autopilot: str) -> list[Path]:
    search_area = plan.extra.get("search_area")
    try:
        if fmt in ("plan", "waypoints"):
            targets = {name: out if len(converted) == 1 else per_uav_path(out, name) for name in converted}
            if len(set(targets.values())) != len(targets):
                raise GcsError("two UAV names give the same file name; rename them, or export each with "
                               "--uav.")
            options: dict[str, Any] = {}
            if fmt == "plan":
                options = {"firmware_type": 3 if autopilot == "ardupilot" else 12,
                           "home": (plan.home.lat, plan.home.lon, plan.home.alt),
                           "cruise_speed_m_s": _cruise_speed(plan)}
            written: list[Path] = []
            try:
                for name, m in converted.items():
                    written += write_mission_file(targets[name], m.mission_set(extra[name]), **options)
            except BaseException:
                for path in written:  # one UAV's files without the others' is not an export
                    path.unlink(missing_ok=True)
                raise
            return written
        view: dict[str, Any] = {
            "home": plan.home, "plan": plan,
            # fence and rally are the plan's, not one UAV's: drawn once, with the first mission
            "missions": {name: m.mission_set(extra[name] if k == 0 else None) for k, (name, m) in
                         enumerate(converted.items())},
            "sample_maps": {name: m.sample_of_seq for name, m in converted.items()},
            "search_area": [tuple(p) for p in search_area] if search_area else area,
        }
        text = geojson.dump(**view) if fmt == "geojson" else kml.dump(**view)
        write_text_atomic(out, text)
        return [out]
    except OSError as exc:
        raise GcsError(f"cannot write {out}: {exc.strerror}.") from exc
    except ValueError as exc:
        raise GcsError(f"the mission cannot be written as {fmt}: {exc}.") from exc


def _cruise_speed(plan: Plan) -> float | None:
    """Median airborne planned speed: what QGC shows as the plan's cruise speed."""
    speeds = sorted(math.hypot(s.vx, s.vy) for u in plan.uavs for s in u.samples)
    airborne = [v for v in speeds if v >= 1.0]
    return round(airborne[len(airborne) // 2], 1) if airborne else None


def _index(plan: Plan, name: str) -> int:
    return [u.name for u in plan.uavs].index(name)
