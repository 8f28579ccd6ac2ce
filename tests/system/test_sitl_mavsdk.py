"""Cross-check of the simulator with a client nobody here wrote: MAVSDK's in-process `mavsdk` 4.x wheel.

Pinned observations (MAVSDK v4.1.0):
- with an ArduPilot HEARTBEAT, MAVSDK answers the legacy MISSION_REQUEST with MISSION_ITEM_INT, so
  mission_raw upload works against ArduPlane's request style and download reads back what the vehicle
  stores (seq 0 = home, frame 6 -> 3);
- with a PX4 HEARTBEAT but legacy MISSION_REQUESTs, MAVSDK answers every MISSION_REQUEST with
  MISSION_ACK UNSUPPORTED, so an upload never completes. The "UNSUPPORTED" seen in an early trial
  is therefore MAVSDK's reaction to a non-ArduPilot autopilot asking with MISSION_REQUEST.
"""

from __future__ import annotations

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402

from sitl import Sitl, SitlConfig  # noqa: E402

LAT, LON = 672800000, 144000000
MAV_MISSION_UNSUPPORTED = 3


def items(n: int) -> list:
    return [
        MissionItem(
            seq=i,
            frame=6 if i else 0,
            command=16,
            current=int(i == 0),
            autocontinue=1,
            param1=0,
            param2=10.4 if i else 0,
            param3=0,
            param4=0,
            x=LAT + 1000 * i,
            y=LON,
            z=50.0 if i else 0.0,
            mission_type=0,
        )
        for i in range(n)
    ]


def connect(sim: Sitl) -> tuple[Mavsdk, object]:
    host, port = sim.transport.address
    sdk = Mavsdk(Configuration.create_manual(245, 190, True))
    scheme = "tcpout" if sim.config.listen.startswith("tcp") else "udpout"
    sdk.add_any_connection_with_handle(f"{scheme}://{host}:{port}")
    system = sdk.first_autopilot(5.0)
    assert system is not None, "MAVSDK did not discover the simulated vehicle"
    return sdk, system


@pytest.mark.parametrize(
    ("autopilot", "listen"),
    [("ardupilot", "tcpin:127.0.0.1:0"), ("px4", "tcpin:127.0.0.1:0"), ("ardupilot", "udpin:127.0.0.1:0")],
)
def test_mavsdk_discovers_uploads_and_downloads(autopilot, listen):
    with Sitl(SitlConfig(listen=listen, boot_no_space_s=0.0, autopilot=autopilot)) as sim:
        sdk, system = connect(sim)
        try:
            assert system.get_system_id() == 1
            assert system.autopilot_type().name.lower() == autopilot
            mission = MissionRaw(system)
            mission.upload_mission(items(6))
            got = mission.download_mission()
        finally:
            sdk.destroy()
        assert [g.x for g in got] == [LAT + 1000 * i for i in range(6)]
        stored = sim.mission()
        if autopilot == "ardupilot":
            assert [g.frame for g in got[1:]] == [3] * 5 and got[1].param2 == 10.0  # ArduPlane's storage
            assert stored[0].z == 0.0
        else:
            assert [g.frame for g in got[1:]] == [6] * 5 and got[1].param2 == pytest.approx(10.4)
        # MAVSDK acknowledged the download and never complained.
        assert [e["result"] for e in sim.events("gcs_mission_ack")] == [0]


def test_mavsdk_refuses_legacy_mission_request_from_a_non_ardupilot_vehicle():
    config = SitlConfig(
        listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0, autopilot="px4", legacy_requests=True
    )
    with Sitl(config) as sim:
        sdk, system = connect(sim)
        try:
            mission = MissionRaw(system)
            mission.upload_mission_async(items(3), lambda *args: None)
            complaint = sim.wait_event("gcs_mission_ack", timeout=5.0)
            mission.cancel_mission_upload()
        finally:
            sdk.destroy()
        assert complaint is not None and complaint["result"] == MAV_MISSION_UNSUPPORTED
        assert len(sim.mission()) == 0
