"""`gcs export` a plan as QGC .plan / .waypoints, then `gcs upload` it with its fence and rally points
to the simulated autopilot over loopback TCP: what the vehicle stores is what the file holds."""

import pytest

from gcs.cli import main
from gcs.transfer.compare import compare
from missions.formats import read_mission_file
from missions.items import raw_items_equal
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
        assert f"{len(ms.mission)} mission items, 9 fence items, 1 rally points" in said
        for mission_type, items in ((0, ms.mission), (1, ms.fence), (2, ms.rally)):
            assert compare(items, sim.mission(mission_type), autopilot=autopilot) == [], mission_type


@pytest.mark.parametrize(("file_for", "vehicle"), [("px4", "ardupilot"), ("ardupilot", "px4")])
def test_a_plan_for_the_other_autopilot_is_converted_not_misread(tmp_path, capsys, file_for, vehicle):
    # A PX4 .plan has no home item: sent as it is, ArduPilot would overwrite its takeoff with home
    # (and read back "the same"); an ArduPilot .plan's home item would be PX4's first waypoint.
    source = tmp_path / "plan.json"
    source.write_text(PLAN.to_json())
    out = tmp_path / "m.plan"
    assert main(["export", str(source), "--out", str(out), "--autopilot", file_for, "--no-fence"]) == 0
    in_file = read_mission_file(out).mission
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=vehicle, boot_no_space_s=0)) as sim:
        assert main(["upload", str(out), "--connect", sim.connect_url, "--state-dir", str(tmp_path / "state"),
                     *FAST]) == 0
        assert "Note: the plan is laid out for" in capsys.readouterr().err
        stored = sim.mission(0)
    takeoff = [i for i in stored if i.command == 22]
    assert len(takeoff) == 1 and (takeoff[0].x, takeoff[0].y) == (in_file[int(file_for == "ardupilot")].x,
                                                                  in_file[int(file_for == "ardupilot")].y)
    real_items = [i.command for i in in_file if not (i.seq == 0 and file_for == "ardupilot")]
    assert [i.command for i in stored[int(vehicle == "ardupilot"):]] == real_items


def test_a_waypoints_file_without_a_home_line_is_refused_by_an_ardupilot_upload(tmp_path, capsys):
    source = tmp_path / "plan.json"
    source.write_text(PLAN.to_json())
    out = tmp_path / "px4.waypoints"
    assert main(["export", str(source), "--out", str(out), "--autopilot", "px4", "--no-fence"]) == 0
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0)) as sim:
        before = sim.mission(0)
        assert main(["upload", str(out), "--connect", sim.connect_url, "--state-dir", str(tmp_path / "state"),
                     *FAST]) == 1
        assert sim.mission(0) == before
    assert "line 2 holds MAV_CMD_NAV_TAKEOFF" in capsys.readouterr().err


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_download_to_a_plan_round_trips_or_says_why_not(tmp_path, capsys, autopilot):
    source = tmp_path / "plan.json"
    source.write_text(PLAN.to_json())
    out = tmp_path / "m.plan"
    assert main(["export", str(source), "--out", str(out), "--autopilot", autopilot]) == 0
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, boot_no_space_s=0)) as sim:
        url = sim.connect_url
        assert main(["upload", str(out), "--connect", url, "--state-dir", str(tmp_path / "s"), *FAST]) == 0
        back = tmp_path / "back.plan"
        code = main(["download", "--connect", url, "--type", "all", "--out", str(back), *FAST])
        assert main(["download", "--connect", url, "--type", "fence", "--out", str(back), *FAST]) == 1
    err = capsys.readouterr().err
    assert "needs the mission too" in err
    if autopilot == "px4":
        assert code == 1 and "download to a .waypoints file" in err and not back.exists()
        return
    assert code == 0
    sent, got = read_mission_file(out), read_mission_file(back)
    assert compare(sent.mission, got.mission, autopilot=autopilot) == []
    # ArduPilot reads fence and rally items back with autocontinue 1; in a .plan they are QGC's 0 again
    assert raw_items_equal(got.fence, sent.fence) and raw_items_equal(got.rally, sent.rally)
