"""Scenario files as the gcs commands read and plan them: one reader, errors worded for the operator."""

import re
from pathlib import Path

import pytest

from gcs.errors import GcsError
from gcs.flight import EventLog, FlightError
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, plan_and_upload
from gcs.read_and_plan import plan_scenario, read_scenario

SCENARIOS = Path(__file__).parents[2] / "scenarios"


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(GcsError, match=r"cannot read the scenario file .*nope\.toml: No such file"):
        read_scenario(tmp_path / "nope.toml")


def test_broken_toml_names_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[home]\nlat = 67.0\nlon = = 14.0\n")
    with pytest.raises(GcsError, match=r"bad\.toml: not valid TOML: .*line 3") as info:
        read_scenario(bad)
    assert str(info.value).endswith(".") and not str(info.value).endswith("..")


def test_a_file_that_is_not_utf8_names_its_line(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("[home]\nlat = 67.0\n# Troms\xf8\nlon = 14.0\n".encode("latin-1"))
    with pytest.raises(GcsError, match=r"latin1\.toml: line 3 is not UTF-8 text \(byte 0xf8\)"):
        read_scenario(bad)


@pytest.mark.parametrize("altitude", ["-100.0", "0.0"])
def test_an_altitude_at_or_below_home_is_refused_with_its_line(tmp_path, altitude):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text()
    text = text.replace("altitude = 100.0", f"altitude = {altitude}")
    bad = tmp_path / "low.toml"
    bad.write_text(text)
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.startswith("altitude"))
    with pytest.raises(GcsError, match=rf"low\.toml:{line}: vehicle\.altitude: must be above 0 m"):
        read_scenario(bad)


def test_a_bad_search_field_is_refused_when_read_not_when_planned(tmp_path):
    text = (SCENARIOS / "search_spiral.toml").read_text().replace("radius = 400.0", "radius = 0.0")
    bad = tmp_path / "s.toml"
    bad.write_text(text)
    line = next(n for n, ln in enumerate(text.splitlines(), 1) if ln.startswith("radius"))
    with pytest.raises(GcsError, match=rf"s\.toml:{line}: search\.radius: "):
        read_scenario(bad)


def test_a_search_that_cannot_be_flown_says_so(tmp_path):
    # A target faster than one lap of the camera swath: no spiral keeps it in view (thesis 7.45-7.47).
    text = (SCENARIOS / "search_spiral.toml").read_text().replace("target_speed = 0.5", "target_speed = 50.0")
    scen = tmp_path / "s.toml"
    scen.write_text(text)
    with pytest.raises(GcsError, match=r"^the search cannot be planned: target speed 50 m/s moves"):
        plan_scenario(read_scenario(scen))


def test_a_search_plan_prints_its_summary(capsys):
    plan = plan_scenario(read_scenario(SCENARIOS / "search_spiral.toml"))
    err = capsys.readouterr().err
    assert plan.extra["pattern"] == "spiral"
    assert "search spiral by heuristic" in err and "coverage" in err


def test_plan_and_upload_and_fly_use_a_scenario_already_read(tmp_path):
    spiral = read_scenario(SCENARIOS / "search_spiral.toml")
    gone = tmp_path / "gone.toml"  # were it read again, the error would name this file
    with pytest.raises(FlightError, match=r"uav\[0\] \('uav1'\) has no vehicle"):
        plan_and_upload(gone, UploadOptions(connect=None, timeout_s=1.0, state_dir=tmp_path), scenario=spiral)
    with pytest.raises(FlightError, match="Live re-planning of search patterns is not built yet"):
        fly(gone, UploadOptions(connect=None, timeout_s=1.0, state_dir=tmp_path), FlyOptions(replan=True),
            EventLog(None), scenario=spiral)


@pytest.mark.parametrize(("entry", "said"), [('foo = "bar"', "unknown key 'foo'"),
                                             ("range = -5.0", "range must be a number above 0")])
