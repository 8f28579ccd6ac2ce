"""Flights in wind on the real ArduPlane (SIM_WIND_SPD / SIM_WIND_DIR set over PARAM_SET): from the
ground with the scenario's [wind], and from the air with the wind the vehicle estimates.

The field is bench/real_flight.py's seed 3, where 7.5 m/s behind the take-off once ran the plane
past the waypoint ending its planned climb-out, and it looped 41 m into an obstacle.
"""

from __future__ import annotations

import json

import pytest
from shapely.geometry import LineString, Polygon

from bench.real_flight import HOME, Wind, obstacle_field
from gcs.demo import clearance
from gcs.flight import EventLog
from gcs.fly_pipeline import FlyOptions, fly
from gcs.pipeline import UploadOptions, load
from missions.commands import MAV_CMD_DO_CHANGE_SPEED
from tests.real.autopilots import arduplane
from tests.real.in_flight import set_params, take_off_and_circle

INSTANCE = 6


def _fly(tmp_path, text: str, wind: Wind, *, airborne: bool):
    path = tmp_path / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    sc = load(path)
    said: list[str] = []
    log = EventLog(tmp_path / "flight.jsonl")
    try:
        with arduplane(INSTANCE, tmp_path, home=(*HOME, sc.problem.home.heading)) as vehicle:
            set_params(vehicle.second_url, {"SIM_WIND_SPD": wind.speed, "SIM_WIND_DIR": wind.from_deg})
            if airborne:
                take_off_and_circle(vehicle.second_url)
            upload = UploadOptions(connect=vehicle.connect_url, timeout_s=60.0,
                                   state_dir=tmp_path / "backups")
            result = fly(path, upload, FlyOptions(replan=False), log, say=said.append, scenario=sc)
    finally:
        log.close()
    track = list(result.flight.track)
    truth = [o.polygon for o in sc.problem.obstacles]
    assert result.complete, said
    assert not any(LineString(track).intersects(Polygon(p)) for p in truth), said
    assert clearance(track, truth) > 0.0
    events = [json.loads(line) for line in (tmp_path / "flight.jsonl").read_text().splitlines()]
    return result, said, events


def test_a_take_off_with_the_wind_behind_flies_the_plan_clear_of_the_obstacles(tmp_path):
    wind = Wind(8.0, 270.0)
    result, said, _ = _fly(tmp_path, obstacle_field(3, known=True, wind=wind), wind, airborne=False)
    plan = result.run.plan
    assert plan.wind == pytest.approx((0.0, 8.0))  # from the west: the air moves east
    (launch,) = plan.extra["launch"]
    assert launch["length_m"] > 239.0  # what the plane flew to 60 m with 8 m/s behind it
    missions, _ = result.run.converted["uav1"]
    speeds = [i.param2 for i in missions.mission if i.command == MAV_CMD_DO_CHANGE_SPEED]
    ground = [((s.vx ** 2 + s.vy ** 2) ** 0.5) for s in plan.uavs[0].samples[launch["steps"]:]]
    assert speeds and min(speeds) < min(ground)  # airspeeds: slower than the tailwind carries it


def test_a_flying_vehicle_is_planned_with_its_own_wind_estimate_and_joins_its_plan(tmp_path):
    wind = Wind(8.0, 45.0)
    text = obstacle_field(2, known=True, wind=Wind(0.0, 0.0))  # no [wind]: the vehicle's is taken
    result, said, events = _fly(tmp_path, text, wind, airborne=True)
    assert any("estimates the wind at" in s and "planned with it" in s for s in said), said
    assert any("put on a 80 m loiter" in s for s in said), said
    assert result.run.plan.wind != (0.0, 0.0)
    kinds = [e["type"] for e in events]
    assert "join" in kinds and kinds.index("join") < next(
        i for i, e in enumerate(events) if e["type"] == "mode" and e.get("mode") == "AUTO")
