"""Building inbound messages for sans-IO tests without sockets."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from missions.items import RawItem
from sitl.mission_server import Peer

GCS = Peer(link=0, sysid=255, compid=190)
OTHER_GCS = Peer(link=1, sysid=254, compid=190)
HOME = (67.28, 14.40, 12.34)
LAT, LON = 672800000, 144000000


class FakeClock:
    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, seconds: float) -> None:
        self.t += seconds


def item_int(
    seq: int,
    command: int = 16,
    frame: int = 6,
    x: int = LAT,
    y: int = LON,
    z: float = 50.0,
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    mission_type: int = 0,
    current: int = 0,
) -> mav.MAVLink_mission_item_int_message:
    return mav.MAVLink_mission_item_int_message(
        1, 1, seq, frame, command, current, 1, *params, x, y, z, mission_type
    )


def raw(msg: mav.MAVLink_mission_item_int_message) -> RawItem:
    return RawItem(
        seq=msg.seq,
        frame=msg.frame,
        command=msg.command,
        param1=msg.param1,
        param2=msg.param2,
        param3=msg.param3,
        param4=msg.param4,
        x=msg.x,
        y=msg.y,
        z=msg.z,
        mission_type=msg.mission_type,
    )


def types(sends: list) -> list[str]:
    return [s.msg.get_type() for s in sends]


def ack_of(sends: list) -> int | None:
    acks = [s.msg.type for s in sends if s.msg.get_type() == "MISSION_ACK"]
    return acks[-1] if acks else None
