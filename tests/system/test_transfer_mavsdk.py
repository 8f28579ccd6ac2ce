"""The same transactional guarantees through MAVSDK's mission_raw (the `mavsdk` 4.x wheel, in-process),
and each backend reading back what the other wrote.

MAVSDK talks to the ArduPilot personality too (it answers the legacy MISSION_REQUEST). It has no
configurable timeouts and no push-ahead: at 5 % loss a 300-item upload took ~54 s here and at 20 %
it gave up with TIMEOUT, so lossy MAVSDK runs are in bench/transfer_bench.py, not here.
"""

import pytest

from gcs.errors import GcsError
from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from missions.items import MissionSet
from sitl import Sitl, SitlConfig
from sitl.sample_missions import survey_mission

FAST = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=5)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mavsdk_transactional_upload_verified(tmp_path, autopilot):
    mission = survey_mission(300)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, boot_no_space_s=0)) as sim:
        phases = []
        with open_backend(ConnectOptions(url=sim.connect_url, backend="mavsdk")) as transfer:
            assert transfer.autopilot == autopilot
            report = TransactionalUpload(transfer, state_dir=tmp_path,
                                         progress=lambda p, d, t: phases.append((p, d, t))).run(
                MissionSet(mission=mission))
        assert report.verified
        assert compare(mission, sim.mission(0), autopilot=autopilot) == []
    uploads = [(d, t) for p, d, t in phases if p == "upload mission"]
    assert uploads[-1] == (300, 300) and len(uploads) > 2  # MAVSDK's upload progress reaches us


@pytest.mark.parametrize("writer, reader", [("mavsdk", "native"), ("native", "mavsdk")])
def test_each_backend_reads_what_the_other_wrote(writer, reader):
    mission = survey_mission(120)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, backend=writer, config=FAST)) as transfer:
            transfer.upload(mission, 0)
        with open_backend(ConnectOptions(url=sim.connect_url, backend=reader, config=FAST)) as transfer:
            got = transfer.download(0)
        assert compare(sim.mission(0), got, autopilot="px4") == []  # exact, field for field
        assert compare(mission, got, autopilot="ardupilot") == []


def test_mavsdk_link_cut_restores_the_backup(tmp_path):
    old, new = survey_mission(40), survey_mission(300)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", write_mode="in-place", boot_no_space_s=0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, backend="mavsdk")) as transfer:
            transfer.upload(old, 0)
            before = sim.mission(0)
            cut = []

            def cut_at_half(phase, done, total):
                if phase == "upload mission" and done >= total // 2 and not cut:
                    cut.append(done)
                    sim.drop_link(6.0)  # longer than MAVSDK's own retries

            session = TransactionalUpload(transfer, state_dir=tmp_path, attempts=1, restore_attempts=5,
                                          progress=cut_at_half)
            with pytest.raises(UploadNotVerified, match="previous mission .40 items, restored and verified"):
                session.run(MissionSet(mission=new))
        assert cut and sim.mission(0) == before


def test_mavsdk_refuses_signing_with_a_sentence():
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", signing_key="k", boot_no_space_s=0)) as sim:
        with pytest.raises(GcsError, match="MAVSDK cannot sign"):
            with open_backend(ConnectOptions(url=sim.connect_url, backend="mavsdk", signing_key="k")):
                pass
