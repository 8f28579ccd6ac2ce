"""`gcs export` a plan as QGC .plan / .waypoints, then `gcs upload` it with its fence and rally points
to the simulated autopilot over loopback TCP: what the vehicle stores is what the file holds."""

import pytest

from gcs.cli import main
from gcs.transfer.compare import compare
from missions.formats import read_mission_file
from sitl import Sitl, SitlConfig
from tests.missions.plans import path_along, plan_of, square

FAST = ["--timeout-ms", "300", "--item-timeout-ms", "60", "--no-progress"]
PLAN = plan_of(path_along([(0, 0), (200, 130), (400, 0), (600, 0)], arrival=True),
               obstacles=[square(200, 0, 60), square(450, 80, 25)])


@pytest.mark.parametrize(("autopilot", "suffix"), [("ardupilot", ".plan"), ("px4", ".plan"),
                                                   ("ardupilot", ".waypoints")])
def test_an_exported_mission_uploads_with_its_fence_and_rally(tmp_path, capsys, autopilot, suffix):
    source = tmp_path / "plan.json"
    source.write_text(PLAN.to_json())
    out = tmp_path / f"m{suffix}"
    assert main(["export", str(source), "--out", str(out), "--autopilot", autopilot]) == 0
    ms = read_mission_file(out)
    assert len(ms.fence) == 9 and len(ms.rally) == 1  # two obstacles (4 + 4 vertices), return point; the base
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, boot_no_space_s=0)) as sim:
        assert main(["upload", str(out), "--connect", sim.connect_url, "--state-dir", str(tmp_path / "state"),
                     *FAST]) == 0
        said = capsys.readouterr().out
        assert f"{len(ms.mission)} mission items, 9 fence items, 1 rally points items" in said
        for mission_type, items in ((0, ms.mission), (1, ms.fence), (2, ms.rally)):
            assert compare(items, sim.mission(mission_type), autopilot=autopilot) == [], mission_type
