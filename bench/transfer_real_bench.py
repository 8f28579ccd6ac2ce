"""Mission upload/download time on the real autopilots: our transfer vs MAVSDK's mission_raw.

    GCS_ARDUPLANE=../shared/ardupilot/arduplane GCS_PX4=../shared/px4/run \\
        .venv/bin/python bench/transfer_real_bench.py [--sizes 100,500] [--autopilots ardupilot,px4]

Each autopilot is started once (tests/real/autopilots.py: a scratch folder, ports of its own) on
loopback TCP (ArduPlane) or UDP (PX4's onboard link); each backend uploads a survey mission of N
items near the vehicle's home and reads it back, and the read-back is compared with what the
firmware is known to store (gcs/transfer/storage.py). Upload time includes the vehicle's own
write; the figures are wall seconds of one run each.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.transfer.backends import ConnectOptions, open_backend  # noqa: E402
from gcs.transfer.base import TransferConfig  # noqa: E402
from gcs.transfer.compare import compare  # noqa: E402
from sitl.sample_missions import survey_mission  # noqa: E402
from tests.real.autopilots import HOME, arduplane, px4  # noqa: E402

PX4_HOME = (47.397742, 8.545594)  # where PX4 SIH boots (its build's default)
ENV = {"ardupilot": "GCS_ARDUPLANE", "px4": "GCS_PX4"}


def measure(url: str, autopilot: str, backend: str, n: int) -> tuple[object, object]:
    lat, lon = HOME[:2] if autopilot == "ardupilot" else PX4_HOME
    mission = survey_mission(n, lat, lon)
    if autopilot == "px4":
        # PX4 has no home item: its mission starts at the take-off
        mission = tuple(replace(i, seq=k, current=0) for k, i in enumerate(mission[1:]))
    out: list[object] = []
    try:
        with open_backend(ConnectOptions(url=url, backend=backend, config=TransferConfig(),
                                         connect_timeout_s=20)) as transfer:
            t0 = time.monotonic()
            transfer.upload(mission, 0)
            out.append(time.monotonic() - t0)
            t0 = time.monotonic()
            got = transfer.download(0)
            elapsed = time.monotonic() - t0
            wrong = compare(mission, got, autopilot=autopilot)
            out.append(elapsed if not wrong else f"wrong read-back: {wrong[0]}")
    except Exception as exc:  # noqa: BLE001 - a benchmark records every failure
        out += [f"fail {type(exc).__name__}: {str(exc)[:80]}"] * (2 - len(out))
    return out[0], out[1]


def fmt(value: object) -> str:
    return f"{value:.2f}" if isinstance(value, float) else "FAIL"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="100,500")
    parser.add_argument("--autopilots", default="ardupilot,px4")
    parser.add_argument("--backends", default="native,mavsdk")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    backends = args.backends.split(",")
    rows, failures = [], []
    for autopilot in args.autopilots.split(","):
        if not os.environ.get(ENV[autopilot]):
            print(f"{ENV[autopilot]} is not set: skipping {autopilot}", file=sys.stderr)
            continue
        start = arduplane if autopilot == "ardupilot" else px4
        with tempfile.TemporaryDirectory() as tmp, start(7, Path(tmp)) as vehicle:
            for n in sizes:
                times = {b: measure(vehicle.connect_url, autopilot, b, n) for b in backends}
                rows.append((autopilot, n, times))
                failures += [(autopilot, n, b, v) for b, pair in times.items() for v in pair
                             if not isinstance(v, float)]
    print(f"{'autopilot':10} {'items':>5} " + " ".join(f"{b + ' up':>10} {b + ' down':>11}" for b in backends)
          + ("   up ratio  down ratio" if len(backends) == 2 else ""))
    for autopilot, n, times in rows:
        cells = " ".join(f"{fmt(times[b][0]):>10} {fmt(times[b][1]):>11}" for b in backends)
        ratios = ""
        if len(backends) == 2:
            (a_up, a_down), (b_up, b_down) = times[backends[0]], times[backends[1]]
            ratios = "".join(f"{a / b:>11.2f}" if isinstance(a, float) and isinstance(b, float)
                             else f"{'-':>11}" for a, b in ((a_up, b_up), (a_down, b_down)))
        print(f"{autopilot:10} {n:>5} {cells}{ratios}")
    for failure in failures:
        print("  ", *failure)
    print(f"ratio = {backends[0]} time / {backends[-1]} time (below 1: {backends[0]} is faster)")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
