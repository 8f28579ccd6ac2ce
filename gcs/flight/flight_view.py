"""FlightView: the one flight that ladder.py, hold.py and prediction.py act on, as they see it.

`LiveFlight` (live.py) is the flight and calls those modules; they take this protocol instead of
importing it, so imports run one way (live -> ladder -> hold, prediction -> flight_view). Every name
here is a public field or method of LiveFlight. The fields are read, never set: what a re-plan
changes (the mission adopted and made current, a hold begun or tried from, waypoints passed, the
record kept, what it took) the flight is asked to apply, so its own bookkeeping stays in one place.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from gcs.contacts import Contact, ContactTracker, VehiclePose
from gcs.flight.event_log import EventLog
from gcs.flight.hold_circle import Hold, HoldState
from gcs.flight.ports import (
    Converter,
    Polygon,
    Replanner,
    ReplanRecord,
    Rung,
    SafetyCheck,
    State,
    ToGlobal,
    VehiclePort,
)
from gcs.flight.replan_timings import ReplanTimings
from gcs.flight.settings import ReplanSettings
from gcs.flight.vehicle_clock import VehicleClock
from gcs.flight.wind_watch import WindWatch
from missions.items import MissionSet
from planning.plan import Plan, UavPath
from planning.tracking import Guidance


class FlightView(Protocol):
    # what the flight was given
    vehicle: VehiclePort
    replanner: Replanner
    fallbacks: Sequence[Rung]
    converter: Converter
    safety: SafetyCheck
    tracker: ContactTracker
    to_global: ToGlobal | None
    guidance: Guidance | None
    settings: ReplanSettings
    log: EventLog
    say: Callable[[str], None]
    clock: Callable[[], float]
    known_polygons: Sequence[Polygon]
    in_place: bool
    # what it flies and has flown
    plan: Plan
    index_map: Mapping[int, int]
    missions: MissionSet
    visited_waypoints: set[int]
    pose: VehiclePose | None
    velocity: tuple[float, float]
    current_seq: int
    wind: WindWatch
    vehicle_clock: VehicleClock
    # what the re-plans measured and decided
    timings: ReplanTimings
    first_conflict: dict[str, float]
    holding: HoldState | None

    def take(self, msg: Any) -> None: ...

    def adopt(self, plan: Plan, index_map: Mapping[int, int], missions: MissionSet) -> None: ...

    def now_flying(self, seq: int) -> None: ...

    def hold_for(self, hold: Hold, contact: Contact) -> None: ...

    def try_from_hold(self) -> int: ...

    def give_up(self, why: str) -> None: ...

    def passed(self, waypoints: set[int]) -> None: ...

    def keep(self, record: ReplanRecord) -> None: ...

    def drain(self, limit: int = 64) -> None: ...

    def clock_rate(self) -> float: ...

    def stale_s(self) -> float: ...

    def vehicle_now(self) -> float: ...

    def truth(self) -> list[Polygon]: ...

    def flown_path(self) -> UavPath: ...

    def remaining_path(self) -> list[tuple[float, float]]: ...

    def climb_out_end(self) -> tuple[int, State] | None: ...

    def first_item_ahead(self, plan: Plan | None = None, index_map: Mapping[int, int] | None = None,
                         at: tuple[float, float] | None = None) -> int: ...
