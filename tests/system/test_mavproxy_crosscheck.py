"""Cross-check with MAVProxy, a ground station nobody here wrote, run as its own process.

MAVProxy's `wp load` uploads our `.waypoints` file with its own mission protocol code, and its
`wp list` downloads what our transactional upload stored; both must agree item for item with what
ArduPlane's storage rules predict. Waiting is on MAVProxy's output lines and the simulator's
events, never on a timer.
"""

from __future__ import annotations

import queue
import re
import shutil
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import Difference, compare
from gcs.transfer.session import TransactionalUpload
from missions.formats import wpl, write_mission_file
from missions.items import MissionSet, RawItem
from sitl import Sitl, SitlConfig

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
pytestmark = pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
LAT7, LON7 = 672800000, 144000000


def mission(n: int) -> tuple[RawItem, ...]:
    """Home, take-off, n - 3 waypoints with fractional altitudes and radii, a speed change, RTL."""
    items = [
        RawItem(seq=0, frame=0, command=16, current=1, x=LAT7, y=LON7, z=0.0),
        RawItem(seq=1, frame=3, command=22, param1=15.0, x=LAT7, y=LON7, z=40.0),
    ]
    for seq in range(2, n - 1):
        if seq == n // 2:
            items.append(RawItem(seq=seq, frame=2, command=178, param1=0.0, param2=18.5, param3=-1.0))
        else:
            items.append(RawItem(seq=seq, frame=3, command=16, param2=2.5 + seq % 3,
                                 x=LAT7 + seq * 1234, y=LON7 - seq * 4321, z=80.0 + seq * 0.25))
    items.append(RawItem(seq=n - 1, frame=2, command=20))
    return tuple(items)


def beyond_rounding(differences: list[Difference], units: int) -> list[Difference]:
    """Differences other than MAVProxy's own handling of degrees: it truncates to 1e-7 where we
    round (mavwp: int(lat * 1e7), one unit, about a centimetre) and saves files with %f (six
    decimals, up to five units)."""
    return [d for d in differences
            if not (d.field in ("x", "y") and abs(int(d.sent) - int(d.read)) <= units)]  # type: ignore[call-overload]


class MavProxy:
    """A MAVProxy process whose output lines can be awaited."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc = proc
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip())

    def expect(self, pattern: str, timeout: float = 30.0) -> re.Match[str]:
        """The first output line matching pattern; fails with everything MAVProxy said if none comes."""
        regex = re.compile(pattern)
        while True:
            try:
                line = self.lines.get(timeout=timeout)
            except queue.Empty:
                pytest.fail(f"MAVProxy never printed {pattern!r}; it printed:\n" + "\n".join(self.seen))
            self.seen.append(line)
            match = regex.search(line)
            if match:
                return match

    def command(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()


@contextmanager
def mavproxy(url: str, state_dir: Path) -> Iterator[MavProxy]:
    """MAVProxy connected to url, once it has seen the vehicle (commands typed before that go nowhere)."""
    proc = subprocess.Popen(
        [sys.executable, MAVPROXY, f"--master={url}", f"--state-basedir={state_dir}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.PIPE, text=True,
    )
    try:
        mp = MavProxy(proc)
        mp.expect(r"online system 1")
        yield mp
    finally:
        proc.kill()
        proc.wait(timeout=10)


def test_mavproxy_uploads_our_waypoints_file_as_ardupilot_stores_it(tmp_path):
    sent = mission(25)
    path = tmp_path / "survey.waypoints"
    write_mission_file(path, MissionSet(mission=sent))
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0)) as sim:
        with mavproxy(sim.connect_url, tmp_path) as mp:
            mp.command(f"wp load {path}")
            mp.expect(r"Loaded 25 waypoints")
            stored = sim.wait_event("mission_stored", timeout=30.0,
                                    where=lambda e: e["mission_type"] == 0 and e["count"] == 25)
            assert stored is not None, "MAVProxy's upload never completed:\n" + "\n".join(mp.seen)
        assert beyond_rounding(compare(sent, sim.mission(0), autopilot="ardupilot"), 1) == []


def test_mavproxy_downloads_what_our_transactional_upload_stored(tmp_path):
    sent = mission(30)
    config = TransferConfig(timeout_s=0.5, item_timeout_s=0.1)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0, loss=0.05, seed=3)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=config)) as transfer:
            assert TransactionalUpload(transfer, state_dir=tmp_path / "backup").run(
                MissionSet(mission=sent)).verified
        sim.set_faults(loss=0.0)  # MAVProxy's own retries are not what is under test here
        with mavproxy(sim.connect_url, tmp_path) as mp:
            mp.command("wp list")
            saved = Path(mp.expect(r"Saved 30 waypoints to (\S+)").group(1))
    assert beyond_rounding(compare(sent, wpl.parse(saved.read_text()), autopilot="ardupilot"), 5) == []
