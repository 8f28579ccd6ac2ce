"""Never late on the real ArduPlane: at speed-up 12 (a ground station twelve times slower than the
plane) with a radar that sees 250 m, each contact is seen only seconds before the plane would be
in it, less than a re-plan takes. The plane turns away into a clear hold first, plans from there,
and flies on to the goal without entering an obstacle. The field is bench/real_flight.py's."""

from __future__ import annotations

import json

from shapely.geometry import LineString, Polygon

from bench.real_flight import HOME, Wind, obstacle_field
from gcs.demo import OnboardRadar, clearance
from gcs.flight import EventLog
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, load
from tests.real.autopilots import arduplane

INSTANCE = 6  # shared with test_wind.py: modules run one after another
SEED = 2


def test_a_plane_faster_than_its_planner_holds_first_and_never_enters_an_obstacle(tmp_path):
    text = obstacle_field(SEED, known=False, wind=Wind(0.0, 0.0)).replace("range = 400.0", "range = 250.0")
    path = tmp_path / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    sc = load(path)
    said: list[str] = []
    log = EventLog(tmp_path / "flight.jsonl")
    radar = OnboardRadar(sc, seed=SEED)
    try:
        with arduplane(INSTANCE, tmp_path, speedup=12, home=(*HOME, sc.problem.home.heading)) as vehicle:
            upload = UploadOptions(connect=vehicle.connect_url, timeout_s=60.0,
                                   state_dir=tmp_path / "backups")
            options = FlyOptions(replan=True, contact_source=radar, sighted=radar.seen_from)
            result = fly(path, upload, options, log, scenario=sc, say=said.append)
    finally:
        log.close()
    events = [json.loads(line) for line in (tmp_path / "flight.jsonl").read_text().splitlines()]
    replans = [e for e in events if e["type"] == "replan"]
    assert any(e["status"] == "escaped" for e in replans), [(e["rung"], e["status"]) for e in replans]
    holds = [e for e in events if e["type"] == "hold" and e["status"] == "commanded"]
    assert holds and all(h["clear"] for h in holds), holds
    assert any(e["status"] == "verified" and e["resume"] for e in replans)
    track, truth = list(result.flight.track), [o.polygon for o in sc.problem.obstacles]
    assert not any(LineString(track).intersects(Polygon(p)) for p in truth), said
    assert clearance(track, truth) > 0.0
    assert result.complete, said
