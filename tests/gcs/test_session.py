"""The transactional session against an in-memory vehicle whose uploads can fail half-way."""

import random
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.link import Vehicle
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.native_backend import NativeBackend
from gcs.transfer.results import TransferError
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from gcs.transfer.storage import readback
from missions.formats import read_mission_file
from missions.items import MissionSet, RawItem
from sitl.autopilot import home_item
from sitl.faults import Faults, FaultyPipe
from sitl.mission_server import MissionServer, Peer
from sitl.sample_missions import rally_points, square_fence, survey_mission
from tests.gcs.fakes import items

HOME = (67.28, 14.40, 0.0)


class FakeVehicle:
    """Stores items in place as they arrive, like ArduPilot; home at seq 0 is its own."""

    name = "fake"

    def __init__(self, autopilot="ardupilot", old=None):
        self.autopilot = autopilot
        self.home = RawItem(seq=0, frame=0, command=16, x=1, y=2, z=400.0)
        self.store = {0: list(old if old is not None else [self.home]), 1: [], 2: []}
        self.fail_uploads = 0  # next N uploads break after half the items
        self.corrupt_readbacks = 0  # next N downloads return a wrong altitude
        self.fail_downloads = 0
        self.log = []
        # PX4-like: an upload's ACK names the list (a CRC); the N downloads after each upload still
        # report the previous list and its id, as PX4 does for a few milliseconds after an upload.
        self.ids = autopilot == "px4"
        self.stale_reads = 0
        self._stale_left = 0
        self._previous = {0: [], 1: [], 2: []}
        self.last_opaque_id = None
        self.now = 0.0  # its clock: each upload takes upload_s of it
        self.upload_s = 0.0
        self.silent_uploads = 0  # next N uploads hear nothing at all from the vehicle
        self.limits = []  # every limit_to, with the upload count when it came

    def clock(self):
        return self.now

    def budget_s(self, n_items):
        return 10.0 + n_items

    def limit_to(self, at):
        self.limits.append((len([e for e in self.log if e[0] == "upload"]), at))

    def upload(self, new, mission_type=0, progress=None):
        self.log.append(("upload", mission_type, len(new)))
        self.now += self.upload_s
        stored = self.store[mission_type]
        if self.silent_uploads:
            self.silent_uploads -= 1
            raise TransferError("The vehicle stopped answering during upload.", kind="timeout", silent=True)
        if self.fail_uploads:
            self.fail_uploads -= 1
            half = len(new) // 2
            stored[:half] = [readback(item) for item in new[:half]]
            raise TransferError("The vehicle stopped answering during upload.", kind="timeout")
        self._previous[mission_type] = list(stored)
        stored[:] = [readback(item) for item in new] if self.autopilot == "ardupilot" else list(new)
        self.last_opaque_id = self._id(stored)
        self._stale_left = self.stale_reads
        if self.autopilot == "ardupilot" and mission_type == 0:
            stored[:1] = [self.home]
        if progress:
            progress(len(new), len(new))

    def download(self, mission_type=0, progress=None):
        if self.fail_downloads:
            self.fail_downloads -= 1
            raise TransferError("The vehicle stopped answering during download.", kind="timeout")
        out = list(self.store[mission_type])
        if self._stale_left:
            self._stale_left -= 1
            out = list(self._previous[mission_type])
        self.last_opaque_id = self._id(out)
        if progress:
            progress(len(out), len(out))
        if self.corrupt_readbacks and self.log and len(out) > 1:
            self.corrupt_readbacks -= 1
            out[1] = replace(out[1], z=out[1].z + 1)
        return out

    def _id(self, stored):
        return (hash(tuple(stored)) & 0xFFFFFFFF) or 1 if self.ids else None

    def clear(self, mission_type=0):
        self.store[mission_type] = [self.home] if mission_type == 0 and self.autopilot == "ardupilot" else []


OLD = [RawItem(seq=0, frame=0, command=16, x=1, y=2, z=400.0)] + items(4)[1:]
NEW = MissionSet(mission=tuple(items(10)))


