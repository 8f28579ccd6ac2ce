"""The simulator over real loopback sockets with a plain pymavlink client."""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from sitl import Sitl, SitlConfig
from tests.sitl.client import LAT, LON, command, connect, download, mission, upload

M = mavutil.mavlink


def config(**kw) -> SitlConfig:
    base = dict(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0)
    base.update(kw)
    return SitlConfig(**base)


@pytest.mark.parametrize("listen", ["tcpin:127.0.0.1:0", "udpin:127.0.0.1:0"])
def test_upload_then_download_round_trip(listen):
    with Sitl(config(listen=listen)) as sim:
        assert sim.connect_url.startswith("tcp:" if listen.startswith("tcp") else "udpout:")
        conn = connect(sim.connect_url)
        hb = conn.messages["HEARTBEAT"]
        assert (hb.type, hb.autopilot, hb.get_srcComponent()) == (
            M.MAV_TYPE_FIXED_WING,
            M.MAV_AUTOPILOT_ARDUPILOTMEGA,
            1,
        )
        assert upload(conn, mission(20)) == M.MAV_MISSION_ACCEPTED
        got = download(conn)
        assert len(got) == 20 and [g.x for g in got[1:]] == [LAT + 2000 * i for i in range(1, 20)]
        assert {g.frame for g in got[1:]} == {M.MAV_FRAME_GLOBAL_RELATIVE_ALT}
        assert [i.x for i in sim.mission()] == [g.x for g in got]
        conn.close()


def test_several_tcp_clients_at_once_and_one_after_another():
    with Sitl(config()) as sim:
        a, b = connect(sim.connect_url, sysid=255), connect(sim.connect_url, sysid=250)
        assert upload(a, mission(5)) == M.MAV_MISSION_ACCEPTED
        assert len(download(b)) == 5
        a.close()
        b.close()
        c = connect(sim.connect_url)  # the server survived both leaving
        assert len(download(c)) == 5
        c.close()


def test_second_gcs_denied_mid_upload_over_the_wire():
    with Sitl(config()) as sim:
        a, b = connect(sim.connect_url, sysid=255), connect(sim.connect_url, sysid=250)
        a.mav.mission_count_send(1, 1, 5, 0)
        assert a.recv_match(type="MISSION_REQUEST", blocking=True, timeout=3) is not None
        b.mav.mission_count_send(1, 1, 5, 0)
        ack = b.recv_match(
            type="MISSION_ACK", blocking=True, timeout=3, condition="MISSION_ACK.target_system==250"
        )
        assert ack is not None and ack.type == M.MAV_MISSION_DENIED


def test_commands_autopilot_version_home_and_unsupported():
    with Sitl(config()) as sim:
        conn = connect(sim.connect_url)
        assert (
            command(conn, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result
            == M.MAV_RESULT_ACCEPTED
        )
        version = conn.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=3)
        assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        assert (
            command(conn, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION).result
            == M.MAV_RESULT_ACCEPTED
        )
        home = conn.recv_match(type="HOME_POSITION", blocking=True, timeout=3)
        assert home.latitude == LAT and home.longitude == LON
        assert command(conn, 31337).result == M.MAV_RESULT_UNSUPPORTED


def test_no_space_in_boot_window_and_after_reboot():
    with Sitl(config(boot_no_space_s=30.0)) as sim:
        conn = connect(sim.connect_url)
        assert upload(conn, mission(3)) == M.MAV_MISSION_NO_SPACE
    with Sitl(config(boot_no_space_s=0.0)) as sim:
        conn = connect(sim.connect_url)
        assert upload(conn, mission(3)) == M.MAV_MISSION_ACCEPTED
        sim.reboot()
        assert len(sim.mission()) == 3


def test_client_that_left_mid_upload_can_reconnect_and_start_over():
    with Sitl(config()) as sim:
        first = connect(sim.connect_url)
        first.mav.mission_count_send(1, 1, 6, 0)
        assert first.recv_match(type="MISSION_REQUEST", blocking=True, timeout=3) is not None
        first.close()  # gone mid-upload; the vehicle still waits for it (8 s, like ArduPilot)
        again = connect(sim.connect_url)  # same sysid/compid: allowed to restart at once
        assert upload(again, mission(4)) == M.MAV_MISSION_ACCEPTED
        assert len(sim.mission()) == 4
        stranger = connect(sim.connect_url, sysid=200)
        assert upload(stranger, mission(3)) == M.MAV_MISSION_ACCEPTED  # nothing in progress any more


def test_a_crash_in_the_simulator_loop_closes_the_link_and_stop_raises_it():
    from gcs.link import LinkError, open_link
    from sitl import SitlCrashed

    sim = Sitl(config())
    sim.start()
    link = open_link(sim.connect_url, timeout_s=5)

    def broken_telemetry(sim_s):
        raise ZeroDivisionError("telemetry bug")

    with sim._lock:
        sim.autopilot.telemetry = broken_telemetry
    assert sim.wait_event("crash", timeout=5) is not None
    with pytest.raises(LinkError, match="closed the connection"):
        while link.recv(5.0) is not None:  # what was already on its way, then the close
            pass
    link.close()
    with pytest.raises(SitlCrashed, match="telemetry bug") as caught:
        sim.stop()
    assert isinstance(caught.value.__cause__, ZeroDivisionError)
    sim.stop()  # stopping again is quiet


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_preloaded_survey_reads_back_at_boot(autopilot):
    from sitl.sample_missions import survey_mission

    with Sitl(config(autopilot=autopilot, preload=12)) as sim:
        conn = connect(sim.connect_url)
        got = download(conn)
        conn.close()
    want = survey_mission(12, lat=sim.home[0], lon=sim.home[1])
    assert len(got) == 12 and [g.command for g in got] == [w.command for w in want]
    assert [(g.x, g.y) for g in got[1:]] == [(w.x, w.y) for w in want[1:]]
    with pytest.raises(ValueError, match="preload must be 0 or a mission of 3 to 5000 items, not 2"):
        config(preload=2)
