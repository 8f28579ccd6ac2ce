"""MAVSDK as a transfer backend: the `mavsdk` 4.x wheel's in-process MissionRaw, behind our Backend.

MAVSDK runs its own mission state machine (and its own sockets, inside the C++ library); we only
translate items and results, so the transactional session (backup, verify, restore), progress and
errors are the same as with our own backend. MAVSDK has no MAVLink signing (MAVSDK#1060) and no
configurable transfer timeouts in this binding.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from gcs.link import LinkError, parse_url
from gcs.transfer.results import MISSION_TYPE_NAME, TransferError, TransferErrorKind
from missions.items import RawItem

# MissionRawResult names -> (our error kind, sentence fragment)
CALLBACK_DEADLINE_S = 60.0
CALLBACK_DEADLINE_PER_ITEM_S = 1.0
RESULT_TEXT = {
    "ERROR": (TransferErrorKind.REJECTED, "reported an error"),
    "TOO_MANY_MISSION_ITEMS": (TransferErrorKind.REJECTED, "has no space for that many items"),
    "BUSY": (TransferErrorKind.REJECTED, "is busy with another transfer"),
    "TIMEOUT": (TransferErrorKind.TIMEOUT, "stopped answering"),
    "INVALID_ARGUMENT": (TransferErrorKind.INVALID, "was given an invalid item"),
    "UNSUPPORTED": (TransferErrorKind.REJECTED, "does not support this (MAVSDK got UNSUPPORTED)"),
    "NO_MISSION_AVAILABLE": (TransferErrorKind.REJECTED, "has no mission"),
    "TRANSFER_CANCELLED": (TransferErrorKind.CANCELLED, "cancelled the transfer"),
    "NO_SYSTEM": (TransferErrorKind.LINK, "is not connected"),
    "DENIED": (TransferErrorKind.REJECTED, "denied the transfer"),
    "MISSION_TYPE_NOT_CONSISTENT": (TransferErrorKind.INVALID, "got items of mixed mission types"),
    "INVALID_SEQUENCE": (TransferErrorKind.INVALID, "got items out of sequence"),
    "CURRENT_INVALID": (TransferErrorKind.INVALID, "got an invalid current item"),
    "PROTOCOL_ERROR": (TransferErrorKind.PROTOCOL, "broke the mission protocol"),
    "INT_MESSAGES_NOT_SUPPORTED": (TransferErrorKind.REJECTED, "does not support MISSION_ITEM_INT"),
}


MAVSDK_WARNINGS: list[str] = []  # MAVSDK's own warnings and errors, newest last (its log is global)


def _quiet_log(level: Any, message: str, _file: str | None, _line: int) -> bool:
    """Keep MAVSDK's chatter off stdout; remember what went wrong for our error messages."""
    if int(level) >= 2:
        MAVSDK_WARNINGS.append(message)
        del MAVSDK_WARNINGS[:-50]
    return True


def mavsdk_url(url: str) -> str:
    """Our MAVProxy-style connection string -> MAVSDK's URL form."""
    device, options = parse_url(url)
    kind, _, rest = device.partition(":")
    if kind == "tcp":
        return f"tcpout://{rest}"
    if kind in ("udpin", "udpout"):
        return f"{kind}://{rest}"
    return f"serial://{device}:{options.get('baud', 57600)}"