def test_verified_upload_keeps_a_backup(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    said, phases = [], set()
    report = TransactionalUpload(vehicle, state_dir=tmp_path, say=said.append,
                                 progress=lambda p, d, t: phases.add(p)).run(NEW)
    assert report.verified and report.attempts == 1 and not report.restored
    assert vehicle.store[0][1:] == list(NEW.mission[1:])
    assert read_mission_file(report.backup_files[0]).mission[1:] == tuple(OLD[1:])
    assert str(report.backup_files[0]) in said[0]
    assert {"backup mission", "upload mission", "verify mission"} <= phases


def test_failed_attempt_is_retried(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_uploads = 1
    report = TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    assert report.verified and report.attempts == 2 and "stopped answering" in report.problems[0]


def test_readback_mismatch_is_not_reported_as_uploaded(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.corrupt_readbacks = 4  # two attempts, each read back twice (no mission id to go by)
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    message = str(caught.value)
    assert "item 1 z" in message and "previous mission (4 items, restored and verified)" in message
    assert caught.value.report.restored and not caught.value.report.verified
    assert vehicle.store[0] == OLD


def test_one_odd_read_back_without_a_mission_id_is_read_again(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.corrupt_readbacks = 1
    report = TransactionalUpload(vehicle, state_dir=tmp_path, attempts=1).run(NEW)
    assert report.verified and report.attempts == 1 and not report.problems


def test_broken_uploads_restore_the_backup(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_uploads = 2  # both attempts leave a mixed mission behind
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    assert vehicle.store[0] == OLD
    assert "restored and verified" in str(caught.value) and "backup is in" in str(caught.value)


def test_px4_answering_with_its_previous_mission_for_a_moment_is_read_again(tmp_path):
    vehicle = FakeVehicle("px4", old=[replace(i, seq=i.seq - 1) for i in survey_mission(5)[1:]])
    vehicle.stale_reads = 2
    new = [replace(i, seq=i.seq - 1) for i in survey_mission(9)[1:]]
    said = []
    report = TransactionalUpload(vehicle, state_dir=tmp_path, say=said.append).run(MissionSet(mission=new))
    assert report.verified and report.attempts == 1 and not report.problems
    assert not [s for s in said if "read back different" in s]
    assert vehicle.store[0] == new


def test_a_vehicle_that_keeps_reporting_another_mission_id_fails_the_attempt(tmp_path):
    vehicle = FakeVehicle("px4", old=[replace(i, seq=i.seq - 1) for i in survey_mission(5)[1:]])
    new = [replace(i, seq=i.seq - 1) for i in survey_mission(9)[1:]]
    original_upload = vehicle.upload

    def upload_acked_with_another_id(items, mission_type=0, progress=None):
        original_upload(items, mission_type, progress)
        if len(items) == len(new):
            vehicle.last_opaque_id = 12345  # what the ACK named is not what the vehicle reports
    vehicle.upload = upload_acked_with_another_id
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=1).run(MissionSet(mission=new))
    assert "the mission id: sent 12345" in str(caught.value)
    assert caught.value.report.restored


def test_failed_restore_says_the_vehicle_state_is_unknown(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_uploads = 10
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=1, restore_attempts=2).run(NEW)
    assert "UNKNOWN mission" in str(caught.value) and not caught.value.report.restored


def test_unreadable_vehicle_is_left_untouched(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_downloads = 1
    with pytest.raises(UploadNotVerified, match="Nothing was changed"):
        TransactionalUpload(vehicle, state_dir=tmp_path).run(NEW)
    assert vehicle.log == []


def test_invalid_mission_is_not_retried(tmp_path):
    vehicle = FakeVehicle(old=OLD)

    def reject(*_args, **_kw):
        raise TransferError("Item 3 has seq 9. Nothing was sent.", kind="invalid")

    vehicle.upload = reject
    with pytest.raises(UploadNotVerified, match="still holds its previous mission"):
        TransactionalUpload(vehicle, state_dir=tmp_path).run(NEW)


def test_mission_fence_rally_as_one_set(tmp_path):
    vehicle = FakeVehicle(autopilot="px4", old=items(2))
    fence = tuple(replace(i, mission_type=1, command=5001, frame=5) for i in items(4))
    rally = tuple(replace(i, mission_type=2, command=5100, frame=6) for i in items(2))
    report = TransactionalUpload(vehicle, state_dir=tmp_path).run(
        MissionSet(mission=tuple(items(3)), fence=fence, rally=rally))
    assert report.counts == {"mission": 3, "fence": 4, "rally points": 2}
    assert vehicle.store[1] == list(fence) and vehicle.store[2] == list(rally)


def test_fence_failure_restores_mission_and_fence(tmp_path):
    vehicle = FakeVehicle(autopilot="px4", old=items(2))
    real_upload = vehicle.upload

    def fence_breaks(new, mission_type=0, progress=None):
        if mission_type == 1 and len(new) == 4:
            raise TransferError("The vehicle has no space left [MAV_MISSION_NO_SPACE].", kind="rejected")
        real_upload(new, mission_type, progress)

    vehicle.upload = fence_breaks
    fence = tuple(replace(i, mission_type=1, command=5001) for i in items(4))
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path).run(MissionSet(mission=tuple(items(3)), fence=fence))
    assert vehicle.store[0] == items(2) and vehicle.store[1] == []
    assert "previous mission (2 items" in str(caught.value) and "previous fence (0 items" in str(caught.value)


def test_a_bad_fence_item_stops_everything_before_the_mission_is_touched(tmp_path):
    vehicle = FakeVehicle(autopilot="px4", old=items(2))
    fence = tuple(replace(i, mission_type=1, command=5001, seq=i.seq * 2) for i in items(4))  # seq gap
    with pytest.raises(UploadNotVerified, match="still holds its previous mission, fence and rally"):
        TransactionalUpload(vehicle, state_dir=tmp_path).run(MissionSet(mission=tuple(items(3)), fence=fence))
    assert vehicle.log == [] and vehicle.store[0] == items(2)


def test_replace_all_clears_a_fence_the_new_plan_does_not_have(tmp_path):
    vehicle = FakeVehicle(autopilot="px4", old=items(2))
    vehicle.store[1] = [replace(i, mission_type=1, command=5001) for i in items(4)]
    TransactionalUpload(vehicle, state_dir=tmp_path).run(MissionSet(mission=tuple(items(3))))
    assert len(vehicle.store[1]) == 4  # a mission file alone leaves the fence as it was
    report = TransactionalUpload(vehicle, state_dir=tmp_path, replace_all=True).run(
        MissionSet(mission=tuple(items(3))))
    assert vehicle.store[1] == [] and vehicle.store[2] == []
    assert report.counts == {"mission": 3, "fence": 0, "rally points": 0}


def test_unconfirmed_upload_is_decided_by_the_read_back(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    real_upload = vehicle.upload

    def lost_final_ack(new, mission_type=0, progress=None):
        real_upload(new, mission_type, progress)
        raise TransferError("final ACK never arrived", kind="unconfirmed")

    vehicle.upload = lost_final_ack
    said = []
    report = TransactionalUpload(vehicle, state_dir=tmp_path, say=said.append).run(NEW)
    assert report.verified and report.attempts == 1
    assert any("Reading it back" in line for line in said)


class RadioLink:
    """A Link to the simulator's own mission server through a lossy radio each way, on a fake clock.

    The vehicle's loop runs every 10 ms, up to `jitter` seconds late, as a loaded machine schedules
    the simulator's thread; losses come from a seeded generator, so each seed is one exact replay.
    """

    def __init__(self, autopilot: str, seed: int, loss: float = 0.1, jitter: float = 0.03) -> None:
        self.now = 100.0
        self.vehicle = Vehicle(sysid=1, compid=1, autopilot=autopilot, mav_type=1)
        self.server = MissionServer(autopilot=autopilot, write_mode="in-place", home=lambda: home_item(HOME),
                                    clock=self.clock, boot_no_space_s=0)
        self._up = FaultyPipe(Faults(loss=loss), random.Random(f"{seed}:up"))
        self._down = FaultyPipe(Faults(loss=loss), random.Random(f"{seed}:down"))
        self._late = random.Random(f"{seed}:late")
        self._jitter = jitter
        self._gcs, self._fc = mav.MAVLink(None, 255, 190), mav.MAVLink(None, 1, 1)
        self._next_loop = self.now
        self._inbox: list = []

    def clock(self) -> float:
        return self.now

    def send(self, msg) -> None:
        self._up.push(bytes(msg.pack(self._gcs)), self.now)

    def recv(self, timeout_s: float):
        end = self.now + timeout_s
        while True:
            for packet in self._down.pop_due(self.now):
                self._inbox += self._gcs.parse_buffer(packet) or []
            if self._inbox:
                return self._inbox.pop(0)
            if self.now >= end:
                return None
            due = self._down.next_due()
            self.now = min(end, self._next_loop, due if due is not None else end)
            if self.now >= self._next_loop:
                self._vehicle_loop()

    def _vehicle_loop(self) -> None:
        replies = []
        for packet in self._up.pop_due(self.now):
            for msg in self._fc.parse_buffer(packet) or []:
                replies += self.server.handle(msg, Peer(0, 255, 190))
        for send in replies + self.server.tick():
            self._down.push(bytes(send.msg.pack(self._fc)), self.now)
        self._next_loop = self.now + 0.01 + self._late.random() * self._jitter


RADIO = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=10)


# Before the upload waited for PX4's own re-requests, seeds 3, 30, 73, 84 and 94 of 100 failed (two
# requests lost in a row used up 10 retries of 50 ms, and the restore then failed on a vehicle still
# receiving) and 29 and 35 needed a second attempt.
@pytest.mark.parametrize("autopilot, seed", [("px4", s) for s in (3, 30, 73, 84, 94, 29, 35)]
                         + [("ardupilot", s) for s in range(3)])
def test_mission_fence_and_rally_survive_ten_percent_loss_on_a_late_vehicle(tmp_path, autopilot, seed):
    radio = RadioLink(autopilot, seed)
    wanted = MissionSet(mission=survey_mission(30), fence=square_fence(), rally=rally_points())
    report = TransactionalUpload(NativeBackend(radio, RADIO), state_dir=tmp_path).run(wanted)
    assert report.verified and report.problems == []
    for mission_type, sent in ((0, wanted.mission), (1, wanted.fence), (2, wanted.rally)):
        stored = radio.server.items(mission_type, flag_current=False)
        assert compare(sent, stored, autopilot=autopilot) == [], mission_type


class BreaksHalfWay(FakeVehicle):
    """Writes half of the new list in place, then a fault of ours (not a TransferError) escapes."""

    broke = False

    def upload(self, new, mission_type=0, progress=None):
        if self.broke:  # the restore of the backup goes through
            return super().upload(new, mission_type, progress)
        self.broke = True
        half = len(new) // 2
        self.store[mission_type][:half] = [readback(item) for item in new[:half]]
        raise OverflowError("float too large to pack with f format")


def test_a_fault_of_ours_mid_upload_restores_at_once_and_says_so(tmp_path):
    vehicle = BreaksHalfWay(old=OLD)
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=3).run(NEW)
    message = str(caught.value)
    assert "OverflowError" in message and "previous mission (4 items, restored and verified)" in message
    assert caught.value.report.attempts == 1  # not sent again: it would break the same way
    assert vehicle.store[0] == OLD


def test_a_state_dir_that_cannot_hold_the_backup_changes_nothing(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=blocked / "state").run(NEW)
    assert "Nothing was changed" in str(caught.value) and "writable --state-dir" in str(caught.value)
    assert vehicle.store[0] == OLD and not [e for e in vehicle.log if e[0] == "upload"]


def test_no_attempt_starts_after_the_transactions_deadline_and_the_restore_still_runs(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_uploads, vehicle.upload_s = 2, 30.0
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=3, deadline_s=40.0).run(NEW)
    uploads = [e for e in vehicle.log if e[0] == "upload"]
    assert len(uploads) == 3  # attempts at 0 s and 30 s, none at 60 s; then the restore
    message = str(caught.value)
    assert "after 2 attempt(s)" in message and "deadline" in message
    assert "previous mission (4 items, restored and verified)" in message
    assert vehicle.store[0] == OLD
    # the uploads ran under the cutoff; the restore without one
    assert vehicle.limits[0] == (0, 40.0) and (2, None) in vehicle.limits


def test_the_derived_deadline_comes_from_the_backends_budget(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    assert vehicle.limits[0] == (0, 2 * 2 * vehicle.budget_s(len(NEW.mission)))
    assert vehicle.limits[-1][1] is None  # nothing left limited after the transaction
    with pytest.raises(ValueError):
        TransactionalUpload(vehicle, state_dir=tmp_path, deadline_s=0.0)


def test_a_vehicle_that_answers_nothing_is_not_sent_the_same_again(tmp_path):
    # The frozen vehicle: one silent upload, then the restore's attempts; before, two uploads and
    # three restores took 42 s. The restore keeps every attempt (a radio may come back).
    vehicle = FakeVehicle(old=OLD)
    vehicle.silent_uploads = 10
    said = []
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2, restore_attempts=3,
                            say=said.append).run(NEW)
    assert [e[0] for e in vehicle.log].count("upload") == 1 + 3
    assert "UNKNOWN mission" in str(caught.value)
    assert any("answered nothing at all" in s for s in said)


def test_a_silent_attempt_followed_by_an_answering_restore_restores(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.silent_uploads = 1
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=3).run(NEW)
    assert [e[0] for e in vehicle.log].count("upload") == 2
    assert "restored and verified" in str(caught.value) and vehicle.store[0] == OLD
