"""Mission, geofence and rally points as one MissionSet, and set-current, against the simulator."""

from dataclasses import replace

import pytest

from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from missions.items import MissionSet
from sitl import Sitl, SitlConfig
from sitl.sample_missions import rally_points, square_fence, survey_mission

FAST = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=10)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mission_fence_and_rally_upload_as_one_set(tmp_path, autopilot):
    missions = MissionSet(mission=survey_mission(30), fence=square_fence(), rally=rally_points())
    cfg = SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, loss=0.1, seed=5, boot_no_space_s=0)
    with Sitl(cfg) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=FAST)) as transfer:
            report = TransactionalUpload(transfer, state_dir=tmp_path).run(missions)
        assert report.verified
        assert report.counts == {"mission": 30, "fence": 4, "rally points": 3}
        for mission_type, items in ((0, missions.mission), (1, missions.fence), (2, missions.rally)):
            assert compare(items, sim.mission(mission_type), autopilot=autopilot) == [], mission_type
    names = sorted(p.name.split(".", 1)[1] for p in report.backup_files)
    assert names[0] == "waypoints"  # the mission backup; fence/rally side files only when non-empty


def test_rejected_fence_restores_mission_and_fence(tmp_path):
    bad_fence = tuple(replace(item, frame=1) for item in square_fence())  # LOCAL_NED: not a fence frame
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=FAST)) as transfer:
            transfer.upload(survey_mission(10), 0)
            before = sim.mission(0)
            with pytest.raises(UploadNotVerified) as caught:
                TransactionalUpload(transfer, state_dir=tmp_path, attempts=1).run(
                    MissionSet(mission=survey_mission(25), fence=bad_fence))
        assert "UNSUPPORTED_FRAME" in str(caught.value)
        assert "previous mission (10 items, restored and verified)" in str(caught.value)
        assert sim.mission(0) == before and sim.mission(1) == []


def test_set_current_moves_the_mission_pointer():
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        with open_backend(ConnectOptions(url=sim.connect_url, config=FAST)) as transfer:
            transfer.upload(survey_mission(10), 0)
            transfer.set_current(4)
            assert sim.state()["current_seq"] == 4
            from gcs.transfer.results import TransferError

            with pytest.raises(TransferError, match="refused to make item 40 current"):
                transfer.set_current(40)