class MavsdkBackend:
    name = "mavsdk"
    last_opaque_id: int | None = None  # MAVSDK's mission_raw does not pass the vehicle's id on

    def __init__(
        self,
        url: str,
        *,
        timeout_s: float = 10.0,
        source_system: int = 245,
        source_component: int = 190,
        signing_key: str | None = None,
    ) -> None:
        if signing_key is not None:
            raise LinkError("MAVSDK cannot sign MAVLink messages; use --backend native with --signing-key.")
        from mavsdk import Configuration, Mavsdk, log_subscribe

        log_subscribe(_quiet_log)
        from mavsdk.plugins.mission_raw import MissionItem, MissionPlan, MissionRaw, MissionRawResult

        self._Item, self._Plan, self._Result = MissionItem, MissionPlan, MissionRawResult
        try:
            target = mavsdk_url(url)
        except ValueError as exc:
            raise LinkError(f"Cannot use {exc}.") from exc
        self._config = Configuration.create_manual(source_system, source_component, True)
        self._sdk = Mavsdk(self._config)
        try:
            self._sdk.add_any_connection_with_handle(target)
        except Exception as exc:
            self.close()
            raise LinkError(f"MAVSDK cannot open {url}: {exc}.") from exc
        system = self._sdk.first_autopilot(timeout_s)
        if system is None:
            self.close()
            raise LinkError(f"No vehicle heartbeat on {url} within {timeout_s:.1f} s (MAVSDK).")
        self._system = system
        self.sysid = system.get_system_id()
        self.autopilot = system.autopilot_type().name.lower()
        if self.autopilot not in ("ardupilot", "px4"):
            self.autopilot = "other"
        self._mission = MissionRaw(system)
        self._cutoff: float | None = None

    # -- Backend -------------------------------------------------------------------------------
    def clock(self) -> float:
        return time.monotonic()

    def budget_s(self, n_items: int) -> float:
        return CALLBACK_DEADLINE_S + CALLBACK_DEADLINE_PER_ITEM_S * n_items

    def limit_to(self, at: float | None) -> None:
        """Uploads stop at `at`; MAVSDK's downloads run on its own timeouts, which cannot be cut."""
        self._cutoff = at

    def upload(self, items: Sequence[RawItem], mission_type: int = 0,
               progress: Callable[[int, int], None] | None = None) -> None:
        converted = [self._to_mavsdk(item) for item in items]
        if converted and not any(item.current for item in items):
            converted[0].current = 1  # MAVSDK insists on exactly one current item (CURRENT_INVALID)
        total = len(converted)
        if mission_type == 0:
            self._upload_with_progress(converted, total, progress)
            return
        call = self._mission.upload_geofence if mission_type == 1 else self._mission.upload_rally_points
        self._blocking(lambda: call(converted), "upload", mission_type)
        if progress:
            progress(total, total)

    def download(self, mission_type: int = 0,
                 progress: Callable[[int, int], None] | None = None) -> list[RawItem]:
        call = {0: self._mission.download_mission, 1: self._mission.download_geofence,
                2: self._mission.download_rallypoints}[mission_type]
        got = self._blocking(call, "download", mission_type)
        items = [self._from_mavsdk(item, mission_type) for item in got]
        if progress:
            progress(len(items), len(items))  # MAVSDK reports no download progress
        return items

    def clear(self, mission_type: int = 0) -> None:
        # mission_raw clears only the mission and refuses an empty upload (NO_MISSION_AVAILABLE,
        # seen against PX4); the geofence plugin clears a fence; nothing in MAVSDK clears rally points.
        if mission_type == 1:
            from mavsdk.plugins.geofence import Geofence, GeofenceError

            try:
                Geofence(self._system).clear_geofence()
            except GeofenceError as exc:
                name = getattr(getattr(exc.result, "result", None), "name", exc.result)
                raise TransferError(f"The vehicle refused to clear the fence [MAVSDK {name}].",
                                    kind=TransferErrorKind.REJECTED) from exc
            return
        if mission_type == 2:
            raise TransferError("MAVSDK has no way to clear rally points; use --backend native.",
                                kind=TransferErrorKind.INVALID)
        self._blocking(self._mission.clear_mission, "clearing", mission_type)

    def close(self) -> None:
        sdk, self._sdk = getattr(self, "_sdk", None), None
        if sdk is not None:
            sdk.destroy()

    # -- helpers -------------------------------------------------------------------------------
    def _upload_with_progress(self, converted: list, total: int, progress: Callable | None) -> None:
        done = threading.Event()
        outcome: dict[str, Any] = {}

        def on_result(result: Any, data: Any, _user: Any) -> None:
            if result == self._Result.NEXT:
                if progress and data.progress is not None:
                    progress(min(total, round(data.progress * total)), total)
                return
            outcome["result"] = result
            done.set()

        self._mission.upload_mission_with_progress_async(self._Plan(converted), on_result)
        # MAVSDK times its own retries; this deadline only guards against it never calling back.
        allowed = CALLBACK_DEADLINE_S + CALLBACK_DEADLINE_PER_ITEM_S * total
        deadline = time.monotonic() + allowed
        if self._cutoff is not None and self._cutoff < deadline:
            deadline, allowed = self._cutoff, max(0.0, self._cutoff - time.monotonic())
        while not done.wait(0.5):  # woken by MAVSDK's own thread; the timeout keeps Ctrl-C working
            if time.monotonic() > deadline:
                self._mission.cancel_mission_upload()
                raise TransferError(f"MAVSDK never finished the upload of {total} items within "
                                    f"{allowed:.0f} s; it was cancelled.", kind=TransferErrorKind.TIMEOUT)
        if outcome["result"] != self._Result.SUCCESS:
            raise self._error(outcome["result"], "upload", 0)
        if progress:
            progress(total, total)

    def _blocking(self, call: Callable[[], Any], operation: str, mission_type: int) -> Any:
        from mavsdk.plugins.mission_raw import MissionRawError

        try:
            return call()
        except MissionRawError as exc:
            raise self._error(exc.result, operation, mission_type) from exc

    def _error(self, result: Any, operation: str, mission_type: int) -> TransferError:
        kind, text = RESULT_TEXT.get(result.name, (TransferErrorKind.REJECTED, f"answered {result.name}"))
        return TransferError(
            f"The vehicle {text} during {operation} of the {MISSION_TYPE_NAME[mission_type]} "
            f"[MAVSDK {result.name}].", kind=kind,
        )

    def _to_mavsdk(self, item: RawItem) -> Any:
        return self._Item(
            seq=item.seq, frame=item.frame, command=item.command, current=item.current,
            autocontinue=item.autocontinue, param1=item.param1, param2=item.param2, param3=item.param3,
            param4=item.param4, x=item.x, y=item.y, z=item.z, mission_type=item.mission_type,
        )

    @staticmethod
    def _from_mavsdk(item: Any, mission_type: int) -> RawItem:
        return RawItem(
            seq=item.seq, frame=item.frame, command=item.command, current=item.current,
            autocontinue=item.autocontinue, param1=item.param1, param2=item.param2, param3=item.param3,
            param4=item.param4, x=item.x, y=item.y, z=item.z, mission_type=mission_type,
        )

    def __enter__(self) -> MavsdkBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
