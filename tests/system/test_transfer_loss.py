"""Transactional upload over real loopback TCP to the simulated autopilot with seeded loss both ways.

Heavier combinations (1000 items at 40 %, radio latency and bandwidth) live in bench/transfer_bench.py.
"""

import pytest

from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.session import TransactionalUpload
from missions.items import MissionSet
from sitl import Sitl, SitlConfig
from sitl.sample_missions import survey_mission

# Loopback round trips are a few ms: short timers, and enough retries that 40 % loss both ways
# (64 % of exchanges fail) does not exhaust them (0.64 ** 40 ~ 2e-8 per step).
LOOPBACK = TransferConfig(timeout_s=0.25, item_timeout_s=0.03, retries=40)

CASES = [
    ("ardupilot", 20, 0.05), ("ardupilot", 20, 0.20), ("ardupilot", 20, 0.40),
    ("ardupilot", 300, 0.05), ("ardupilot", 300, 0.20), ("ardupilot", 300, 0.40),
    ("ardupilot", 1000, 0.05), ("ardupilot", 1000, 0.20),
    ("px4", 20, 0.40), ("px4", 300, 0.05),  # PX4: sequential download, requests by MISSION_REQUEST_INT
]


def upload_over_loss(tmp_path, autopilot, n, loss, seed=7, backend="native"):
    mission = survey_mission(n)
    cfg = SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, loss=loss, seed=seed, boot_no_space_s=0)
    with Sitl(cfg) as sim:
        options = ConnectOptions(url=sim.connect_url, backend=backend, config=LOOPBACK, connect_timeout_s=10)
        with open_backend(options) as transfer:
            session = TransactionalUpload(transfer, state_dir=tmp_path, attempts=3)
            report = session.run(MissionSet(mission=mission))
            again = transfer.download(0) if n <= 300 else None  # the session read it back already
        stored = sim.mission(0)
    return mission, report, stored, again


@pytest.mark.parametrize("autopilot, n, loss", CASES, ids=[f"{a}-{n}-{int(p * 100)}pct" for a, n, p in CASES])
def test_upload_under_loss_reads_back_identical(tmp_path, autopilot, n, loss):
    mission, report, stored, again = upload_over_loss(tmp_path, autopilot, n, loss)
    assert report.verified
    assert compare(mission, stored, autopilot=autopilot) == []  # the vehicle's true store
    if again is not None:
        assert len(again) == n and compare(stored, again, autopilot="px4") == []  # download is exact
    assert report.backup_files[0].exists()


# MAVSDK where it copes (see tests/system/test_transfer_mavsdk.py for why no more loss than this).
# Against the ArduPilot personality (1 s re-request timer) MAVSDK timed out intermittently even at
# 5 % loss with 20 items, so only the PX4 personality is run here.
MAVSDK_CASES = [("px4", 20, 0.05)]


@pytest.mark.parametrize("autopilot, n, loss", MAVSDK_CASES,
                         ids=[f"mavsdk-{a}-{n}" for a, n, _ in MAVSDK_CASES])
def test_mavsdk_upload_under_light_loss_reads_back_identical(tmp_path, autopilot, n, loss):
    mission, report, stored, again = upload_over_loss(tmp_path, autopilot, n, loss, backend="mavsdk")
    assert report.verified
    assert compare(mission, stored, autopilot=autopilot) == []
    assert compare(stored, again, autopilot="px4") == []


def test_no_space_while_booting_is_waited_out(tmp_path):
    mission = survey_mission(20)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=1.0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url)) as transfer:
            transfer.upload(mission, 0)
        assert compare(mission, sim.mission(0), autopilot="ardupilot") == []


def test_too_many_items_for_ardupilot_is_a_named_rejection_and_nothing_changes(tmp_path):
    from gcs.transfer.session import UploadNotVerified

    mission = survey_mission(6000)  # more than the simulated board's storage
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        before = sim.mission(0)
        config = TransferConfig(timeout_s=0.25, item_timeout_s=0.03, no_space_grace_s=0.5)
        with open_backend(ConnectOptions(url=sim.connect_url, config=config)) as transfer:
            with pytest.raises(UploadNotVerified) as caught:
                TransactionalUpload(transfer, state_dir=tmp_path, attempts=1).run(MissionSet(mission=mission))
        assert "MAV_MISSION_NO_SPACE" in str(caught.value) and "restored and verified" in str(caught.value)
        assert sim.mission(0) == before
