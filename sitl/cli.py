"""`gcs sitl`: run the simulated autopilot until Ctrl-C (also `python -m sitl`)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from sitl.config import SitlConfig
from sitl.sim import Sitl, SitlCrashed


class _CliError(Exception):
    pass


def _home(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"--home must be LAT,LON,ALT (three numbers), not {text!r}")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--home must be LAT,LON,ALT (three numbers), not {text!r}") from exc
    return lat, lon, alt


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", default="tcpin:127.0.0.1:5760", help="tcpin:HOST:PORT or udpin:HOST:PORT")
    p.add_argument("--sysid", type=int, default=1, help="the vehicle's MAVLink system id")
    p.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot",
                   help="whose mission protocol and heartbeat to simulate (ArduPlane or PX4)")
    p.add_argument("--home", type=_home, default=None, help="LAT,LON,ALT (deg, deg, m AMSL)")
    p.add_argument("--heading", type=float, default=None, metavar="DEG",
                   help="where the plane points on the ground, degrees true (it takes off that way; "
                   "default 0, or the world's [home] heading)")
    p.add_argument("--loss", type=float, default=0.0, help="probability a packet is lost, each way")
    p.add_argument("--duplicate", type=float, default=0.0, help="probability a packet is duplicated")
    p.add_argument("--reorder", type=float, default=0.0, help="probability a packet is delayed past others")
    p.add_argument("--latency", type=float, default=0.0, metavar="MS", help="one-way latency in ms")
    p.add_argument(
        "--bandwidth",
        type=float,
        default=None,
        metavar="BYTES_PER_S",
        help="radio throughput each way (a SiK radio at 57600 baud: about 5700)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the link faults and radar noise")
    p.add_argument("--write-mode", choices=("in-place", "atomic"), default=None,
                   help="in-place: each uploaded item overwrites its slot as it arrives (ArduPilot); "
                        "atomic: the new mission replaces the old only when complete (PX4); "
                        "default: as the chosen autopilot does")
    p.add_argument("--signing-key", default=None, help="MAVLink 2 signing passphrase")
    p.add_argument("--world", default=None, help="scenario TOML: home, obstacles and [radar]")
    p.add_argument("--log", default=None, help="JSON lines file of true state and events")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="simulated seconds per wall second (link timing stays in wall time)")
    p.add_argument(
        "--boot-no-space",
        type=float,
        default=1.0,
        metavar="S",
        help="seconds after boot during which MISSION_COUNT gets NO_SPACE",
    )
    p.add_argument(
        "--preload",
        type=int,
        default=0,
        metavar="N",
        help="boot holding an N-item survey mission around home (N >= 3), e.g. to try downloads",
    )


def config_from_args(args: argparse.Namespace) -> SitlConfig:
    kwargs = dict(
        listen=args.listen,
        sysid=args.sysid,
        autopilot=args.autopilot,
        loss=args.loss,
        duplicate=args.duplicate,
        reorder=args.reorder,
        latency_ms=args.latency,
        bandwidth=args.bandwidth,
        seed=args.seed,
        write_mode=args.write_mode,
        signing_key=args.signing_key,
        world=args.world,
        log=args.log,
        speedup=args.speedup,
        boot_no_space_s=args.boot_no_space,
        preload=args.preload,
    )
    if args.home is not None:
        kwargs["home"] = args.home
    if args.heading is not None:
        kwargs["heading_deg"] = args.heading
    try:
        return SitlConfig(**kwargs)
    except ValueError as exc:
        raise _CliError(str(exc)) from exc


def _sentence(text: str) -> str:
    text = text.strip()
    return text if text.endswith((".", "!", "?")) else text + "."


def run(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    try:
        config = config_from_args(args)
        sim = Sitl(config)
    except (_CliError, ValueError) as exc:
        print(f"gcs sitl: {_sentence(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:
        why = _sentence(exc.strerror or str(exc))
        print(f"gcs sitl: cannot listen on {args.listen}: {why}", file=sys.stderr)
        return 2
    own_signals = stop is None
    stop = stop or threading.Event()
    try:  # Ctrl-C may come at any moment, even while the banner is printed
        with _interruptible(own_signals), sim:
            scheme = config.listen.split(":", 1)[0]
            print(
                f"sitl: {config.autopilot} sysid {config.sysid} listening on {scheme} "
                f"{sim.transport.address[0]}:{sim.transport.address[1]} (connect with {sim.connect_url})",
                flush=True,
            )
            while not stop.wait(0.5) and sim.error is None:
                pass
    except KeyboardInterrupt:
        print("sitl: stopped", flush=True)
    except SitlCrashed as exc:
        print(f"gcs sitl: {exc}", file=sys.stderr)
        return 1
    return 0


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@contextmanager
def _interruptible(install: bool) -> Iterator[None]:
    """SIGINT and SIGTERM end the server. A shell starts background jobs with SIGINT ignored and
    Python then leaves it ignored, so `gcs sitl ... &` could not be stopped with kill -INT (and a
    service manager stops with SIGTERM)."""
    if not install or threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser(
        "sitl",
        help="run the simulated autopilot (ArduPlane-like or PX4-like)",
        description="Serve a simulated fixed-wing MAVLink autopilot until Ctrl-C.",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sitl", description="Simulated MAVLink autopilot.")
    add_arguments(parser)
    return run(parser.parse_args(argv))
