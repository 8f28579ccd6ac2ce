"""gcs.link over real loopback UDP sockets: MAVLink 2 framing, discovery, signing, clean timeouts."""

import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link import Link, LinkError, parse_url, signing_secret


class Frames:
    """A pymavlink encoder whose output we take as bytes, standing in for a vehicle."""

    def __init__(self, sysid=1, compid=1, key=None):
        self.buf = b""
        self.mav = mavlink.MAVLink(self, srcSystem=sysid, srcComponent=compid)
        if key is not None:
            self.mav.signing.secret_key = signing_secret(key)
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)  # since 2015-01-01

    def write(self, data):
        self.buf += data

    def heartbeat(self, autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mav_type=mavlink.MAV_TYPE_FIXED_WING):
        self.buf = b""
        self.mav.heartbeat_send(mav_type, autopilot, 0, 0, 4)
        return self.buf


@pytest.fixture
def peer():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def open_to(peer, **kwargs):
    return Link(f"udpout:127.0.0.1:{peer.getsockname()[1]}", **kwargs)


def test_sends_mavlink2_frames_with_our_ids(peer):
    with open_to(peer, source_system=201, source_component=191) as link:
        link.heartbeat()
        data, _ = peer.recvfrom(512)
    assert data[0] == 0xFD  # MAVLink 2 magic, with no MAVLINK20 in the environment
    assert data[2] & 0x01 == 0  # not signed
    assert (data[5], data[6]) == (201, 191)


def test_signing_key_signs_everything_we_send(peer):
    with open_to(peer, signing_key="correct horse") as link:
        link.heartbeat()
        data, _ = peer.recvfrom(512)
    assert data[0] == 0xFD and data[2] & 0x01 == 1
    assert len(data) == 10 + data[1] + 2 + 13  # header, payload, crc, signature


def test_discovers_autopilot_and_ignores_gcs_heartbeats(peer):
    with open_to(peer) as link:
        link.heartbeat()
        _, address = peer.recvfrom(512)
        peer.sendto(Frames(sysid=200, compid=190).heartbeat(mavlink.MAV_AUTOPILOT_INVALID, 6), address)
        peer.sendto(Frames(sysid=7, compid=1).heartbeat(mavlink.MAV_AUTOPILOT_PX4), address)
        vehicle = link.wait_vehicle(2.0)
    assert (vehicle.sysid, vehicle.compid, vehicle.autopilot) == (7, 1, "px4")


def test_nothing_answering_is_a_clear_error_within_the_timeout(peer):
    with open_to(peer) as link:
        with pytest.raises(LinkError, match=r"No vehicle heartbeat on udpout:.* within 0.3 s"):
            link.wait_vehicle(0.3)


@pytest.mark.parametrize("vehicle_key, accepted", [(None, False), ("wrong", False), ("right", True)])
def test_signed_link_accepts_only_correctly_signed_input(peer, vehicle_key, accepted):
    with open_to(peer, signing_key="right") as link:
        link.heartbeat()
        _, address = peer.recvfrom(512)
        peer.sendto(Frames(key=vehicle_key).heartbeat(), address)
        if accepted:
            assert link.wait_vehicle(2.0).sysid == 1
        else:
            with pytest.raises(LinkError, match="signing key"):
                link.wait_vehicle(0.5)
            assert link.rejected_signatures == 1


BAD_URLS = ["tcp:localhost", "udp:1.2.3.4:5", "tcp:host:99999", "serial:/dev/ttyS0:fast"]


@pytest.mark.parametrize("url", BAD_URLS)
def test_bad_connection_strings_are_named(url):
    with pytest.raises(LinkError, match="Cannot use"):
        Link(url)


def test_connection_string_forms():
    assert parse_url("tcp:127.0.0.1:5760") == ("tcp:127.0.0.1:5760", {})
    assert parse_url("udpin:0.0.0.0:14550") == ("udpin:0.0.0.0:14550", {})
    assert parse_url("/dev/ttyUSB0:115200") == ("/dev/ttyUSB0", {"baud": 115200})
    assert parse_url("/dev/ttyACM0") == ("/dev/ttyACM0", {"baud": 57600})


def test_refused_tcp_is_a_sentence():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()  # nobody listens there now
    with pytest.raises(LinkError, match=f"Cannot open tcp:127.0.0.1:{port}"):
        Link(f"tcp:127.0.0.1:{port}")
