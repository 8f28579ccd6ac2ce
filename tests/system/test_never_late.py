"""Never late: a vehicle that flies faster than the ground station plans (a simulator at speed-up
12, as a planner twelve times slower would be) turns away from a close contact first and plans
from its hold; in real time, a contact seen late is still cleared. Judged by the simulator's truth
(tests/real/test_never_late.py flies the same on ArduPlane)."""

import json
from pathlib import Path

from gcs.demo import clearance, goal_time, true_track
from gcs.flight import EventLog
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, load
from sitl import Sitl, SitlConfig

from .test_flight_replan import WORLD


def events(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def fly_one(tmp_path: Path, *, speedup: float, radar_range: float):
    """One hidden 100-m square straight on the path to the goal (as tests/system/test_flight_replan)."""
    path = tmp_path / "world.toml"
    text = WORLD.format(obstacles="[[obstacle]]\nat = [0.0, 200.0]\nhalf_size = 50.0\nknown = false",
                        heading=0.0).replace("range = 130.0", f"range = {radar_range}")
    path.write_text(text, encoding="utf-8")
    sitl_log = tmp_path / "sitl.jsonl"
    log = EventLog(tmp_path / "flight.jsonl")
    config = SitlConfig(listen="tcpin:127.0.0.1:0", world=str(path), log=str(sitl_log), speedup=speedup,
                        boot_no_space_s=0.0)
    with Sitl(config) as sim:
        upload = UploadOptions(connect=sim.connect_url, timeout_s=10.0, state_dir=tmp_path, takeoff_alt=10.0)
        result = fly(path, upload, FlyOptions(), log)
    log.close()
    track = true_track(sitl_log, goal_time(sitl_log, max(result.flight.index_map)))
    truth = [o.polygon for o in load(path).problem.obstacles]
    return result, events(tmp_path / "flight.jsonl"), clearance(track, truth)


def test_at_speedup_12_the_vehicle_turns_away_first_and_never_enters_the_obstacle(tmp_path):
    result, log, cleared = fly_one(tmp_path, speedup=12.0, radar_range=80.0)
    replans = [e for e in log if e["type"] == "replan"]
    # An 80-m radar gives about 4 vehicle s of warning; planning and uploading cost 6-9 at this
    # speed-up: the vehicle holds before the first plan, and plans from the hold.
    assert replans and replans[0]["status"] == "escaped", [e["status"] for e in replans]
    holds = [e for e in log if e["type"] == "hold" and e["status"] == "commanded"]
    assert holds and all(h["clear"] for h in holds)
    assert any(e["status"] == "verified" and e["resume"] for e in replans)
    assert cleared > 0.0, f"the true vehicle entered the obstacle ({cleared:.1f} m)"
    assert result.complete


def test_in_real_time_a_contact_seen_late_is_still_cleared(tmp_path):
    # A 45-m radar sees the obstacle straight on the path about 2 s before it gets there.
    result, log, cleared = fly_one(tmp_path, speedup=1.0, radar_range=45.0)
    assert [e for e in log if e["type"] == "replan"], "the contact caused no re-plan"
    assert cleared > 0.0, f"the true vehicle entered the obstacle ({cleared:.1f} m)"
    assert result.complete
