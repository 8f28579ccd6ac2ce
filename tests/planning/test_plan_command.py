import json

from gcs.cli import main

SCENARIO = """
[home]
lat = 67.28
lon = 14.40
[vehicle]
v_min = 0.0
f_max = 3.0
[planner]
dt = 3.0
horizon = {horizon}
time_limit = 10.0
[[uav]]
name = "uav1"
start = [0.0, 0.0, 10.0, 0.0]
goal = [300.0, 0.0]
[[waypoint]]
at = [150.0, 40.0]
[[obstacle]]
at = [220.0, 0.0]
half_size = 20.0
"""


def test_plan_writes_a_safe_self_contained_plan_json_and_a_png(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(SCENARIO.format(horizon=39.0))
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    assert main(["plan", str(scen), "--out", str(out), "--plot", str(png), "--time-limit", "10"]) == 0
    d = json.loads(out.read_text())
    for key in ("status", "objective", "bound", "mip_gap", "solve_time_s", "dt", "home", "altitude", "uavs",
                "obstacles", "safe"):
        assert key in d
    assert d["safe"] is True and d["status"] in ("optimal", "feasible")
    # what the scenario says about the fence and rally points: no [bounds], no base, the default Δ
    assert d["bounds"] is None and d["bases"] == [] and d["waypoint_tolerance"] == 5.0
    u = d["uavs"][0]
    assert set(u["samples"][0]) == {"t", "x", "y", "vx", "vy", "fx", "fy"}
    assert u["visits"] == [{"waypoint": 0, "index": u["visits"][0]["index"]}]
    assert d["obstacles"][0]["polygon"] and d["obstacles"][0]["planned_polygon"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    err = capsys.readouterr().err
    assert "incumbent" in err and "safe" in err


def test_infeasible_scenario_exits_non_zero_with_the_reason(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(SCENARIO.format(horizon=9.0))
    assert main(["plan", str(scen), "--out", str(tmp_path / "p.json"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "no plan exists: horizon too short" in err
    assert json.loads((tmp_path / "p.json").read_text())["status"] == "infeasible"


def test_bad_scenario_names_the_field(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(SCENARIO.format(horizon=39.0).replace("half_size = 20.0", "half_size = 0"))
    assert main(["plan", str(scen), "--out", str(tmp_path / "p.json")]) == 1
    err = capsys.readouterr().err
    assert "obstacle[0].half_size: must be a positive number" in err
    assert not (tmp_path / "p.json").exists()
