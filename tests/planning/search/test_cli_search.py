"""`gcs plan` on search scenarios: plan.json with the certificate, PNG, errors with the line."""

import json
from pathlib import Path

from gcs.cli import main

SCENARIOS = Path(__file__).parents[3] / "scenarios"


def test_gcs_plan_writes_search_plan_with_certificate_and_png(tmp_path, capsys):
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    rc = main(["plan", str(SCENARIOS / "search_spiral.toml"), "--out", str(out), "--plot", str(png),
               "--quiet"])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["pattern"] == "spiral" and d["planner_used"] == "heuristic"
    assert set(d["coverage"]) >= {"fraction", "overlap_fraction", "seen_area_m2", "area_m2"}
    assert d["coverage"]["fraction"] >= 0.99 and d["safe"] is True
    assert d["total_time_s"] >= d["flight_time_s"] > 0
    assert png.stat().st_size > 10_000
    assert "coverage" in capsys.readouterr().err


def test_gcs_plan_names_bad_search_field_and_line(tmp_path, capsys):
    text = (SCENARIOS / "search_sector.toml").read_text()
    text = text.replace("camera_range = 120.0", "camera_range = 0.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith("camera_range"))
    rc = main(["plan", str(bad), "--out", str(tmp_path / "p.json"), "--quiet"])
    assert rc != 0
    err = capsys.readouterr().err
    assert f"bad.toml:{line}: search.camera_range: must be > 0 m" in err
    assert not (tmp_path / "p.json").exists()  # nothing half-done written
