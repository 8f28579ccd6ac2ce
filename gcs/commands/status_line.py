"""A status that keeps changing (a solve's incumbent, a transfer's item count), fit for where it goes.

On a terminal it is redrawn in place. Into a file or a pipe, carriage returns run every state into
one unreadable line, so there each state is a line of its own: at most one per `every_s`, and
the last state of each phase always, once.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO


class StatusLine:
    def __init__(self, stream: TextIO | None = None, *, every_s: float = 5.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        # sys.stderr when called, not when imported: a test's captured stream is closed after it
        self.stream = sys.stderr if stream is None else stream
        self.terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s
        self.clock = clock
        self._last_at: float | None = None
        self._shown = ""  # the text last written
        self._pending = ""  # the latest text, written or not

    def show(self, text: str) -> None:
        self._pending = text
        now = self.clock()
        if self.terminal:
            self._write(f"\r{text}")
            self._shown = text
        elif self._last_at is None or now - self._last_at >= self.every_s:
            self._write(f"{text}\n")
            self._shown, self._last_at = text, now

    def end(self) -> None:
        """The phase is over: its last state is on the screen or in the log, and a new line starts."""
        if self.terminal:
            if self._shown:
                self._write("\n")
        elif self._pending and self._pending != self._shown:
            self._write(f"{self._pending}\n")
        self._shown = self._pending = ""
        self._last_at = None

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()
