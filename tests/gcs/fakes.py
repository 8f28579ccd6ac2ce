"""A fake clock and sender for driving the sans-IO transfer machines; nothing sleeps."""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.transfer import wire
from missions.items import RawItem

TARGET = (1, 1)


class Harness:
    """Holds the operation, the fake time and everything it sent."""

    def __init__(self, op_class: type, **kwargs: Any) -> None:
        self.now = 100.0
        self.sent: list[Any] = []
        self.history: list[Any] = []  # everything ever sent, kept by take()
        self.progress: list[tuple[int, int]] = []
        self.op = op_class(
            target=TARGET, send=self.sent.append, progress=lambda d, t: self.progress.append((d, t)), **kwargs
        )
        self.op.start(self.now)

    def take(self) -> list[Any]:
        out, self.sent[:] = list(self.sent), []
        self.history.extend(out)
        return out

    def feed(self, msg: Any) -> list[Any]:
        self.op.on_message(msg, self.now)
        return self.take()

    def advance(self, seconds: float) -> list[Any]:
        self.now += seconds
        self.op.on_tick(self.now)
        return self.take()


def items(n: int, mission_type: int = 0) -> list[RawItem]:
    return [
        RawItem(
            seq=i, frame=3, command=16, x=473977420 + i, y=85455940 + i, z=50.0 + i, mission_type=mission_type
        )
        for i in range(n)
    ]


def request(seq: int, mission_type: int = 0, legacy: bool = True) -> Any:
    cls = mavlink.MAVLink_mission_request_message if legacy else mavlink.MAVLink_mission_request_int_message
    return cls(255, 190, seq, mission_type)


def ack(result: int, mission_type: int = 0) -> Any:
    return mavlink.MAVLink_mission_ack_message(255, 190, result, mission_type)


def count(n: int, mission_type: int = 0) -> Any:
    return mavlink.MAVLink_mission_count_message(255, 190, n, mission_type)


def item_msg(item: RawItem) -> Any:
    return wire.item_message(item, (255, 190))


def types(msgs: list[Any]) -> list[str]:
    return [m.get_type() for m in msgs]


def run_out(h: Harness, step: float = 0.25, limit: int = 100) -> None:
    """Advance the fake clock until the operation gives up."""
    for _ in range(limit):
        if h.op.finished:
            return
        h.advance(step)
