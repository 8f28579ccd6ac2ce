"""Start the real ArduPlane and PX4 SITL builds for tests, each in a scratch folder on ports of its own.

The binaries come from the environment, so anyone with their own build runs the same tests:
`GCS_ARDUPLANE` is the `arduplane` SITL binary (its `plane.parm` beside it, or `GCS_ARDUPLANE_PARM`),
`GCS_PX4` the PX4 `run` script (`run [-i INSTANCE] WORKDIR`). Unset, the tier is skipped with that
reason; with `GCS_REQUIRE_REAL=1` (CI) a missing binary is a failure instead.
"""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.arduplane_sitl import arduplane_sitl, stop

HOME = (63.4305, 10.3951, 10.0, 0.0)  # lat, lon, alt AMSL, launch heading
BOOT_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class RealAutopilot:
    autopilot: str  # "ardupilot" or "px4", as gcs/transfer names them
    connect_url: str  # for gcs --connect
    second_url: str  # another link to the same vehicle (a monitor, a radar)
    sysid: int
    workdir: Path
    process: subprocess.Popen


def binary(variable: str) -> Path:
    """The binary named by `variable`, or skip (fail under GCS_REQUIRE_REAL) with the reason."""
    value = os.environ.get(variable, "")
    required = os.environ.get("GCS_REQUIRE_REAL", "") == "1"
    reason = None
    if not value:
        reason = f"{variable} is not set: the real-autopilot tests need the SITL binary's path"
    elif not Path(value).is_file() or not os.access(value, os.X_OK):
        reason = f"{variable}={value} is not an executable file"
    if reason is None:
        return Path(value).resolve()
    if required:
        pytest.fail(f"{reason} (GCS_REQUIRE_REAL=1)", pytrace=False)
    pytest.skip(reason)


def _mission_store_ready(url: str, deadline: float, *, source_system: int = 250,
                         home: tuple[float, ...] = HOME) -> int:
    """Wait until the vehicle takes a mission (ArduPlane answers NO_SPACE for its first seconds).

    Uploads the one-item mission a wiped ArduPlane holds anyway (home), which is what answers the
    question honestly: the store is ready when an upload is accepted. Returns the vehicle's sysid.
    """
    link = mavutil.mavlink_connection(url, source_system=source_system, source_component=191)
    try:
        hb = link.wait_heartbeat(timeout=max(1.0, deadline - time.monotonic()))
        if hb is None:
            raise TimeoutError(f"no heartbeat on {url}")
        sysid, compid = link.target_system, link.target_component
        while time.monotonic() < deadline:
            link.mav.mission_count_send(sysid, compid, 1, 0)
            reply = link.recv_match(type=["MISSION_ACK", "MISSION_REQUEST", "MISSION_REQUEST_INT"],
                                    blocking=True, timeout=1.0)
            if reply is None or reply.get_type() == "MISSION_ACK":
                time.sleep(0.5)  # NO_SPACE: storage not up yet
                continue
            lat, lon = int(home[0] * 1e7), int(home[1] * 1e7)
            link.mav.mission_item_int_send(sysid, compid, 0, 0, 16, 0, 1, 0, 0, 0, 0, lat, lon, 0.0, 0)
            ack = link.recv_match(type="MISSION_ACK", blocking=True, timeout=2.0)
            if ack is not None and ack.type == 0:
                link.mav.mission_clear_all_send(sysid, compid, 0)  # leave it as wiped
                link.recv_match(type="MISSION_ACK", blocking=True, timeout=2.0)
                return sysid
        raise TimeoutError("the mission store never accepted an upload")
    finally:
        link.close()


@contextmanager
def arduplane(instance: int, tmp: Path, *, speedup: int = 10,
              home: tuple[float, float, float, float] = HOME) -> Iterator[RealAutopilot]:
    """`home`: lat, lon, alt AMSL, heading (where the plane stands, pointing that way)."""
    exe = binary("GCS_ARDUPLANE")
    with arduplane_sitl(exe, tmp / f"arduplane{instance}", home=home, instance=instance,
                        speedup=speedup, boot_timeout_s=BOOT_TIMEOUT_S) as ap:
        sysid = _mission_store_ready(ap.connect_url, time.monotonic() + BOOT_TIMEOUT_S, home=home)
        yield RealAutopilot("ardupilot", ap.connect_url, ap.second_url, sysid, ap.workdir, ap.process)


@contextmanager
def px4(instance: int, tmp: Path) -> Iterator[RealAutopilot]:
    """PX4 on its onboard link (UDP 14580+i in, 14540+i out), which is safe side by side."""
    run = binary("GCS_PX4")
    workdir = tmp / f"px4_{instance}"
    log = open(tmp / f"px4_{instance}.log", "wb")  # noqa: SIM115
    process = subprocess.Popen([str(run), "-i", str(instance), str(workdir)],
                               stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               start_new_session=True)
    try:
        url = f"udpin:127.0.0.1:{14540 + instance}"
        sysid = _mission_store_ready(url, time.monotonic() + BOOT_TIMEOUT_S)
        yield RealAutopilot("px4", url, url, sysid, workdir, process)
    finally:
        stop(process)
        log.close()


# The thesis's point mass turns with 1.5 N (a radius of about 700 m at 20 m/s) and may slow to a
# standstill in the air; the SITL planes bank 45-65 deg and fly no slower than 10 m/s, and gcs
# plans within what the vehicle reports. A chapter-4 case flown on them gets a vehicle like theirs.
LIKE_THE_SITL_PLANES = {"f_max = 1.5": "f_max = 16.0", "v_min = 5.0": "v_min = 10.0",
                        "v_min = 0.0": "v_min = 10.0"}


def scenario_copy(source: Path, out: Path, replace: dict[str, str]) -> Path:
    """`source` with each of `replace`'s texts that it holds swapped, written to `out`."""
    text = source.read_text()
    for a, b in replace.items():
        text = text.replace(a, b)
    out.write_text(text)
    return out
