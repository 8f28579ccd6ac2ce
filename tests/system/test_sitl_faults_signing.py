"""Link faults and MAVLink 2 signing over real loopback sockets."""

from __future__ import annotations

import hashlib
import time

from pymavlink import mavutil

from sitl import Sitl, SitlConfig
from tests.sitl.client import command, connect, download, mission, upload, upload_retrying

M = mavutil.mavlink
KEY = "correct horse battery staple"


def config(**kw) -> SitlConfig:
    return SitlConfig(**{"listen": "tcpin:127.0.0.1:0", "boot_no_space_s": 0.0, **kw})


def signed(conn, passphrase: str):
    conn.setup_signing(hashlib.sha256(passphrase.encode()).digest(), sign_outgoing=True)
    return conn


def test_signed_client_can_upload_and_arm():
    with Sitl(config(signing_key=KEY)) as sim:
        conn = signed(connect(sim.connect_url), KEY)
        assert upload(conn, mission(4)) == M.MAV_MISSION_ACCEPTED
        assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
        assert sim.state()["armed"] is True
        assert conn.mav.signing.goodsig_count > 0  # the vehicle signs what it sends


def test_unsigned_and_wrong_key_clients_can_neither_upload_nor_arm():
    with Sitl(config(signing_key=KEY)) as sim:
        for conn in (
            connect(sim.connect_url, sysid=250),
            signed(connect(sim.connect_url, sysid=251), "wrong"),
        ):
            conn.mav.mission_count_send(1, 1, 3, 0)
            conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            reply = conn.recv_match(
                type=["MISSION_REQUEST", "MISSION_ACK", "COMMAND_ACK"], blocking=True, timeout=0.7
            )
            assert reply is None
        assert sim.rejected_packets() >= 4
        assert sim.state()["armed"] is False and len(sim.mission()) == 1


def test_total_loss_silences_the_link_until_faults_are_lifted():
    with Sitl(config(loss=1.0)) as sim:
        conn = mavutil.mavlink_connection(sim.connect_url, source_system=255, dialect="ardupilotmega")
        assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5) is None
        sim.set_faults(loss=0.0)
        assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=3) is not None


def test_link_drop_loses_commands_then_recovers():
    with Sitl(config()) as sim:
        conn = connect(sim.connect_url)
        sim.drop_link(2.0)  # long enough that a stalled test machine still sends inside it
        conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        assert conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.3) is None
        assert sim.state()["armed"] is False
        deadline = time.monotonic() + 5
        ack = None
        while ack is None and time.monotonic() < deadline:  # retry like a GCS until the link is back
            conn.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        assert ack is not None and sim.state()["armed"] is True


def test_latency_is_applied_each_way():
    with Sitl(config(latency_ms=150)) as sim:
        conn = connect(sim.connect_url)
        start = time.monotonic()
        command(conn, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
        assert time.monotonic() - start >= 0.29


def test_upload_survives_seeded_loss_duplication_and_reordering():
    with Sitl(config(loss=0.15, duplicate=0.1, reorder=0.1, seed=3)) as sim:
        conn = connect(sim.connect_url, timeout=10)
        items = mission(12)
        assert upload_retrying(conn, items) == M.MAV_MISSION_ACCEPTED
        assert [i.x for i in sim.mission()[1:]] == [i.x for i in items[1:]]
        stats = sim.link_stats()[0]
        assert stats["in_lost"] > 0 and stats["out_lost"] > 0  # faults did happen, both ways


def test_reboot_command_keeps_mission_and_reopens_no_space_window():
    with Sitl(config(boot_no_space_s=0.5)) as sim:
        conn = connect(sim.connect_url)
        assert sim.wait_event("boot", 1) is not None
        deadline = time.monotonic() + 5
        while upload(conn, mission(3)) == M.MAV_MISSION_NO_SPACE and time.monotonic() < deadline:
            conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)  # the GCS backs off
        assert len(sim.mission()) == 3
        assert command(conn, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == M.MAV_RESULT_ACCEPTED
        assert upload(conn, mission(5)) == M.MAV_MISSION_NO_SPACE
        assert len(download(conn)) == 3


def test_px4_mode_over_the_wire():
    with Sitl(config(autopilot="px4")) as sim:
        conn = connect(sim.connect_url)
        assert conn.messages["HEARTBEAT"].autopilot == M.MAV_AUTOPILOT_PX4
        conn.mav.mission_count_send(1, 1, 2, 0)
        first = conn.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT"], blocking=True, timeout=3)
        assert first.get_type() == "MISSION_REQUEST_INT"
        items = mission(2)
        assert upload(conn, items) == M.MAV_MISSION_ACCEPTED
        got = download(conn)
        assert got[0].x == items[0].x and got[1].frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def test_bandwidth_limit_paces_a_download_like_a_radio():
    with Sitl(config(bandwidth=3000.0)) as sim:
        conn = connect(sim.connect_url)
        assert upload(conn, mission(25)) == M.MAV_MISSION_ACCEPTED
        start = time.monotonic()
        conn.mav.mission_request_list_send(1, 1, 0)
        assert conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=3).count == 25
        for seq in range(25):  # pipelined: all requests at once, the radio queues the answers
            conn.mav.mission_request_int_send(1, 1, seq, 0)
        got = [conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5) for _ in range(25)]
        elapsed = time.monotonic() - start
        assert all(g is not None for g in got)
        assert elapsed >= 25 * 50 / 3000.0  # each MISSION_ITEM_INT is ~50 bytes on the air
