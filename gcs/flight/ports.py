"""What a live flight is given: the vehicle it follows and the planning steps it calls.

Everything that touches the world comes in through these, so a flight runs in unit tests on fakes
and in the CLI on the real link (`gcs.flight.link_vehicle`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

from gcs.contacts import Contact
from gcs.errors import GcsError
from gcs.flight.hold_circle import Hold
from missions.items import MissionSet
from planning.plan import Plan

State = tuple[float, float, float, float]  # x, y, vx, vy in the local frame
Polygon = tuple[tuple[float, float], ...]

# Said of every failed re-plan: until a new mission is verified the old one is what the vehicle flies.
KEPT = "the vehicle stays on its previous verified mission"


class FlightError(GcsError):
    """The flight could not go on (a verified mission is still on the vehicle unless said otherwise)."""


class ReplanStatus(StrEnum):
    """How one rung of a re-plan ended (gcs/flight/ladder.py). A str: logs keep the value."""

    VERIFIED = "verified"  # uploaded, verified and made current
    ESCAPED = "escaped"  # too close to plan first: the vehicle was sent to a clear hold
    STALE = "stale"  # verified, but the vehicle flew past its start meanwhile: it holds instead
    INFEASIBLE = "infeasible"  # the planner proved there is none (planning.plan.PlanStatus)
    NO_SOLUTION = "no_solution"  # none found in its time
    ERROR = "error"  # the solver failed
    UNSAFE = "unsafe"  # its samples cross an obstacle
    UNFLYABLE = "unflyable"  # its items, flown by a fixed-wing, enter an obstacle
    CONVERT_FAILED = "convert_failed"  # could not become a mission
    UPLOAD_FAILED = "upload_failed"  # refused or lost; the previous mission is back
    UPLOAD_FAILED_UNKNOWN = "upload_failed_unknown"  # and what the vehicle holds is not known
    SET_CURRENT_FAILED = "set_current_failed"  # verified, but the vehicle did not take it up
    NO_POSITION = "no_position"  # no vehicle state to plan from yet


class ReplanFailed(Exception):
    """The planner found no usable plan; `reason` says why (e.g. which constraint family).
    `status` is a ReplanStatus, or a planner's status of the same name (PlanStatus: infeasible,
    no_solution, error); ValueError for anything else."""

    def __init__(self, status: ReplanStatus | str, reason: str):
        super().__init__(reason)
        self.status = ReplanStatus(status)
        self.reason = reason


class VehiclePort(Protocol):
    """What a flight needs from one vehicle; the real one wraps gcs.link and gcs.transfer."""

    name: str
    # Wall time the message recv() last returned was read off the link, when it was kept while a
    # command ran (gcs.flight.link_vehicle); None: it was read just now.
    received_at: float | None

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


@dataclass(frozen=True, kw_only=True)
class Rung:
    """One step of the re-plan ladder: a planner, the margin it plans with, its time cap (wall s)."""

    name: str
    planner: Replanner
    margin: float | None = None  # None: the settings' margin
    time_cap_s: float = 0.4
    quick: bool = False  # takes milliseconds: tried even when the deadline has passed, before a hold
    from_hold: bool = False  # only tried from a hold, where the vehicle waits safely for a slow planner


@dataclass(kw_only=True)
class ReplanRecord:
    contact: Contact
    vehicle_at: tuple[float, float]  # where the vehicle was when the contact arrived
    status: ReplanStatus
    latency_s: float
    plan_time_s: float
    message: str = ""
    plan: Plan | None = None
    rung: str = "milp"  # which step of the ladder
    resume: bool = False  # a re-plan from a hold (latency counted from the attempt, not the contact)
