"""Transactional upload: back up what the vehicle holds, upload, verify by reading back, else restore.

Nothing is called uploaded until a fresh download compares equal (gcs/transfer/compare.py). If the
new mission cannot be verified after `attempts` tries, or before the transaction's deadline, the
backup goes back on and is itself verified, and the error says which of the two the vehicle now
holds. The deadline covers the new lists' uploads and read-backs: given (`deadline_s`), or derived
from the item counts and the link's measured round trip (`Backend.budget_s`). A vehicle that
answers nothing at all is not sent the same again: one silent attempt goes straight to the
restore. The restore keeps all its attempts, silent or not: a radio that drops out for a few
seconds must not leave a half-written mission on the vehicle.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol, TypeVar

from gcs.errors import GcsError
from gcs.transfer.compare import Difference, describe, describe_ignored, verify
from gcs.transfer.results import MISSION_TYPE_NAME, TransferError, TransferErrorKind
from gcs.transfer.storage import for_restore
from gcs.transfer.validate import validate_items
from missions.formats import write_mission_file
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, MissionSet, RawItem

SETTLE_READS = 5  # re-reads while the vehicle still reports the previous list (see _read_back)
T = TypeVar("T")
PhaseProgress = Callable[[str, int, int], None]  # (phase, done, total)
Say = Callable[[str], None]


class Backend(Protocol):
    name: str
    autopilot: str
    last_opaque_id: int | None  # the vehicle's id of the list last uploaded or downloaded, if any

    def upload(self, items: Sequence[RawItem], mission_type: int = 0,
               progress: Callable[[int, int], None] | None = None) -> None: ...

    def download(self, mission_type: int = 0,
                 progress: Callable[[int, int], None] | None = None) -> list[RawItem]: ...

    def clear(self, mission_type: int = 0) -> None: ...

    def clock(self) -> float: ...

    def budget_s(self, n_items: int) -> float:
        """The longest one transfer of n items may take on this link."""
        ...

    def limit_to(self, at: float | None) -> None:
        """Stop every transfer from now on at `at` (on `clock`) at the latest; None: no limit."""
        ...


class UploadNotVerified(GcsError):
    """The new mission is not verified on the vehicle; the message says what is there instead."""

    def __init__(self, message: str, report: UploadReport) -> None:
        super().__init__(message)
        self.report = report


@dataclass
class UploadReport:
    verified: bool = False
    attempts: int = 0
    backup_files: list[Path] = field(default_factory=list)
    restored: bool = False
    problems: list[str] = field(default_factory=list)
    # Fields the firmware does not store (verified without them), one sentence per kind.
    ignored: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)


def _by_type(mission_set: MissionSet, replace_all: bool = False) -> dict[int, tuple[RawItem, ...]]:
    """The lists to transfer: the mission always (empty means "no mission"), fence/rally if given,
    or always with `replace_all` (an empty one then clears what the vehicle had)."""
    out = {MISSION_TYPE_MISSION: mission_set.mission}
    if mission_set.fence or replace_all:
        out[MISSION_TYPE_FENCE] = mission_set.fence
    if mission_set.rally or replace_all:
        out[MISSION_TYPE_RALLY] = mission_set.rally
    return out


def _as_set(lists: dict[int, Sequence[RawItem]]) -> MissionSet:
    return MissionSet(
        mission=tuple(lists.get(MISSION_TYPE_MISSION, ())),
        fence=tuple(lists.get(MISSION_TYPE_FENCE, ())),
        rally=tuple(lists.get(MISSION_TYPE_RALLY, ())),
    )


def _with_type(items: Sequence[RawItem], mission_type: int) -> tuple[RawItem, ...]:
    return tuple(item if item.mission_type == mission_type else replace(item, mission_type=mission_type)
                 for item in items)


class TransactionalUpload:
    """One transactional upload of a MissionSet through any Backend."""

    def __init__(
        self,
        backend: Backend,
        *,
        state_dir: Path,
        attempts: int = 2,
        restore_attempts: int = 3,
        progress: PhaseProgress | None = None,
        say: Say | None = None,
        vehicle_name: str = "vehicle",
        known_backup: MissionSet | None = None,
        replace_all: bool = False,
        deadline_s: float | None = None,
    ) -> None:
        if attempts < 1 or restore_attempts < 1:
            raise ValueError("attempts and restore_attempts must be at least 1")
        if deadline_s is not None and not deadline_s > 0:
            raise ValueError("the transaction deadline must be positive")
        self.backend = backend
        self.state_dir = Path(state_dir)
        self.attempts = attempts
        self.restore_attempts = restore_attempts
        self._progress = progress
        self._say = say or (lambda _text: None)
        self.vehicle_name = vehicle_name
        # What the vehicle is known to hold because we verified it there ourselves (an in-flight
        # re-plan replacing its own previous upload): the backup, instead of reading it back first.
        self.known_backup = known_backup
        # A planned MissionSet is the whole truth (plan-and-upload): a fence left from an earlier
        # mission must not stay armed around a new one because the new plan needs none.
        self.replace_all = replace_all
        self.deadline_s = deadline_s
        self._until: float | None = None  # the upload phase's deadline, on the backend's clock
        self._silent = False  # the last transfer heard nothing at all from the vehicle
        self._tried = 0  # upload attempts of the list being uploaded

    def run(self, mission_set: MissionSet) -> UploadReport:
        """Upload and verify; UploadNotVerified (saying what is on the vehicle now) otherwise."""
        wanted = {t: _with_type(items, t) for t, items in _by_type(mission_set, self.replace_all).items()}
        report = UploadReport()
        for mission_type, items in wanted.items():  # all lists, before any is sent
            try:
                validate_items(items, mission_type, self.backend.autopilot)
            except TransferError as exc:
                raise UploadNotVerified(f"{exc} The {self.vehicle_name} still holds its previous mission, "
                                        "fence and rally points.", report) from exc
        backup = self._backup(wanted, report)
        allowed = self.deadline_s
        if allowed is None:  # every attempt's upload and read-back, at the link's own pace
            allowed = sum(2 * self.attempts * self.backend.budget_s(len(items)) for items in wanted.values())
        self._until = self.backend.clock() + allowed
        touched: list[int] = []
        try:
            for mission_type, items in wanted.items():
                touched.append(mission_type)
                if not self._upload_verified(mission_type, items, report):
                    self._limit(None)  # the restore gets its own retries, whatever the time
                    self._restore(backup, touched, report, failed=mission_type)
        finally:
            self._limit(None)
        report.verified = True
        report.counts = {MISSION_TYPE_NAME[t]: len(items) for t, items in wanted.items()}
        return report

    # -- steps ---------------------------------------------------------------------------------
    def _backup(self, wanted: dict[int, Sequence[RawItem]], report: UploadReport) -> dict[int, list[RawItem]]:
        backup: dict[int, list[RawItem]] = {}
        for mission_type in wanted:
            if self.known_backup is not None:
                backup[mission_type] = list(_by_type(self.known_backup).get(mission_type, ()))
                continue
            try:
                backup[mission_type] = self._download(mission_type, "backup")
            except TransferError as exc:
                raise UploadNotVerified(
                    f"Nothing was changed on the {self.vehicle_name}: its current "
                    f"{MISSION_TYPE_NAME[mission_type]} could not be read for a backup ({exc})", report,
                ) from exc
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = self.state_dir / f"backup-{stamp}-{time.monotonic_ns() % 1000000:06d}.waypoints"
        try:
            self.state_dir.mkdir(parents=True, exist_ok=True)
            report.backup_files = write_mission_file(path, _as_set(backup))
        except OSError as exc:
            # Without a backup on disk a failed upload could not be undone: send nothing.
            raise UploadNotVerified(
                f"Nothing was changed on the {self.vehicle_name}: its backup could not be saved in "
                f"{self.state_dir} ({exc.strerror or exc}); give a writable --state-dir.", report,
            ) from exc
        self._say(f"Backup of the {self.vehicle_name}'s mission saved to {report.backup_files[0]}.")
        return backup

    def _upload_verified(self, mission_type: int, items: Sequence[RawItem], report: UploadReport) -> bool:
        name = MISSION_TYPE_NAME[mission_type]
        for attempt in range(1, self.attempts + 1):
            if attempt > 1 and self._stop_trying(report, name):
                return False
            self._tried = attempt
            report.attempts += 1
            self._limit(self._until)
            try:
                self._track(lambda: self.backend.upload(items, mission_type, self._phase(f"upload {name}")))
            except TransferError as exc:
                if exc.kind == TransferErrorKind.INVALID:
                    raise UploadNotVerified(f"{exc} The {self.vehicle_name} still holds its previous "
                                            f"{name}.", report) from exc
                if exc.kind != TransferErrorKind.UNCONFIRMED:
                    self._attempt_failed(report, attempt, name, exc)
                    continue
                self._say(f"{exc} Reading it back.")
            except GcsError:
                raise  # the link itself is gone: a restore could not be sent either
            except Exception as exc:  # noqa: BLE001 - a fault of ours mid-transfer (a bug)
                # The vehicle may hold half of the new list (in place), so restore at once rather
                # than send the same again.
                report.problems.append(f"attempt {attempt}: {type(exc).__name__}: {exc}")
                self._say(f"Upload attempt {attempt} of the {name} broke off: {type(exc).__name__}: {exc}")
                return False
            uploaded_id = self.backend.last_opaque_id
            try:
                readback = self._read_back(mission_type, "verify", uploaded_id)
            except TransferError as exc:
                self._attempt_failed(report, attempt, name, exc)
                continue
            check = verify(items, readback, autopilot=self.backend.autopilot)
            if check.differences and uploaded_id is None:
                # No id to tell a moment-old answer from a wrong one (MAVSDK passes none on): read
                # once more before calling the attempt failed.
                try:
                    check = verify(items, self._download(mission_type, "verify"),
                                   autopilot=self.backend.autopilot)
                except TransferError as exc:
                    self._attempt_failed(report, attempt, name, exc)
                    continue
            differences = check.differences
            if uploaded_id is not None and self.backend.last_opaque_id != uploaded_id:
                differences = [*differences, Difference(-1, "mission id", uploaded_id,
                                                        self.backend.last_opaque_id)]
            if not differences:
                for sentence in describe_ignored(check.ignored, self.backend.autopilot):
                    report.ignored.append(sentence)
                    self._say(sentence)
                return True
            report.problems.append(f"attempt {attempt}: read back differs: {describe(differences)}")
            self._say(f"Upload attempt {attempt} of the {name} read back different: {describe(differences)}.")
        return False

    def _stop_trying(self, report: UploadReport, name: str) -> bool:
        """Whether another attempt is pointless: the deadline passed, or the vehicle is silent."""
        if self._until is not None and self.backend.clock() >= self._until:
            report.problems.append(f"the transaction's deadline ({self._allowed_text()}) passed")
            self._say(f"No more upload attempts of the {name}: the transaction's deadline passed.")
            return True
        if self._silent:
            self._say(f"No more upload attempts of the {name}: the vehicle answered nothing at all.")
            return True
        return False

    def _allowed_text(self) -> str:
        return f"{self.deadline_s:.1f} s" if self.deadline_s is not None else "derived from the item count"

    def _limit(self, at: float | None) -> None:
        self.backend.limit_to(at)

    def _track(self, transfer: Callable[[], T]) -> T:
        """Run one transfer, noting whether the vehicle said nothing at all during it."""
        try:
            result = transfer()
        except TransferError as exc:
            self._silent = exc.silent
            raise
        self._silent = False
        return result

    def _attempt_failed(self, report: UploadReport, attempt: int, name: str, exc: TransferError) -> None:
        report.problems.append(f"attempt {attempt}: {exc}")
        self._say(f"Upload attempt {attempt} of the {name} failed: {exc}")

    def _restore(self, backup: dict[int, list[RawItem]], touched: list[int], report: UploadReport,
                 failed: int) -> None:
        why = (report.problems[-1] if report.problems else "unknown failure").rstrip(".")
        failed_name = MISSION_TYPE_NAME[failed]
        states = []
        all_restored = True
        for mission_type in touched:
            name = MISSION_TYPE_NAME[mission_type]
            if self._restore_one(mission_type, backup[mission_type]):
                count = len(backup[mission_type])
                states.append(f"its previous {name} ({count} items, restored and verified)")
            else:
                all_restored = False
                states.append(f"an UNKNOWN {name} (restoring the backup failed too; do not fly it)")
        report.restored = all_restored
        backup_note = f" The backup is in {report.backup_files[0]}." if report.backup_files else ""
        raise UploadNotVerified(
            f"The new {failed_name} could not be uploaded and verified after {self._tried} attempt(s) "
            f"({why}). The {self.vehicle_name} now holds {' and '.join(states)}.{backup_note}",
            report,
        )

    def _restore_one(self, mission_type: int, items: Sequence[RawItem]) -> bool:
        name = MISSION_TYPE_NAME[mission_type]
        if self.backend.autopilot == "ardupilot":
            items = [for_restore(item) for item in items]  # so it stores what it gave us, to the cm
        for attempt in range(1, self.restore_attempts + 1):
            try:
                # An empty backup goes back as an empty upload rather than CLEAR_ALL: a new COUNT
                # from us also ends an upload the vehicle may still think is in progress.
                self._track(lambda: self.backend.upload(items, mission_type, self._phase(f"restore {name}")))
            except TransferError as exc:
                self._say(f"Restore attempt {attempt} of the {name}: {exc}")
                if exc.kind != TransferErrorKind.UNCONFIRMED:
                    continue
            try:
                readback = self._read_back(mission_type, "verify restore", self.backend.last_opaque_id)
            except TransferError as exc:
                self._say(f"Restore attempt {attempt} of the {name} could not be read back: {exc}")
                continue
            differences = verify(items, readback, autopilot=self.backend.autopilot).differences
            if not differences:
                return True
            self._say(f"Restored {name} read back different: {describe(differences)}.")
        return False

    def _read_back(self, mission_type: int, phase: str, uploaded_id: int | None) -> list[RawItem]:
        """Download what the vehicle holds; where the upload's ACK named the list (PX4's CRC32),
        read again while the vehicle still reports another list's id.

        PX4 ACKs an upload, then for a few milliseconds may answer a download with the previous
        mission, count and items both, until its mavlink task catches up with navigator's `mission`
        topic (`check_active_mission`). Seen on about 1 in 20 uploads on PX4 SITL; the id tells.
        """
        readback = self._download(mission_type, phase)
        for _ in range(SETTLE_READS):
            if uploaded_id is None or self.backend.last_opaque_id == uploaded_id:
                break
            readback = self._download(mission_type, phase)
        return readback

    def _download(self, mission_type: int, phase: str) -> list[RawItem]:
        name = MISSION_TYPE_NAME[mission_type]
        return self._track(lambda: self.backend.download(mission_type, self._phase(f"{phase} {name}")))

    def _phase(self, phase: str) -> Callable[[int, int], None] | None:
        if self._progress is None:
            return None
        report = self._progress
        return lambda done, total: report(phase, done, total)
