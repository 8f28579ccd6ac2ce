"""A link cut in the middle of an in-place upload: the vehicle is left holding a mixed mission, so the
session must put the backup back, verify it, and say so."""

import pytest

from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from missions.items import MissionSet
from sitl import Sitl, SitlConfig
from sitl.sample_missions import survey_mission

# A short patience (vehicle_resend_s) so the 2 s cut breaks the upload: with the vehicle's real 1 s
# re-request interval the upload would wait the cut out and succeed.
FAST = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=5, vehicle_resend_s=0.05)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_link_cut_mid_upload_restores_the_backup(tmp_path, autopilot):
    old, new = survey_mission(60), survey_mission(300)
    cfg = SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, write_mode="in-place",
                     boot_no_space_s=0)
    with Sitl(cfg) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=FAST)) as transfer:
            transfer.upload(old, 0)
            before = sim.mission(0)
            cut = []

            def cut_at_half(phase, done, total):
                if phase == "upload mission" and done >= total // 2 and not cut:
                    cut.append(done)
                    sim.drop_link(2.0)  # nothing in or out; the sockets stay open

            mixed = []

            def on_failure(text):
                if text.startswith("Upload attempt 1") and not mixed:
                    mixed.append(sim.mission(0))  # what the broken upload left on the vehicle

            session = TransactionalUpload(transfer, state_dir=tmp_path, attempts=1, restore_attempts=8,
                                          progress=cut_at_half, say=on_failure)
            with pytest.raises(UploadNotVerified) as caught:
                session.run(MissionSet(mission=new))
        after = sim.mission(0)
    assert cut, "the link was never cut"
    assert mixed and mixed[0] != before and 0 < len(mixed[0]) < len(new)  # in-place: a broken half
    message = str(caught.value)
    assert "could not be uploaded and verified" in message
    assert "now holds its previous mission (60 items, restored and verified)" in message
    assert caught.value.report.restored and not caught.value.report.verified
    assert after == before  # exactly the old mission, not a mix
    assert compare(old, after, autopilot=autopilot) == []
    assert caught.value.report.backup_files[0].exists()


def _upload_cut_once(tmp_path, config, seconds, attempts):
    """Upload 200 items through a session with one link cut of `seconds` after item 50; the report,
    what the vehicle holds afterwards and whether the cut happened."""
    new = survey_mission(200)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=config)) as transfer:
            cut = []

            def cut_once(phase, done, total):
                if phase == "upload mission" and done >= 50 and not cut:
                    cut.append(done)
                    sim.drop_link(seconds)

            report = TransactionalUpload(transfer, state_dir=tmp_path, attempts=attempts,
                                         progress=cut_once).run(MissionSet(mission=new))
        return report, compare(new, sim.mission(0), autopilot="ardupilot"), bool(cut)


def test_link_cut_with_enough_attempts_ends_verified(tmp_path):
    report, differences, cut = _upload_cut_once(tmp_path, FAST, 0.8, attempts=4)
    assert report.verified and report.attempts >= 2 and cut
    assert differences == []


def test_a_cut_shorter_than_the_vehicles_patience_is_waited_out(tmp_path):
    """ArduPilot asks again every second on its own, so silence in the item phase costs a retry per
    second: a 2 s cut with 5 retries is ridden out within the first attempt, no restart, no restore."""
    patient = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=5)  # vehicle_resend_s: 1 s
    report, differences, cut = _upload_cut_once(tmp_path, patient, 2.0, attempts=1)
    assert cut and report.verified and report.attempts == 1 and not report.restored
    assert differences == []
