"""`--backend mavsdk` (the MAVSDK 4.x wheel's mission_raw) against the real PX4: a client nobody
here wrote, driving the same upload, read-back verify, download and clear."""

from __future__ import annotations

from dataclasses import replace

from gcs.cli import main
from gcs.transfer.compare import verify
from missions.formats import read_mission_file, write_mission_file
from missions.items import MissionSet
from sitl.sample_missions import rally_points, square_fence, survey_mission
from tests.real.autopilots import HOME

LAT7, LON7 = round(HOME[0] * 1e7), round(HOME[1] * 1e7)


def test_mavsdk_upload_download_clear_on_px4(px4_vehicle, tmp_path, capsys):
    mission = tuple(replace(i, seq=i.seq - 1, current=0)
                    for i in survey_mission(60, lat=HOME[0], lon=HOME[1])[1:])
    sent = MissionSet(mission=mission, fence=square_fence(LAT7, LON7), rally=rally_points(2, LAT7, LON7))
    path = tmp_path / "m.waypoints"
    write_mission_file(path, sent)
    mavsdk = ["--connect", px4_vehicle.connect_url, "--backend", "mavsdk", "--no-progress"]
    assert main(["upload", str(path), *mavsdk, "--state-dir", str(tmp_path / "s")]) == 0, \
        capsys.readouterr().err
    out, err = capsys.readouterr()
    assert "Uploaded and verified 59 mission items, 4 fence items, 2 rally points" in out
    assert "(backend mavsdk)" in out
    assert "PX4 does not store the pitch (param1) of NAV_TAKEOFF" in err

    back = tmp_path / "back.waypoints"
    assert main(["download", "--type", "all", *mavsdk, "--out", str(back)]) == 0
    got = read_mission_file(back)
    for kind in ("mission", "fence", "rally"):
        check = verify(getattr(sent, kind), getattr(got, kind), autopilot="px4")
        assert check.differences == [], kind

    assert main(["clear", "--type", "mission", *mavsdk]) == 0
    assert main(["clear", "--type", "fence", *mavsdk]) == 0
    out = capsys.readouterr().out
    assert "Cleared the mission (verified: the vehicle reports 0 items)" in out
    assert "Cleared the fence (verified: the vehicle reports 0 items)" in out
    # MAVSDK has nothing that clears rally points: said, not faked
    assert main(["clear", "--type", "rally", *mavsdk]) == 1
    assert "MAVSDK has no way to clear rally points" in capsys.readouterr().err
