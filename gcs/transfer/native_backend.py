"""Our own transfer backend: the sans-IO operations driven by a Link's receive-with-timeout."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from gcs.link import Link, LinkError
from gcs.transfer.base import Operation, Progress, TransferConfig
from gcs.transfer.clear import Clear
from gcs.transfer.download import Download
from gcs.transfer.results import TransferError, TransferErrorKind
from gcs.transfer.set_current import SetCurrent
from gcs.transfer.upload import Upload
from missions.items import RawItem

# Download requests in flight on ArduPilot, which answers any seq at any time: enough to keep a
# 57600-baud radio with 100 ms latency busy (about 23 items per round trip).
ARDUPILOT_WINDOW = 32
ARDUPILOT_PUSH_AHEAD = 8  # items pushed past a lost request (ArduPilot only; see TransferConfig)
ARDUPILOT_UPLOAD_WINDOW = 16  # items in flight ahead of requests (ArduPilot only; see TransferConfig)
# How long each autopilot waits before re-requesting an upload item (see TransferConfig):
# MissionItemProtocol::update() and MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT in mavlink_mission.cpp.
VEHICLE_RESEND_S = {"ardupilot": 1.0, "px4": 0.25}


class NativeBackend:
    name = "native"

    def __init__(
        self, link: Link, config: TransferConfig | None = None, window: int | None = None, *,
        strict: bool = False,
    ) -> None:
        """`strict`: only answer the vehicle's requests and ask for one item at a time, as the mission
        protocol describes, even on ArduPilot (for links or firmware where pipelining misbehaves)."""
        if link.vehicle is None:
            raise ValueError("the link has no vehicle yet; call wait_vehicle() first")
        self.link = link
        self.autopilot = link.vehicle.autopilot
        self.config = config or TransferConfig()
        ardupilot = self.autopilot == "ardupilot" and not strict
        if window is None:
            window = ARDUPILOT_WINDOW if ardupilot else 1
        if ardupilot and self.config.push_ahead == 0:
            self.config = dataclasses.replace(self.config, push_ahead=ARDUPILOT_PUSH_AHEAD)
        if ardupilot and self.config.upload_window == 1:
            self.config = dataclasses.replace(self.config, upload_window=ARDUPILOT_UPLOAD_WINDOW)
        if self.config.vehicle_resend_s is None and self.autopilot in VEHICLE_RESEND_S:
            self.config = dataclasses.replace(self.config, vehicle_resend_s=VEHICLE_RESEND_S[self.autopilot])
        self._download_config = dataclasses.replace(self.config, window=window)
        self.last_opaque_id: int | None = None  # of the last upload or download (see Operation)
        self.rtt_s: float | None = None  # the last measured round trip of an opening exchange
        self._cutoff: float | None = None

    def clock(self) -> float:
        return self.link.clock()

    def budget_s(self, n_items: int) -> float:
        return self.config.budget_s(n_items, self.rtt_s)

    def limit_to(self, at: float | None) -> None:
        self._cutoff = at

    def upload(
        self, items: Sequence[RawItem], mission_type: int = 0, progress: Progress | None = None
    ) -> None:
        op = Upload(items, **self._common(mission_type, progress))
        self.last_opaque_id = None
        self._run(op)
        self.last_opaque_id = op.opaque_id

    def download(self, mission_type: int = 0, progress: Progress | None = None) -> list[RawItem]:
        op = Download(**self._common(mission_type, progress, self._download_config))
        self.last_opaque_id = None
        self._run(op)
        self.last_opaque_id = op.opaque_id
        return op.items

    def clear(self, mission_type: int = 0) -> None:
        self._run(Clear(**self._common(mission_type, None)))

    def set_current(self, seq: int) -> None:
        self._run(SetCurrent(seq, **self._common(0, None)))

    def _common(
        self, mission_type: int, progress: Progress | None, config: TransferConfig | None = None
    ) -> dict:
        return dict(
            target=self.link.vehicle.target, mission_type=mission_type, send=self.link.send,
            config=config or self.config, progress=progress,
        )

    def _run(self, op: Operation) -> None:
        """Feed the operation every message and tick until it finishes; the wait is the link's select."""
        clock = self.link.clock
        if self._cutoff is not None:
            op.cutoff = self._cutoff
        op.start(clock())
        try:
            while not op.finished:
                msg = self.link.recv(max(0.0, op.wake_at - clock()))
                if msg is not None:
                    op.on_message(msg, clock())
                op.on_tick(clock())
        except LinkError as exc:
            _cancel_quietly(op)
            raise TransferError(f"{exc} The {op.name} did not finish.", kind=TransferErrorKind.LINK) from exc
        except BaseException:
            _cancel_quietly(op)  # Ctrl-C: tell the vehicle so it does not wait for us
            raise
        self.rtt_s = op.rtt_s if op.rtt_s is not None else self.rtt_s
        if op.error is not None:
            raise op.error


def _cancel_quietly(op: Operation) -> None:
    try:
        op.cancel()
    except LinkError:
        pass  # the link is gone; the vehicle's own timeout ends its side
