"""The live flight's status for the operator: item, position, speed, contacts, re-plans.

Drawn through StatusLine, so on a terminal it is one line redrawn in place and into a log one line
every few seconds, never carriage returns running together.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TextIO

from gcs.commands.status_line import StatusLine
from gcs.flight import LiveFlight, ReplanStatus


class FlightStatus:
    def __init__(self, stream: TextIO | None = None, *, every_s: float = 5.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.line = StatusLine(stream, every_s=every_s, clock=clock)

    def __call__(self, f: LiveFlight) -> None:
        if f.pose is None:
            return
        v = math.hypot(*f.velocity)
        ok = sum(r.status == ReplanStatus.VERIFIED for r in f.replans)
        self.line.show(f"{f.vehicle.name}: item {f.current_seq}  at ({f.pose.x:7.1f}, {f.pose.y:7.1f}) m  "
                       f"{v:4.1f} m/s  contacts {len(f.contacts)}  re-plans {ok}/{len(f.replans)}")

    def done(self) -> None:
        self.line.end()
