"""Mission upload/download time: our transfer vs MAVSDK's mission_raw, against the simulated autopilot.

    .venv/bin/python bench/transfer_bench.py [--quick] [--autopilot ardupilot|px4]

Each (link, loss, backend) runs against its own `python -m sitl` process (so neither client shares
an interpreter with the simulator), on loopback TCP and on a modelled SiK radio (100 ms one-way
latency, 5.7 kB/s each way). Loopback jobs run one after another; radio jobs are latency-bound and
run side by side. The physical limit: upload is vehicle-driven, so N round trips (2 x latency plus
one item and one request on the wire); a pipelined download is N items' bytes over the bandwidth
plus one round trip. Loopback has no meaningful limit (printed as "-").
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from gcs.transfer import wire  # noqa: E402
from gcs.transfer.backends import ConnectOptions, open_backend  # noqa: E402
from gcs.transfer.base import TransferConfig  # noqa: E402
from gcs.transfer.compare import compare  # noqa: E402
from gcs.transfer.results import TransferError  # noqa: E402
from sitl.sample_missions import survey_mission  # noqa: E402

RADIO = {"latency_ms": 100.0, "bandwidth": 5700.0}


@dataclass(frozen=True)
class Link:
    name: str
    latency_ms: float = 0.0
    bandwidth: float | None = None


@dataclass
class Job:
    link: Link
    loss: float
    backend: str
    sizes: tuple[int, ...]
    results: dict[tuple[int, str], str | float] = field(default_factory=dict)


def frame_bytes(msg: object) -> int:
    """Bytes of one MAVLink 2 frame of `msg` (payload zero-trimmed, as on the wire)."""
    return len(msg.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1)))  # type: ignore[attr-defined]


def limits(link: Link, n: int) -> tuple[float | None, float | None]:
    if link.bandwidth is None:
        return None, None
    item = frame_bytes(wire.item_message(survey_mission(3)[2], (1, 1)))
    request = frame_bytes(wire.request_int((1, 1), 0, 0))
    rtt = 2 * link.latency_ms / 1000
    upload = n * (rtt + (item + request) / link.bandwidth)
    download = n * item / link.bandwidth + rtt
    return upload, download


class SitlProcess:
    """`python -m sitl` on a free port; the URL is read from its banner."""

    def __init__(self, link: Link, loss: float, autopilot: str, seed: int) -> None:
        cmd = [sys.executable, "-m", "sitl", "--listen", "tcpin:127.0.0.1:0", "--autopilot", autopilot,
               "--loss", str(loss), "--seed", str(seed), "--boot-no-space", "0",
               "--latency", str(link.latency_ms)]
        if link.bandwidth:
            cmd += ["--bandwidth", str(link.bandwidth)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True,
                                     cwd=Path(__file__).resolve().parents[1])
        banner = self.proc.stdout.readline() if self.proc.stdout else ""
        match = re.search(r"connect with (\S+)\)", banner)
        if not match:
            self.close()
            raise RuntimeError(f"sitl did not start: {banner!r}")
        self.url = match.group(1)

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def run_job(job: Job, autopilot: str, seed: int) -> Job:
    sim = SitlProcess(job.link, job.loss, autopilot, seed)
    lossy = job.loss > 0
    config = TransferConfig(retries=40 if lossy else 5)
    if job.link.bandwidth is None:
        config = TransferConfig(timeout_s=0.25, item_timeout_s=0.03, retries=40)
    try:
        with open_backend(ConnectOptions(url=sim.url, backend=job.backend, config=config,
                                         connect_timeout_s=15)) as transfer:
            for n in job.sizes:
                mission = survey_mission(n)
                t0 = time.monotonic()
                try:
                    try:
                        transfer.upload(mission, 0)
                    except TransferError as exc:
                        if exc.kind != "unconfirmed":  # a lost final ACK: the read-back below decides
                            raise
                    job.results[(n, "upload")] = time.monotonic() - t0
                except Exception as exc:  # noqa: BLE001 - a benchmark records every failure
                    job.results[(n, "upload")] = f"fail {type(exc).__name__}: {exc}"
                    if not _seed_with_ours(sim.url, mission, config):
                        continue  # nothing known on board: a download would measure nothing
                t0 = time.monotonic()
                try:
                    got = transfer.download(0)
                    elapsed = time.monotonic() - t0
                    ok = not compare(mission, got, autopilot=autopilot)
                    job.results[(n, "download")] = elapsed if ok else "wrong read-back"
                except Exception as exc:  # noqa: BLE001
                    job.results[(n, "download")] = f"fail {type(exc).__name__}: {str(exc)[:60]}"
    except Exception as exc:  # noqa: BLE001
        for n in job.sizes:
            job.results.setdefault((n, "upload"), f"fail {str(exc)[:60]}")
    finally:
        sim.close()
    return job


def _seed_with_ours(url: str, mission: list, config: TransferConfig) -> bool:
    """Put `mission` on the vehicle through a second client of ours, so a backend whose upload failed
    still gets its download measured against a known mission."""
    for _ in range(3):  # the vehicle DENIES a second client until its own upload timer ends (8 s)
        try:
            with open_backend(ConnectOptions(url=url, backend="native", config=config,
                                             connect_timeout_s=15)) as ours:
                ours.upload(mission, 0)
            return True
        except Exception:  # noqa: BLE001 - then the download is simply not measured
            time.sleep(8)
    return False


def fmt(value: str | float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, float) else "FAIL"


def ratio(a: object, b: object) -> str:
    if isinstance(a, float) and isinstance(b, float) and b > 0:
        return f"{a / b:.2f}"
    return "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="100 items, 0 and 10 %% loss only")
    parser.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--backends", default="native,mavsdk")
    parser.add_argument("--losses", default=None, metavar="P,Q",
                        help="only these loss rates, e.g. 0.1,0.3 (default: all)")
    parser.add_argument("--repeat", type=int, default=0, metavar="K",
                        help="afterwards, upload and read back 1000 items at 30 %% loss with K more seeds "
                             "(loopback and radio) to show it completes every time")
    args = parser.parse_args(argv)
    backends = args.backends.split(",")
    loopback, radio = Link("loopback"), Link("radio", **RADIO)
    if args.quick:
        plan = [(link, loss, (100,)) for link in (loopback, radio) for loss in (0.0, 0.1)]
    else:
        plan = [(loopback, loss, (100, 500, 1000)) for loss in (0.0, 0.1, 0.3)]
        # Radio jobs are latency-bound and run side by side, so the 1000-item lossy runs (minutes each)
        # cost little extra wall time.
        plan += [(radio, loss, (100, 500, 1000)) for loss in (0.0, 0.1, 0.3)]
    if args.losses:
        wanted = {float(p) for p in args.losses.split(",")}
        plan = [row for row in plan if row[1] in wanted]
    jobs = [Job(link, loss, backend, sizes) for link, loss, sizes in plan for backend in backends]
    started = time.monotonic()
    lock = threading.Lock()

    def run(job: Job) -> Job:
        run_job(job, args.autopilot, args.seed)
        with lock:
            print(f"  done: {job.link.name} {job.loss:.0%} {job.backend} "
                  f"({time.monotonic() - started:.0f} s)", file=sys.stderr, flush=True)
        return job

    for job in (j for j in jobs if j.link.bandwidth is None):
        run(job)  # loopback is CPU-bound: one at a time
    with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
        list(pool.map(run, [j for j in jobs if j.link.bandwidth is not None]))

    by_key = {(j.link.name, j.loss, j.backend): j for j in jobs}
    print(f"\nMission transfer, {args.autopilot} personality, seed {args.seed} "
          f"(radio: {RADIO['latency_ms']:.0f} ms one way, {RADIO['bandwidth'] / 1000:.1f} kB/s); seconds\n")
    header = ("link", "loss", "N", "op", "ours", "mavsdk", "ours/mavsdk", "limit", "ours/limit",
              "mavsdk/limit")
    rows = [header]
    for link, loss, sizes in plan:
        for n in sizes:
            up_limit, down_limit = limits(link, n)
            for op, limit in (("upload", up_limit), ("download", down_limit)):
                ours = by_key.get((link.name, loss, "native"))
                theirs = by_key.get((link.name, loss, "mavsdk"))
                a = ours.results.get((n, op)) if ours else None
                b = theirs.results.get((n, op)) if theirs else None
                rows.append((link.name, f"{loss:.0%}", str(n), op, fmt(a), fmt(b), ratio(a, b),
                             fmt(limit), ratio(a, limit), ratio(b, limit)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    for row in rows:
        print("  ".join(cell.rjust(w) for cell, w in zip(row, widths, strict=True)))
    failures = [(j.link.name, j.loss, j.backend, n, op, v) for j in jobs for (n, op), v in j.results.items()
                if isinstance(v, str)]
    for name, loss, backend, n, op, why in failures:
        print(f"  {backend} {op} of {n} items on {name} at {loss:.0%} loss: {why}")
    if args.repeat:
        repeat(args.autopilot, args.seed, args.repeat, loopback, radio)
    print(f"\ntotal {time.monotonic() - started:.0f} s")
    return 0


def repeat(autopilot: str, seed: int, k: int, loopback: Link, radio: Link) -> None:
    """1000 items at 30 % loss, ours, with K further seeds per link: how often it completes."""
    seeds = [seed + 1 + i for i in range(k)]
    jobs = [(Job(link, 0.3, "native", (1000,)), s) for link in (loopback, radio) for s in seeds]
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda js: run_job(js[0], autopilot, js[1]), jobs))
    print(f"\n1000 items at 30 % loss, ours, seeds {seeds[0]}-{seeds[-1]}:")
    for link in (loopback, radio):
        times = [(s, j.results) for j, s in jobs if j.link is link]
        done = [r for _, r in times
                if all(isinstance(r.get((1000, op)), float) for op in ("upload", "download"))]
        ups = [r[(1000, "upload")] for r in done]
        downs = [r[(1000, "download")] for r in done]
        span = (f"upload {min(ups):.1f}-{max(ups):.1f} s, download {min(downs):.1f}-{max(downs):.1f} s"
                if done else "")
        print(f"  {link.name}: {len(done)}/{len(times)} completed and read back identical  {span}")
        for s, r in times:
            for op in ("upload", "download"):
                if not isinstance(r.get((1000, op)), float):
                    print(f"    seed {s} {op}: {r.get((1000, op))}")


if __name__ == "__main__":
    sys.exit(main())
