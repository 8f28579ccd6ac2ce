"""An external radar's JSON lines over UDP: heard before the flight and planned round, then polled."""

from __future__ import annotations

import json
import socket

from gcs.flight import EventLog
from gcs.flight.radar_lines import RadarLines
from gcs.link import open_line_port
from gcs.vehicle_starts import with_sighted
from planning.problem import Problem, Uav
from planning.site import Home


def _send(address, *lines: str) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for line in lines:
            s.sendto(line.encode(), address)


def test_contacts_heard_before_the_flight_become_obstacles_and_bad_lines_are_logged(tmp_path):
    port = open_line_port("udpin:127.0.0.1:0")
    log = EventLog(tmp_path / "log.jsonl")
    try:
        lines = RadarLines(port, lambda lat, lon: (0.0, 0.0), log, clock=lambda: 5.0)
        _send(port.address, json.dumps({"id": "r1", "x": 600.0, "y": 40.0, "half_size": 30.0}), "not json")
        assert port.wait(5.0)  # the datagrams are there (loopback delivers at once; this only bounds it)
        heard = lines.heard((0.0, 0.0))
        while len(lines.latest) < 1 and port.wait(5.0):
            heard = lines.heard((0.0, 0.0))
        assert [(c.id, c.x, c.y, c.half_size, c.t) for c in heard] == [("ext:r1", 600.0, 40.0, 30.0, 5.0)]
        # heard again from anywhere: the radar's own positions, not the vehicle's
        assert [c.id for c in lines.heard((900.0, 900.0))] == ["ext:r1"]
        problem = Problem(home=Home(lat=63.43, lon=10.39, alt=0.0),
                          uavs=(Uav(name="u", start=(0.0, 0.0, 20.0, 0.0), goal=(900.0, 0.0)),))
        out = with_sighted(problem, [(0.0, 0.0)], lines.heard, None)
        assert [o.name for o in out.obstacles] == ["contact ext:r1"]
        assert out.obstacles[0].shape.bounds == (570.0, 10.0, 630.0, 70.0)
        # during the flight a poll hands over only what is new
        _send(port.address, json.dumps({"id": "r2", "x": 100.0, "y": -50.0}))
        assert port.wait(5.0)
        assert [c.id for c in lines.poll()] == ["ext:r2"]
        assert lines.poll() == []
    finally:
        port.close()
        log.close()
    events = [json.loads(e) for e in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert [e["type"] for e in events] == ["contact_error"] and "not JSON" in events[0]["message"]


def test_listen_returns_once_its_time_is_up_with_nothing_heard():
    port = open_line_port("udpin:127.0.0.1:0")
    ticks = iter([0.0, 0.999999, 0.999999, 1.5])  # two waits of a microsecond, then past the end
    try:
        lines = RadarLines(port, lambda lat, lon: (0.0, 0.0), EventLog(None), clock=lambda: next(ticks))
        lines.listen(1.0)  # the clock, not the socket, ends it (select waits at most what is left)
        assert lines.latest == {}
    finally:
        port.close()
