"""One direction of a radio link with faults: loss, duplication, reordering, latency, bandwidth.

Sans-IO: `push(packet, now)` and `pop_due(now)` with the caller's clock, and a seeded
`random.Random`, so the same seed and the same packets give the same deliveries. The bandwidth
model is a SiK-like radio: packets queue behind each other at `bandwidth` bytes/s and are dropped
when the radio's buffer is full; latency is added after transmission.
"""

from __future__ import annotations

import heapq
import random
from dataclasses import dataclass

RADIO_BUFFER_BYTES = 4096
REORDER_DELAY_S = 0.03


@dataclass(frozen=True)
class Faults:
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_ms: float = 0.0
    bandwidth: float | None = None  # bytes per second; None: unlimited

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a probability between 0 and 1, not {value}")
        if self.latency_ms < 0:
            raise ValueError(f"latency_ms must be >= 0, not {self.latency_ms}")
        if self.bandwidth is not None and self.bandwidth <= 0:
            raise ValueError(f"bandwidth must be > 0 bytes/s, not {self.bandwidth}")


class FaultyPipe:
    """Packets in, packets out at their delivery time (or never)."""

    def __init__(self, faults: Faults, rng: random.Random) -> None:
        self.faults = faults
        self._rng = rng
        self._queue: list[tuple[float, int, bytes]] = []
        self._counter = 0
        self._tx_free_at = 0.0
        self._cut_until = float("-inf")
        self.sent = self.delivered = self.lost = 0

    def cut(self, now: float, seconds: float) -> None:
        """Link drop: everything queued and everything pushed in the next `seconds` is lost."""
        self._cut_until = max(self._cut_until, now + seconds)
        self.lost += len(self._queue)
        self._queue.clear()

    def push(self, packet: bytes, now: float) -> None:
        self.sent += 1
        f = self.faults
        if now < self._cut_until:
            self.lost += 1
            return
        start = now
        if f.bandwidth is not None:
            start = max(now, self._tx_free_at)
            if (start - now) * f.bandwidth + len(packet) > RADIO_BUFFER_BYTES:
                self.lost += 1  # radio buffer full
                return
            self._tx_free_at = start + len(packet) / f.bandwidth
            start = self._tx_free_at
        due = start + f.latency_ms / 1000.0
        # Draw every random number every time so one fault setting does not shift another's sequence.
        lost, dup, late = (
            self._rng.random() < f.loss,
            self._rng.random() < f.duplicate,
            self._rng.random() < f.reorder,
        )
        if lost:
            self.lost += 1
            return
        if late:
            due += REORDER_DELAY_S
        self._enqueue(due, packet)
        if dup:
            self._enqueue(due, packet)

    def _enqueue(self, due: float, packet: bytes) -> None:
        self._counter += 1
        heapq.heappush(self._queue, (due, self._counter, packet))

    def pop_due(self, now: float) -> list[bytes]:
        out = []
        while self._queue and self._queue[0][0] <= now:
            out.append(heapq.heappop(self._queue)[2])
        if now < self._cut_until:
            self.lost += len(out)
            return []
        self.delivered += len(out)
        return out

    def next_due(self) -> float | None:
        return self._queue[0][0] if self._queue else None
