"""What a live flight is given: the vehicle it follows and the planning steps it calls.

Everything that touches the world comes in through these, so a flight runs in unit tests on fakes
and in the CLI on the real link (`gcs.flight.link_vehicle`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from gcs.errors import GcsError
from gcs.fallback import Hold
from missions.items import MissionSet
from planning.plan import Plan

State = tuple[float, float, float, float]  # x, y, vx, vy in the local frame
Polygon = tuple[tuple[float, float], ...]

# Said of every failed re-plan: until a new mission is verified the old one is what the vehicle flies.
KEPT = "the vehicle stays on its previous verified mission"


class FlightError(GcsError):
    """The flight could not go on (a verified mission is still on the vehicle unless said otherwise)."""


class ReplanFailed(Exception):
    """The planner found no usable plan; `reason` says why (e.g. which constraint family)."""

    def __init__(self, status: str, reason: str):
        super().__init__(reason)
        self.status = status
        self.reason = reason


class VehiclePort(Protocol):
    """What a flight needs from one vehicle; the real one wraps gcs.link and gcs.transfer."""

    name: str

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        """Upload transactionally and verify; return seconds taken. Raise GcsError if unverified
        (the session has then restored or kept the previous mission). `backup`: what the vehicle is
        known to hold (verified by us), so it need not be read back first."""
        ...

    def set_current(self, seq: int) -> None: ...

    def hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        """Make the vehicle hold now without a mission upload: loiter at (lat, lon) in GUIDED
        (MAV_CMD_DO_REPOSITION) or RTL, as `hold.kind` says. GcsError if it refuses."""
        ...

    def set_mode(self, mode: str) -> None: ...

    def recv(self, timeout: float) -> Any | None:
        """Next message from the vehicle (pymavlink message) or None on timeout."""
        ...


class Replanner(Protocol):
    """(start state, polygons to avoid, wall-time limit s, scenario waypoints already flown past)
    -> Plan whose first sample is `start`, or ReplanFailed."""

    def __call__(self, start: State, avoid: Sequence[Polygon], time_limit: float | None = None,
                 visited: frozenset[int] = frozenset()) -> Plan: ...


# Plan -> (missions, mission seq -> plan sample index)
Converter = Callable[[Plan], tuple[MissionSet, Mapping[int, int]]]
# (plan, true polygons) -> None, or a sentence saying why the plan is unsafe
SafetyCheck = Callable[[Plan, Sequence[Polygon]], str | None]
# (local x, y) -> (lat, lon)
ToGlobal = Callable[[float, float], tuple[float, float]]
