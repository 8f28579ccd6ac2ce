"""Contacts from an external radar's JSON lines (`gcs fly --radar-udp`), before and during a flight.

Every line is decoded once; a bad one is logged and skipped. What has been heard before the flight
is planned round like the contacts an onboard sensor sights from the start (`heard`, for
gcs.vehicle_starts.with_sighted); during the flight each poll hands the new contacts to the live flight.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from gcs.contacts import Contact, ContactError, ToLocal, decode_json_line
from gcs.flight.event_log import EventLog
from gcs.link import LinePort


class RadarLines:
    def __init__(self, port: LinePort, to_local: ToLocal, log: EventLog,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.port = port
        self.to_local = to_local
        self.log = log
        self.clock = clock
        self.latest: dict[str, Contact] = {}  # every contact heard, its last report

    def poll(self) -> list[Contact]:
        """The contacts in the lines that arrived since the last poll."""
        out = []
        for line in self.port.poll():
            try:
                c = decode_json_line(line, self.clock(), self.to_local)
            except ContactError as exc:
                self.log.write("contact_error", message=str(exc))
                continue
            self.latest[c.id] = c
            out.append(c)
        return out

    def listen(self, seconds: float) -> None:
        """Take what arrives for `seconds` (a radar reports once per sweep)."""
        end = self.clock() + seconds
        while (left := end - self.clock()) > 0:
            if self.port.wait(left):
                self.poll()

    def heard(self, _start: tuple[float, float]) -> list[Contact]:
        """Every contact heard so far, wherever the vehicle starts (the radar's own positions)."""
        self.poll()
        return list(self.latest.values())
