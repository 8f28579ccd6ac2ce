"""A serial connection string (/dev/...:BAUD) moves missions like the sockets do.

A pseudo-terminal stands in for the radio's serial port: the ground station opens its slave side
through pymavlink's serial code, and a byte pump joins the master side to the simulator's TCP port,
as a telemetry radio joins a serial port to the air.
"""

from __future__ import annotations

import os
import select
import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from gcs.cli import main
from gcs.transfer.compare import compare
from missions.formats import read_mission_file, write_mission_file
from missions.items import MissionSet, RawItem
from sitl import Sitl, SitlConfig

LAT7, LON7 = 672800000, 144000000


@contextmanager
def serial_radio(host: str, port: int) -> Iterator[str]:
    """A pty whose other end is pumped to and from host:port; yields the device path."""
    master, slave = os.openpty()
    device = os.ttyname(slave)
    sock = socket.create_connection((host, port))
    stop = threading.Event()

    def pump() -> None:
        while not stop.is_set():
            readable, _, _ = select.select([master, sock], [], [], 0.05)
            try:
                if master in readable:
                    sock.sendall(os.read(master, 4096))
                if sock in readable:
                    data = sock.recv(4096)
                    if not data:
                        return
                    os.write(master, data)
            except OSError:  # the ground station closed its side
                return

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    try:
        yield device
    finally:
        stop.set()
        thread.join(timeout=5)
        sock.close()
        os.close(master)
        os.close(slave)


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs pseudo-terminals")
def test_upload_and_download_over_a_serial_device(tmp_path, capsys):
    items = (
        RawItem(seq=0, frame=0, command=16, current=1, x=LAT7, y=LON7),
        RawItem(seq=1, frame=3, command=22, param1=15.0, x=LAT7, y=LON7, z=40.0),
        RawItem(seq=2, frame=3, command=16, x=LAT7 + 9000, y=LON7 + 4000, z=80.0),
        RawItem(seq=3, frame=2, command=20),
    )
    path = tmp_path / "m.waypoints"
    write_mission_file(path, MissionSet(mission=items))
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0)) as sim:
        host, port = sim.connect_url.removeprefix("tcp:").rsplit(":", 1)
        with serial_radio(host, int(port)) as device:
            url = f"{device}:57600"
            assert main(["upload", str(path), "--connect", url, "--state-dir", str(tmp_path),
                         "--no-progress"]) == 0
            got = tmp_path / "onboard.waypoints"
            assert main(["download", "--connect", url, "--out", str(got), "--no-progress"]) == 0
        assert compare(items, sim.mission(0), autopilot="ardupilot") == []
    assert compare(items, read_mission_file(got).mission, autopilot="ardupilot") == []
    assert "verified" in capsys.readouterr().out