def test_a_bad_radar_table_is_refused_by_plan_as_by_the_simulator(tmp_path, entry, said):
    from sitl.radar import Radar, WorldError

    text = (SCENARIOS / "thesis_fig4_1.toml").read_text() + f"\n[radar]\n{entry}\n"
    bad = tmp_path / "r.toml"
    bad.write_text(text)
    line = len(text.splitlines())
    with pytest.raises(GcsError, match=rf"r\.toml:{line}: radar\..*{said}"):
        read_scenario(bad)
    with pytest.raises(WorldError, match=said):
        Radar.from_file(bad)


def test_a_misspelt_array_of_tables_is_named_with_its_line(tmp_path):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text() + "\n[[wayponit]]\nat = [1.0, 2.0]\n"
    bad = tmp_path / "w.toml"
    bad.write_text(text)
    line = text.splitlines().index("[[wayponit]]") + 1
    with pytest.raises(GcsError, match=rf"w\.toml:{line}: wayponit: unknown table or key"):
        read_scenario(bad)


@pytest.mark.parametrize(("old", "new", "said"), [
    ("dt = 3.0", "dt = 0.001", "planner.horizon: a horizon of 150 s at dt = 0.001 s is 1.5e+05 steps"),
    ("horizon = 150.0", "horizon = 1000000.0", "planner.horizon: a horizon of 1e+06 s at dt = 3 s"),
])
def test_a_model_too_large_to_build_is_refused_before_building(tmp_path, old, new, said):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text()
    assert old in text
    big = tmp_path / "big.toml"
    big.write_text(text.replace(old, new))
    scenario = read_scenario(big)
    with pytest.raises(GcsError, match=re.escape(said) + r".*at most 1000 steps per UAV"):
        plan_scenario(scenario, time_limit=5.0)


def test_a_polygon_of_100000_sides_is_refused_when_read(tmp_path):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text()
    text = text.replace("polygon_sides = 10", "polygon_sides = 100000")
    big = tmp_path / "sides.toml"
    big.write_text(text)
    with pytest.raises(GcsError, match=r"vehicle\.polygon_sides: must be an integer from 4 to 64"):
        read_scenario(big)


@pytest.mark.parametrize(("old", "new", "said"), [
    ("at = [400.0, 100.0]", "lat_lon = [-67.28, -165.6]", r"waypoint\[0\]\.lat_lon: lies 20015 km from home"),
    ("at = [400.0, 100.0]", "at = [1e308, 100.0]", r"waypoint\[0\]\.at: .*beyond 100000 m from home"),
    ("f_max = 1.5", "f_max = 1e308", r"vehicle\.f_max: f_max / mass = .* is beyond 1000 m/s\^2"),
    ("mass = 2.8", "mass = 1e-308", r"vehicle\.f_max: f_max / mass = .* is beyond 1000 m/s\^2"),
])
def test_positions_and_limits_past_what_a_flat_frame_and_a_uav_allow_are_refused(tmp_path, old, new, said):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text()
    assert old in text
    bad = tmp_path / "far.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(GcsError, match=said):
        read_scenario(bad)


@pytest.mark.parametrize(("entry", "said"), [('sysid = "abc"', r"uav\[0\]\.sysid: must be an integer"),
                                             ("sysid = 300", r"uav\[0\]\.sysid: must be a MAVLink system id"),
                                             ("connect = 5", r"uav\[0\]\.connect: must be a string")])
def test_which_vehicle_flies_a_uav_is_checked_when_read(tmp_path, entry, said):
    text = (SCENARIOS / "thesis_fig4_1.toml").read_text().replace('name = "uav1"', f'name = "uav1"\n{entry}')
    bad = tmp_path / "v.toml"
    bad.write_text(text)
    line = text.splitlines().index(entry) + 1
    with pytest.raises(GcsError, match=rf"v\.toml:{line}: {said}"):
        read_scenario(bad)
