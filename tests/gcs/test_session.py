"""The transactional session against an in-memory vehicle whose uploads can fail half-way."""

from dataclasses import replace

import pytest

from gcs.transfer.ardupilot_storage import readback
from gcs.transfer.results import TransferError
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from missions.formats import read_mission_file
from missions.items import MissionSet, RawItem
from tests.gcs.fakes import items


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

    def upload(self, new, mission_type=0, progress=None):
        self.log.append(("upload", mission_type, len(new)))
        stored = self.store[mission_type]
        if self.fail_uploads:
            self.fail_uploads -= 1
            half = len(new) // 2
            stored[:half] = [readback(item) for item in new[:half]]
            raise TransferError("The vehicle stopped answering during upload.", kind="timeout")
        stored[:] = [readback(item) for item in new] if self.autopilot == "ardupilot" else list(new)
        if self.autopilot == "ardupilot" and mission_type == 0:
            stored[:1] = [self.home]
        if progress:
            progress(len(new), len(new))

    def download(self, mission_type=0, progress=None):
        if self.fail_downloads:
            self.fail_downloads -= 1
            raise TransferError("The vehicle stopped answering during download.", kind="timeout")
        out = list(self.store[mission_type])
        if progress:
            progress(len(out), len(out))
        if self.corrupt_readbacks and self.log and len(out) > 1:
            self.corrupt_readbacks -= 1
            out[1] = replace(out[1], z=out[1].z + 1)
        return out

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
    vehicle.corrupt_readbacks = 2
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    message = str(caught.value)
    assert "item 1 z" in message and "previous mission (4 items, restored and verified)" in message
    assert caught.value.report.restored and not caught.value.report.verified
    assert vehicle.store[0] == OLD


def test_broken_uploads_restore_the_backup(tmp_path):
    vehicle = FakeVehicle(old=OLD)
    vehicle.fail_uploads = 2  # both attempts leave a mixed mission behind
    with pytest.raises(UploadNotVerified) as caught:
        TransactionalUpload(vehicle, state_dir=tmp_path, attempts=2).run(NEW)
    assert vehicle.store[0] == OLD
    assert "restored and verified" in str(caught.value) and "backup is in" in str(caught.value)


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
