"""`gcs plan-and-upload`, `gcs fly` and `gcs demo`: what the operator runs to fly a plan.

Thin: parse, call gcs.pipeline / gcs.fly_pipeline / gcs.demo, print. Exit status 0 only when
everything claimed was verified on the vehicle (and, for fly, the plan was flown to its end).

Each vehicle gets what `gcs export` writes for its UAV: the mission, the geofence (known obstacles
excluded, the scenario's bounds or a search plan's rectangle included) and every base as a rally
point. A scenario with several UAVs uploads each to its own [[uav]] connect; UAVs that would share
one vehicle are refused unless --uav picks the one it flies.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs.commands.argtypes import SECONDS, add_transfer_timing, non_negative, positive
from gcs.commands.flight_status import FlightStatus
from gcs.contacts import Policy
from gcs.errors import GcsError
from gcs.flight import EventLog, ReplanSettings, ReplanStatus
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, UploadRun, plan_and_upload
from gcs.read_and_plan import with_scenario_area
from gcs.transfer.base import TransferConfig
from planning.launch import launch_lines


def _default_state_dir() -> Path:
    from gcs.commands.transfer import default_state_dir

    return default_state_dir()


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML (each [[uav]] may name its own connect and sysid)")
    p.add_argument("--connect", metavar="URL",
                   help="vehicle for UAVs without their own connect: tcp:HOST:PORT, udpin:HOST:PORT, ...")
    p.add_argument("--uav", metavar="NAME",
                   help="only this UAV's mission, to its own connect or else --connect; needed when "
                        "several UAVs would share one vehicle")
    p.add_argument("--fence-margin", type=non_negative("metres"), default=100.0, metavar="M",
                   help="a search plan's inclusion fence lies M metres outside its area and paths "
                        "(default 100, as gcs export)")
    p.add_argument("--connect-timeout", type=SECONDS, default=10.0, metavar="S",
                   help="seconds to wait for each vehicle's heartbeat")
    p.add_argument("--signing-key", metavar="PASSPHRASE", help="MAVLink 2 signing passphrase")
    p.add_argument("--time-limit", type=SECONDS, metavar="S", help="solver time for the a-priori plan")
    p.add_argument("--takeoff-alt", type=positive("metres above home"), metavar="M",
                   help="NAV_TAKEOFF altitude (default: mission's)")
    p.add_argument("--state-dir", default=None, help="where mission backups are kept")
    p.add_argument("--out", metavar="plan.json", help="also write the plan")
    p.add_argument("--plot", metavar="plan.png", help="also draw the uploaded plan as a PNG")
    add_transfer_timing(p, "transfer: ")


def _transfer(args: argparse.Namespace) -> TransferConfig:
    try:
        return TransferConfig(timeout_s=args.timeout_ms / 1000, item_timeout_s=args.item_timeout_ms / 1000,
                              retries=args.retries, deadline_s=args.deadline)
    except ValueError as exc:
        raise GcsError(f"Bad transfer settings: {exc}.") from None


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def _print_upload(run: UploadRun) -> None:
    p = run.plan
    gap = "" if p.mip_gap is None else f", gap {100 * p.mip_gap:.1f} %"
    print(f"Plan: {p.status}{gap}, objective {p.objective:.3f}, solved in {p.solve_time_s:.2f} s, safe.")
    for line in launch_lines(p, only={o.target.name for o in run.outcomes}):
        print(f"{line}.")
    for o in run.outcomes:
        c = o.counts
        print(f"{o.target.name} ({o.target.connect}): uploaded and verified {c.get('mission', 0)} mission, "
              f"{c.get('fence', 0)} fence and {c.get('rally', 0)} rally items in {o.seconds:.2f} s.")


def _upload_options(args: argparse.Namespace) -> UploadOptions:
    return UploadOptions(connect=args.connect, timeout_s=args.connect_timeout,
                         state_dir=Path(args.state_dir) if args.state_dir else _default_state_dir(),
                         signing_key=args.signing_key, transfer=_transfer(args), uav=args.uav,
                         fence_margin_m=args.fence_margin, takeoff_alt=args.takeoff_alt)


def cmd_plan_and_upload(args: argparse.Namespace) -> int:
    run = plan_and_upload(args.scenario, _upload_options(args), time_limit=args.time_limit, say=_say)
    try:
        _print_upload(run)
        if args.out:
            Path(args.out).write_text(run.plan.to_json(), encoding="utf-8")
            print(f"Plan written to {args.out}.")
        if args.plot:
            from planning.plot import render_plan  # matplotlib is slow to import; only when asked

            render_plan(run.plan, args.plot, problem=run.scenario.problem)
            print(f"Picture written to {args.plot}.")
    finally:
        run.close()
    return 0


def _fly_options(args: argparse.Namespace) -> FlyOptions:
    for name in ("contact_size", "margin", "move_threshold", "replan_time_limit", "arm_wait"):
        if getattr(args, name) is not None and getattr(args, name) < 0:
            raise GcsError(f"--{name.replace('_', '-')} must not be negative.")
    return FlyOptions(
        replan=args.replan, arm=args.arm, arm_wait_s=args.arm_wait, policy=Policy(args.policy),
        settings=ReplanSettings(contact_half_size=args.contact_size, margin=args.margin),
        move_threshold_m=args.move_threshold, replan_time_limit=args.replan_time_limit,
        fallback=not args.no_fallback,
        radar_udp=args.radar_udp, radar_wait_s=args.radar_wait, timeout_s=args.timeout,
    )


def cmd_fly(args: argparse.Namespace) -> int:
    log = EventLog(args.log)
    status = FlightStatus()
    try:
        result = fly(args.scenario, _upload_options(args), _fly_options(args), log,
                     time_limit=args.time_limit, status=status, say=_say)
    finally:
        status.done()
        log.close()
    _print_upload(result.run)
    f = result.flight
    for r in f.replans:
        print(f"Re-plan for {r.contact.id} at ({r.contact.x:.0f}, {r.contact.y:.0f}): {r.status}, "
              f"latency {r.latency_s:.2f} s. {r.message}")
    for e in f.log.events:
        if e["type"] in ("hold", "stuck"):
            print(f"{e['type'].capitalize()}: {e['message']}.")
    if args.out:  # the last verified plan, exportable with the fence and rally points it flew with
        last = with_scenario_area(f.plan, result.run.scenario.problem)
        Path(args.out).write_text(last.to_json(), encoding="utf-8")
    if args.plot:
        from planning.plot import render_plan

        render_plan(f.plan, args.plot, problem=result.run.scenario.problem)
        print(f"Picture of the last verified plan written to {args.plot}.")
    if f.stuck is not None:
        raise GcsError(f"The flight stopped short of its goal: {f.stuck}.")
    if not result.complete:
        raise GcsError(f"The flight did not reach the end of its plan within the timeout "
                       f"(last item {f.current_seq}); the vehicle holds its last verified mission.")
    ok = sum(r.status == ReplanStatus.VERIFIED for r in f.replans)
    print(f"Flight complete in {result.wall_s:.1f} s: {len(f.contacts)} contacts, {ok} of {len(f.replans)} "
          "re-plans verified on the vehicle.")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from gcs.demo import run_demo, summary

    status = FlightStatus()
    try:
        result = run_demo(out_dir=Path(args.out_dir) if args.out_dir else None, speedup=args.speedup,
                          options=FlyOptions(policy=Policy(args.policy)), status=status,
                          arduplane=args.arduplane)
    finally:
        status.done()
    print(summary(result))
    return 0 if result.flight.complete and result.min_clearance_m > 0 else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("plan-and-upload", help="plan, check and upload mission, fence and rally")
    _common(p)
    p.set_defaults(func=cmd_plan_and_upload)

    p = sub.add_parser("fly", help="plan-and-upload, arm, fly in AUTO and re-plan on radar contacts")
    _common(p)
    p.add_argument("--replan", action="store_true", help="re-plan when a contact conflicts with the path")
    p.add_argument("--arm", action="store_true", help="arm and switch to AUTO after the upload")
    p.add_argument("--arm-wait", type=float, default=30.0, metavar="S",
                   help="with --arm: keep asking for S seconds while the vehicle refuses (pre-arm checks "
                        "after boot); 0 gives up at the first refusal")
    p.add_argument("--log", metavar="FILE", help="JSON lines: plan, uploads, modes, progress, re-plans")
    p.add_argument("--policy", choices=[x.value for x in Policy], default="remember",
                   help="remember contacts for the whole flight, or treat each sighting as fresh")
    p.add_argument("--contact-size", type=float, default=50.0, metavar="M",
                   help="half size assumed for a contact that reports no size (thesis: 50)")
    p.add_argument("--margin", type=float, default=ReplanSettings().margin, metavar="M",
                   help="safety margin added to contacts (default %(default)s m)")
    p.add_argument("--move-threshold", type=float, default=20.0, metavar="M",
                   help="a remembered contact that moves this far counts as new")
    p.add_argument("--replan-time-limit", type=float, default=0.4, metavar="S",
                   help="solver time for the first MILP re-plan (the fallback ladder follows)")
    p.add_argument("--no-fallback", action="store_true",
                   help="after a failed re-plan only hold (no full-bank MILP or detour rungs)")
    p.add_argument("--radar-udp", metavar="udpin:HOST:PORT", help="also take JSON-line contacts from here")
    p.add_argument("--radar-wait", type=non_negative("seconds"), default=1.0, metavar="S",
                   help="seconds to listen on --radar-udp before planning: contacts heard are planned round "
                        "(default 1)")
    p.add_argument("--timeout", type=SECONDS, metavar="S", help="give up on the flight after this long")
    p.set_defaults(func=cmd_fly)

    p = sub.add_parser("demo", help="fly the thesis's radar re-planning case (fig. 4.10) in the simulator")
    p.add_argument("--speedup", type=positive("times real time"), default=3.0,
                   help="simulated seconds per wall second")
    p.add_argument("--out-dir", help="where logs and the PNG go (default: a new temporary folder)")
    p.add_argument("--policy", choices=[x.value for x in Policy], default="remember")
    p.add_argument("--arduplane", nargs="?", const="", default=None, metavar="PATH",
                   help="fly ArduPilot's ArduPlane SITL binary at PATH (alone: $GCS_ARDUPLANE) instead "
                        "of the simulator; the simulator's radar is swept from its reported position")
    p.set_defaults(func=cmd_demo)
