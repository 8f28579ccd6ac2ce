"""The flight log: what happened and when, one JSON object a line."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


class EventLog:
    """JSON lines: one object per event, `t` in seconds since the flight log was opened."""

    def __init__(self, path: str | Path | None, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self._t0 = clock()
        self._fh: IO[str] | None = open(path, "w", encoding="utf-8") if path else None  # noqa: SIM115
        self.events: list[dict[str, Any]] = []

    def write(self, type_: str, **fields: Any) -> dict[str, Any]:
        ev = {"t": round(self._clock() - self._t0, 4), "type": type_, **fields}
        self.events.append(ev)
        if self._fh:
            # Flushed per event: a flight cut short still leaves its log up to the last event.
            self._fh.write(json.dumps(ev) + "\n")
            self._fh.flush()
        return ev

    def close(self) -> None:
        if self._fh:
            self._fh.close()
            self._fh = None
