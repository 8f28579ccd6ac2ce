"""Several UAVs: which vehicle flies which, and an upload that names every failure."""

import select
import socket

import pytest

from gcs.errors import GcsError
from gcs.flight import FlightError, UavTarget, require_all, uav_targets, upload_all
from gcs.link import LinkError, open_line_port
from missions.items import MissionSet, RawItem


def test_targets_come_from_each_uav_table_or_the_command_line():
    tables = {"uav": [{"name": "a", "connect": "tcp:127.0.0.1:5760", "sysid": 2}, {"name": "b"}]}
    a, b = uav_targets(tables, "udpin:0.0.0.0:14550")
    assert (a.name, a.connect, a.sysid) == ("a", "tcp:127.0.0.1:5760", 2)
    assert (b.name, b.connect, b.sysid, b.index) == ("b", "udpin:0.0.0.0:14550", None, 1)


@pytest.mark.parametrize(
    "uav, default, message",
    [
        ({"name": "a"}, None, r"uav\[0\] \('a'\) has no vehicle"),
        ({"connect": 5}, None, r"uav\[0\].connect must be a connection string"),
        ({"sysid": 0}, "tcp:h:1", r"uav\[0\].sysid must be an integer 1..255"),
        ({"sysid": True}, "tcp:h:1", r"uav\[0\].sysid"),
    ],
)
def test_bad_targets_name_the_field(uav, default, message):
    with pytest.raises(FlightError, match=message):
        uav_targets({"uav": [uav]}, default)


class Port:
    def __init__(self, name: str, fail: str | None):
        self.name, self.fail = name, fail

    def upload(self, missions, backup=None):
        if self.fail:
            raise GcsError(self.fail)
        return 0.5

    def set_current(self, seq): ...

    def recv(self, timeout): ...


def test_every_uav_is_tried_and_each_failure_is_named():
    targets = [UavTarget(index=i, name=n, connect=f"tcp:127.0.0.1:{5760 + i}") for i, n in enumerate("abc")]

    def open_vehicle(t):
        if t.name == "b":
            raise LinkError("No vehicle heartbeat on tcp:127.0.0.1:5761 within 3.0 s.")
        return Port(t.name, "read back differs" if t.name == "c" else None)

    missions = MissionSet(mission=(RawItem(seq=0, frame=0, command=16),))
    outcomes, ports = upload_all(targets, lambda t: missions, open_vehicle)
    assert [o.ok for o in outcomes] == [True, False, False]
    assert outcomes[0].counts == {"mission": 1, "fence": 0, "rally": 0}
    assert set(ports) == {"a", "c"}
    with pytest.raises(FlightError) as err:
        require_all(outcomes)
    text = str(err.value)
    assert text.startswith("2 of 3 UAV upload(s) failed")
    assert "b (tcp:127.0.0.1:5761): No vehicle heartbeat" in text
    assert "c (tcp:127.0.0.1:5762): read back" in text
    assert text.endswith("Uploaded and verified: a.")
    require_all(outcomes[:1])  # all good: no error


def test_line_port_collects_datagram_lines_without_blocking():
    port = open_line_port("udpin:127.0.0.1:0")
    try:
        assert port.poll() == []
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b'{"id": 1, "x": 0, "y": 200}\n\n{"id": 2, "x": 5, "y": 5}\n', port.address)
            s.sendto(b'{"id": 3, "x": 1, "y": 1}', port.address)
        lines: list[bytes] = []
        while len(lines) < 3 and select.select([port], [], [], 2.0)[0]:
            lines += port.poll()
        assert lines == [b'{"id": 1, "x": 0, "y": 200}', b'{"id": 2, "x": 5, "y": 5}',
                         b'{"id": 3, "x": 1, "y": 1}']
    finally:
        port.close()


def test_line_port_rejects_other_forms():
    with pytest.raises(LinkError, match="udpin:HOST:PORT"):
        open_line_port("tcp:127.0.0.1:1")
