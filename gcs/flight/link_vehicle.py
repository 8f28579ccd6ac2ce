"""The real vehicle port: a gcs.link.Link with the transactional upload and MAVLink commands."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from gcs import commands_mav
from gcs.fallback import Hold
from gcs.flight.ports import FlightError
from gcs.flight.vehicle_limits import VehicleLimits
from gcs.link import Link
from gcs.transfer.native_backend import NativeBackend
from gcs.transfer.session import TransactionalUpload
from missions.items import MissionSet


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
        self.last_report = session.run(missions)
        return self.link.clock() - t0

    def set_current(self, seq: int) -> None:
        self.backend.set_current(seq)

    def hold(self, hold: Hold, lat: float, lon: float, alt: float, radius: float) -> None:
        if hold.kind == "rtl":
            commands_mav.command_long(self.link, mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, (),
                                      what="return to launch", timeout_s=0.5, retries=4)
            return
        if not (math.isfinite(lat) and math.isfinite(lon)):
            raise FlightError("No local-to-global conversion was given, so no hold point can be sent.")
        # ArduPlane DO_REPOSITION: param2 bit 0 switches to GUIDED; param3 the loiter radius, negative
        # for counter-clockwise as in its loiter items. COMMAND_INT only: the position needs 1e-7 deg.
        # Telemetry arriving meanwhile (a few ms) is not passed on: the next fix replaces it.
        commands_mav.command_int(self.link, mavutil.mavlink.MAV_CMD_DO_REPOSITION,
                                 (-1.0, 1.0, -radius if hold.ccw else radius, math.nan),
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), alt, what="hold at a point",
                                 timeout_s=0.5, retries=4)

    def set_mode(self, mode: str, on_message: Callable[[Any], None] | None = None) -> None:
        commands_mav.set_mode(self.link, mode, on_message=on_message)

    def confirm_mode(self, mode: str, on_message: Callable[[Any], None] | None = None,
                     within_s: float = 5.0) -> None:
        """Until the vehicle reports `mode` (commands_mav.confirm_mode); CommandError otherwise."""
        commands_mav.confirm_mode(self.link, mode, within_s=within_s, on_message=on_message)

    def disarm(self, on_message: Callable[[Any], None] | None = None) -> None:
        commands_mav.disarm(self.link, on_message=on_message)

    def recv(self, timeout: float) -> Any | None:
        return self.link.recv(timeout)

    def arm(self, on_message: Callable[[Any], None] | None = None, wait_s: float = 0.0) -> None:
        """Arm; refusals are asked again for up to wait_s (pre-arm checks still settling)."""
        say = self.say or (lambda _text: None)
        commands_mav.arm(self.link, on_message=on_message, wait_s=wait_s,
                         on_retry=lambda why: say(f"{self.name}: {why} Asking again."))

    def close(self) -> None:
        self.link.close()
