"""The real vehicle port: a gcs.link.Link with the transactional upload and MAVLink commands."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from gcs import mav_command
from gcs.flight.hold_circle import Hold
from gcs.flight.ports import FlightError
from gcs.flight.vehicle_limits import VehicleLimits
from gcs.link import Link
from gcs.transfer.native_backend import NativeBackend
from gcs.transfer.session import TransactionalUpload
from missions.items import MissionSet

# What the flight follows (gcs/flight/live.py handle): read off the link while an upload, a
# set-current or a hold command waits for its own replies, and handed out by recv afterwards. Dropped,
# the flight would plan its next step from a position as old as the planning and upload before it
# (at a simulator's speed-up 12: 5 s of flight, and a re-plan started 100 m behind the vehicle).
# Not states the vehicle repeats (HEARTBEAT's mode, MISSION_CURRENT): replayed after a set-current or a
# mode change they would undo it until the next one. Commands that pass messages on themselves
# (arm, mode) drop what is kept: it is older than what they passed.
FLIGHT_MESSAGES = frozenset({"GLOBAL_POSITION_INT", "OBSTACLE_DISTANCE_3D", "ADSB_VEHICLE",
                             "MISSION_ITEM_REACHED", "STATUSTEXT", "WIND"})
BACKLOG_MAX = 2000


class LinkVehicle:
    """VehiclePort over a gcs.link.Link: transactional upload, set-current, arm and mode commands."""

    def __init__(self, link: Link, *, name: str, state_dir: Path, say: Callable[[str], None] | None = None,
                 backend: Any | None = None, deadline_s: float | None = None) -> None:
        self.link = link
        self.deadline_s = deadline_s  # of each upload transaction (None: derived)
        self.limits: VehicleLimits | None = None  # the vehicle's own limits and tuning, once read
        self.name = name
        self.backend = backend or NativeBackend(link)
        self.state_dir = Path(state_dir)
        self.say = say
        self.last_report: Any = None
        self._backlog: deque[tuple[float, Any]] = deque(maxlen=BACKLOG_MAX)
        # Wall time the message recv last returned was read off the link, if it was kept for a
        # while (None: just read): a fix's age counts from then.
        self.received_at: float | None = None

    @contextmanager
    def _passing(self, on_message: Callable[[Any], None] | None) -> Iterator[None]:
        """Around a command that hands the vehicle's messages to `on_message`, if given: what was
        kept before is older than what it hands on, and dropped. Without one, messages are kept."""
        if on_message is None:
            with self._keeping():
                yield
            return
        self._backlog.clear()
        yield

    @contextmanager
    def _keeping(self) -> Iterator[None]:
        """Keep the flight's messages the link reads meanwhile, for recv."""
        def keep(msg: Any) -> None:
            if msg.get_type() in FLIGHT_MESSAGES:
                self._backlog.append((self.link.clock(), msg))

        self.link.observer = keep
        try:
            yield
        finally:
            self.link.observer = None

    def upload(self, missions: MissionSet, backup: MissionSet | None = None) -> float:
        t0 = self.link.clock()
        # In flight every re-plan's latency counts (thesis 4.2: the vehicle keeps flying while we
        # plan); reading back a mission we verified seconds ago would add a whole download.
        # The first upload is a whole planned set: it also clears a fence or rally points left from
        # an earlier mission that this plan does not have. In flight only the mission changes.
        session = TransactionalUpload(self.backend, state_dir=self.state_dir, say=self.say,
                                      vehicle_name=self.name, known_backup=backup,
                                      replace_all=backup is None,
                                      deadline_s=self.deadline_s)
        with self._keeping():
            self.last_report = session.run(missions)
        return self.link.clock() - t0

    def set_current(self, seq: int) -> None:
        with self._keeping():
            self.backend.set_current(seq)

    def hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        with self._keeping():
            self._hold(hold, lat, lon, alt, radius)

    def _hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        if hold.kind == "rtl":
            mav_command.command_long(self.link, mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (),
                                      what="return to launch", timeout_s=0.5, retries=4)
            return
        if not (math.isfinite(lat) and math.isfinite(lon)):
            raise FlightError("No local-to-global conversion was given, so no hold point can be sent.")
        # ArduPlane DO_REPOSITION: param2 bit 0 switches to GUIDED; param3 the loiter radius, negative
        # for counter-clockwise as in its loiter items. COMMAND_INT only: the position needs 1e-7 deg.
        # Telemetry arriving meanwhile (a few ms) is not passed on: the next fix replaces it.
        mav_command.command_int(self.link, mavutil.mavlink.MAV_CMD_DO_REPOSITION,
                                 (-1.0, 1.0, -radius if hold.ccw else radius, math.nan),
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), alt, what="hold at a point",
                                 timeout_s=0.5, retries=4)

    def set_mode(self, mode: str, on_message: Callable[[Any], None] | None = None) -> None:
        with self._passing(on_message):
            mav_command.set_mode(self.link, mode, on_message=on_message)

    def confirm_mode(self, mode: str, on_message: Callable[[Any], None] | None = None,
                     within_s: float = 5.0) -> None:
        """Until the vehicle reports `mode` (mav_command.confirm_mode); CommandError otherwise."""
        with self._passing(on_message):
            mav_command.confirm_mode(self.link, mode, within_s=within_s, on_message=on_message)

    def disarm(self, on_message: Callable[[Any], None] | None = None) -> None:
        with self._passing(on_message):
            mav_command.disarm(self.link, on_message=on_message)

    def recv(self, timeout: float) -> Any | None:
        if self._backlog:
            self.received_at, msg = self._backlog.popleft()
            return msg
        self.received_at = None
        return self.link.recv(timeout)

    def arm(self, on_message: Callable[[Any], None] | None = None, wait_s: float = 0.0) -> None:
        """Arm; refusals are asked again for up to wait_s (pre-arm checks still settling)."""
        say = self.say or (lambda _text: None)
        with self._passing(on_message):
            mav_command.arm(self.link, on_message=on_message, wait_s=wait_s,
                             on_retry=lambda why: say(f"{self.name}: {why} Asking again."))

    def close(self) -> None:
        self.link.close()
