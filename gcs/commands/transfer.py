"""`gcs upload`, `gcs download`, `gcs clear`: mission transfer with a progress bar on stderr.

Exit status 0 only when what the command claims was verified on the vehicle.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from gcs.commands.argtypes import SECONDS, add_transfer_timing, whole
from gcs.commands.status_line import StatusLine
from gcs.errors import GcsError
from gcs.transfer.backends import BACKENDS, ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.results import MISSION_TYPE_NAME, counted
from gcs.transfer.session import TransactionalUpload
from missions.formats import MissionFileError, qgc_plan, read_mission_file, wpl, write_mission_file
from missions.items import MissionSet

TYPES = {"mission": (0,), "fence": (1,), "rally": (2,), "all": (0, 1, 2)}


def default_state_dir() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "uav-gcs"


class Bars:
    """Transfer progress per phase ("backup mission", "upload mission", ...), on stderr: a tqdm bar
    on a terminal; elsewhere a line every few seconds and each phase's last count once."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self._bar = None
        self._phase = ""
        self._line: StatusLine | None = None

    def __call__(self, phase: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        if phase != self._phase:
            self.close()
            self._phase = phase
        if not sys.stderr.isatty():
            if self._line is None:
                self._line = StatusLine()
            self._line.show(f"{phase}: {done}/{total} items")
            return
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(total=total, desc=phase, unit="item", file=sys.stderr, leave=True,
                             mininterval=0.1)
        self._bar.total = total
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._line is not None:
            self._line.end()
            self._line = None
        self._phase = ""


def _connection_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", required=True, metavar="URL",
                   help="tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a serial device[:BAUD]")
    p.add_argument("--backend", choices=BACKENDS, default="native", help="transfer implementation")
    p.add_argument("--signing-key", metavar="PASSPHRASE", help="MAVLink 2 signing passphrase (native only)")
    p.add_argument("--sysid", type=int, default=255, help="our system id (default 255)")
    p.add_argument("--compid", type=int, default=190, help="our component id (default 190)")
    p.add_argument("--target-sysid", type=int, help="talk only to the vehicle with this system id")
    p.add_argument("--connect-timeout", type=SECONDS, default=10.0, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat")
    add_transfer_timing(p)
    p.add_argument("--window", type=whole(1, "requests in flight"),
                   help="download requests in flight (default: 32 on ArduPilot, else 1)")
    p.add_argument("--strict-protocol", action="store_true",
                   help="answer the vehicle's requests only and ask for one item at a time, as the mission "
                        "protocol describes (default on ArduPilot: items are pipelined, which it accepts)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _options(args: argparse.Namespace) -> ConnectOptions:
    try:
        config = TransferConfig(timeout_s=args.timeout_ms / 1000, item_timeout_s=args.item_timeout_ms / 1000,
                                retries=args.retries, deadline_s=args.deadline)
    except ValueError as exc:
        raise GcsError(f"Bad transfer settings: {exc}.") from exc
    return ConnectOptions(
        url=args.connect, backend=args.backend, signing_key=args.signing_key, source_system=args.sysid,
        source_component=args.compid, target_system=args.target_sysid,
        connect_timeout_s=args.connect_timeout, config=config, window=args.window,
        strict=args.strict_protocol,
    )


def cmd_upload(args: argparse.Namespace) -> int:
    document = None
    try:
        mission_set = read_mission_file(args.file)
        if Path(args.file).suffix.lower() == ".plan":
            document = qgc_plan.parse_document(Path(args.file).read_text(encoding="utf-8"))
    except MissionFileError as exc:
        raise GcsError(f"Cannot read the mission file: {str(exc).rstrip('.')}.") from exc
    except OSError as exc:
        raise GcsError(f"Cannot read {args.file}: {exc.strerror or exc}.") from exc
    bars = Bars(not args.no_progress)
    started = time.monotonic()
    try:
        with open_backend(_options(args)) as backend:
            if document is None and backend.autopilot == "ardupilot":
                problem = wpl.not_a_home_line(mission_set.mission)
                if problem:
                    raise GcsError(f"Cannot upload {args.file}: {problem}.")
            if document is not None:
                try:
                    mission_set, note = qgc_plan.for_autopilot(document, backend.autopilot)
                except MissionFileError as exc:
                    raise GcsError(f"Cannot upload {args.file}: {exc.message}.") from exc
                if note:
                    print(f"Note: {note}.", file=sys.stderr)
            home_line = 1 if backend.autopilot == "ardupilot" and mission_set.mission else 0
            if (len(mission_set.mission) <= home_line and not mission_set.fence and not mission_set.rally
                    and not args.allow_empty):
                raise GcsError(f"{args.file} holds no mission items, fence or rally points: uploading it "
                               "would wipe the vehicle's mission. Nothing was sent. To wipe it, use "
                               "gcs clear, or upload with --allow-empty.")
            session = TransactionalUpload(
                backend, state_dir=Path(args.state_dir), attempts=args.attempts, progress=bars,
                say=lambda text: print(text, file=sys.stderr), deadline_s=args.deadline,
            )
            report = session.run(mission_set)
    finally:
        bars.close()
    counts = counted(report.counts)
    print(f"Uploaded and verified {counts} in {time.monotonic() - started:.1f} s "
          f"(backend {args.backend}); previous mission backed up in {report.backup_files[0]}.")
    return 0


def cmd_download(args: argparse.Namespace) -> int:
    to_plan = Path(args.out).suffix.lower() == ".plan"
    if to_plan and 0 not in TYPES[args.type]:
        raise GcsError("A .plan holds the mission's home position, so it needs the mission too: use --type "
                       "mission or all, or a .waypoints file.")
    bars = Bars(not args.no_progress)
    lists = {}
    try:
        with open_backend(_options(args)) as backend:
            if to_plan and backend.autopilot != "ardupilot":
                raise GcsError(f"A .plan needs a home position, which a mission downloaded from a "
                               f"{backend.autopilot} vehicle does not carry; download to a .waypoints file.")
            for mission_type in TYPES[args.type]:
                name = MISSION_TYPE_NAME[mission_type]
                lists[mission_type] = tuple(
                    backend.download(mission_type, lambda d, t, n=name: bars(f"download {n}", d, t)))
    finally:
        bars.close()
    mission_set = MissionSet(mission=lists.get(0, ()), fence=lists.get(1, ()), rally=lists.get(2, ()))
    try:
        written = write_mission_file(args.out, mission_set)
    except (MissionFileError, OSError, ValueError) as exc:
        raise GcsError(f"Cannot write {args.out}: {str(exc).rstrip('.')}.") from exc
    counts = counted({MISSION_TYPE_NAME[t]: len(items) for t, items in lists.items()})
    print(f"Downloaded {counts} to {', '.join(str(p) for p in written)}.")
    return 0


def cmd_clear(args: argparse.Namespace) -> int:
    with open_backend(_options(args)) as backend:
        for mission_type in TYPES[args.type]:
            name = MISSION_TYPE_NAME[mission_type]
            backend.clear(mission_type)
            left = backend.download(mission_type)
            if compare([], left, autopilot=backend.autopilot):
                raise GcsError(
                    f"The vehicle acknowledged clearing its {name} but still holds {len(left)} items.")
            print(f"Cleared the {name} (verified: the vehicle reports {len(left)} items"
                  f"{', home only' if left else ''}).")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the `gcs` parser."""
    p = sub.add_parser("upload", help="upload a mission file transactionally (backup, verify, restore)")
    p.add_argument("file", help="mission file: .waypoints (with .fence/.rally side files) or QGC .plan")
    _connection_args(p)
    p.add_argument("--attempts", type=whole(1, "attempts"), default=2,
                   help="upload attempts before restoring the backup")
    p.add_argument("--state-dir", default=str(default_state_dir()), help="where backups are kept")
    p.add_argument("--allow-empty", action="store_true",
                   help="upload a file with no items even though that wipes the vehicle's mission")
    p.set_defaults(func=cmd_upload)

    p = sub.add_parser("download", help="download the vehicle's mission to a file")
    _connection_args(p)
    p.add_argument("--out", required=True, help="file to write (.waypoints or .plan)")
    p.add_argument("--type", choices=TYPES, default="mission", help="what to download")
    p.set_defaults(func=cmd_download)

    p = sub.add_parser("clear", help="clear the vehicle's mission and check it is gone")
    _connection_args(p)
    p.add_argument("--type", choices=TYPES, default="mission", help="what to clear")
    p.set_defaults(func=cmd_clear)
