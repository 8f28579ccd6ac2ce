from __future__ import annotations

import math

import pytest

from missions.items import RawItem


def same_items(a, b) -> bool:
    """Item lists equal field by field, NaN equal to NaN (MAVLink's "unset")."""
    if len(a) != len(b):
        return False
    for p, q in zip(a, b, strict=True):
        for name in vars(p):
            u, v = getattr(p, name), getattr(q, name)
            if isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v):
                continue
            if u != v:
                return False
    return True


def sample_mission() -> list[RawItem]:
    """An ArduPlane mission with awkward values: negative coordinates, 1e-7 steps, NaN yaw."""
    return [
        RawItem(seq=0, frame=0, command=16, current=1, x=672800001, y=144000009, z=13.37),
        RawItem(seq=1, frame=3, command=22, param1=15.0, x=672800001, y=144000009, z=100.0),
        RawItem(seq=2, frame=3, command=16, param2=12.5, param4=float("nan"), x=-335012345,
                y=-1799999999, z=100.123456789),
        RawItem(seq=3, frame=2, command=178, param1=0.0, param2=22.0, param3=-1.0),
        RawItem(seq=4, frame=3, command=18, param1=3, param3=-80.0, x=900000000, y=1800000000, z=1e-9),
        RawItem(seq=5, frame=6, command=16, param1=1.0 / 3.0, x=1, y=-1, z=120.0),
        RawItem(seq=6, frame=2, command=20, autocontinue=0),
    ]


def plan_mission() -> list[RawItem]:
    """sample_mission() as a .plan carries it: home canonical, no `current` flags."""
    items = [RawItem(**{**vars(i), "current": 0}) for i in sample_mission()]
    return items


@pytest.fixture(scope="session")
def mavsdk_mission_raw():
    """MAVSDK's mission_raw plugin bound to an in-process ArduPlane heartbeat (no socket, no server).

    The autopilot type matters: MAVSDK's .plan importer inserts home at seq 0 only for ArduPilot.
    """
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import ardupilotmega as mav

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.subscribe_raw_bytes_to_be_sent(lambda data: None)  # nobody listens on the raw link
    sdk.add_any_connection("raw://")
    packer = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    heartbeat = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                              0, 0, mav.MAV_STATE_STANDBY, 3)
    sdk.pass_received_raw_bytes(heartbeat.pack(packer))
    system = sdk.first_autopilot(5.0)
    assert system is not None, "MAVSDK did not accept the heartbeat"
    plugin = MissionRaw(system)
    yield plugin
    plugin.destroy()
    sdk.destroy()
