"""Start ArduPilot's own ArduPlane SITL build (not our simulator) in a folder of its own.

Used by `gcs demo --arduplane` and by the real-autopilot tests. The binary is ArduPilot's
`arduplane` (`--model plane`), with its `plane.parm` defaults beside it unless told otherwise; it
serves MAVLink on TCP 5760 + 10 * instance (SERIAL0) and 5762 + 10 * instance (SERIAL1).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from gcs.errors import GcsError
from gcs.link import wait_for_tcp

BOOT_TIMEOUT_S = 60.0
ENV = "GCS_ARDUPLANE"


class ArduPlaneError(GcsError):
    """The ArduPlane binary is missing, or would not start (the message says which)."""


@dataclass(frozen=True)
class ArduPlaneProcess:
    connect_url: str  # SERIAL0, for the ground station
    second_url: str  # SERIAL1, another link to the same vehicle
    workdir: Path
    process: subprocess.Popen


def find_binary(path: str | Path | None = None) -> Path:
    """`path`, else $GCS_ARDUPLANE, as an executable file; a sentence if it is neither."""
    value = str(path) if path else os.environ.get(ENV, "")
    if not value:
        raise ArduPlaneError(f"No ArduPlane SITL binary given: pass its path or set {ENV}.")
    p = Path(value)
    if not p.is_file() or not os.access(p, os.X_OK):
        raise ArduPlaneError(f"{value} is not an executable file (the ArduPlane SITL binary, `arduplane`).")
    return p.resolve()


@contextmanager
def arduplane_sitl(exe: Path, workdir: Path, *, home: tuple[float, float, float, float],
                   instance: int = 0, speedup: int = 1, parm: Path | None = None,
                   boot_timeout_s: float = BOOT_TIMEOUT_S) -> Iterator[ArduPlaneProcess]:
    """Run ArduPlane standing at `home` (lat, lon, alt AMSL, heading: it takes off that way) with
    a wiped EEPROM, until the block ends. Its console goes to workdir/console.log."""
    parm = (parm or Path(os.environ.get("GCS_ARDUPLANE_PARM", exe.parent / "plane.parm"))).resolve()
    if not parm.is_file():
        raise ArduPlaneError(f"{parm} is missing: ArduPlane SITL needs its defaults file (plane.parm).")
    workdir.mkdir(parents=True, exist_ok=True)
    at = ",".join(f"{v:g}" for v in home)
    log = open(workdir / "console.log", "wb")  # noqa: SIM115 - open for the process's lifetime
    process = subprocess.Popen(
        [str(exe), "--model", "plane", "--speedup", str(int(speedup)), "--defaults", str(parm),
         "-I", str(instance), "--home", at, "--wipe"],
        cwd=workdir, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        start_new_session=True)
    try:
        port = 5760 + 10 * instance
        if not wait_for_tcp("127.0.0.1", port, time.monotonic() + boot_timeout_s,
                            alive=lambda: process.poll() is None):
            why = (f"exited with status {process.returncode}" if process.poll() is not None
                   else f"did not listen on TCP {port} within {boot_timeout_s:.0f} s")
            raise ArduPlaneError(f"ArduPlane SITL {why}; see {workdir / 'console.log'}.")
        yield ArduPlaneProcess(f"tcp:127.0.0.1:{port}", f"tcp:127.0.0.1:{port + 2}", workdir, process)
    finally:
        stop(process)
        log.close()


def stop(process: subprocess.Popen) -> None:
    """SIGTERM to its process group, SIGKILL if it lingers."""
    if process.poll() is not None:
        return
    try:
        os.killpg(process.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=5)
