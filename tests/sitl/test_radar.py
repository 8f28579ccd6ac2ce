"""The simulated radar over a world file (thesis figure 4.10 layout), without sockets."""

from __future__ import annotations

import pytest

from sitl.radar import Radar, WorldError
from sitl.vehicle import Vehicle

WORLD = """
[home]
lat = 67.28
lon = 14.40
alt = 5.0

[[uav]]
start = [0.0, 0.0, 0.0, 20.0]
goal = [0.0, 300.0]

[[obstacle]]
at = [0.0, 200.0]
half_size = 25.0
known = false

[[obstacle]]
at = [150.0, 150.0]
half_size = 25.0
known = false

[[obstacle]]
corners = [-55.0, 218.0, -5.0, 268.0]

[radar]
range = 130.0
rate_hz = 2.0
{extra}
"""


def world(tmp_path, extra: str = "") -> Radar:
    path = tmp_path / "world.toml"
    path.write_text(WORLD.format(extra=extra))
    return Radar.from_file(path, seed=1)


def test_world_holds_every_obstacle_and_home(tmp_path):
    radar = world(tmp_path)
    assert radar.home == (67.28, 14.40, 5.0)
    assert [o.centre for o in radar.obstacles] == [(0.0, 200.0), (150.0, 150.0), (-30.0, 243.0)]
    assert [o.half_extent for o in radar.obstacles] == [25.0, 25.0, 25.0]
    assert radar.inside(0.0, 190.0) == [0] and radar.inside(0.0, 0.0) == []


def test_sweep_reports_obstacles_within_range_of_their_nearest_point(tmp_path):
    radar = world(tmp_path)
    assert radar.sweep(0.0, 0.0) == []
    seen = {ob.index: dist for ob, dist, _ in radar.sweep(0.0, 100.0)}
    assert set(seen) == {0, 1, 2}
    assert seen[0] == pytest.approx(75.0)
    assert {ob.index for ob, _, _ in radar.sweep(0.0, 50.0)} == {0}  # 125 m from the first box's edge


def test_contacts_are_obstacle_distance_3d_at_the_sweep_rate(tmp_path):
    radar = world(tmp_path)
    vehicle = Vehicle(home=radar.home)
    vehicle.state.y = 100.0
    events: list[dict] = []
    first = radar.contacts(0.0, vehicle, lambda name, **kw: events.append({"event": name, **kw}))
    assert radar.contacts(0.2, vehicle, lambda *a, **k: None) == []  # 2 Hz: next sweep at 0.5 s
    assert len(radar.contacts(0.5, vehicle, lambda *a, **k: None)) == 3
    msg = next(m for m in first if m.obstacle_id == 2)
    assert (msg.get_type(), msg.frame, msg.sensor_type) == ("OBSTACLE_DISTANCE_3D", 1, 3)
    assert (msg.x, msg.y, msg.z, msg.min_distance, msg.max_distance) == (-30.0, 243.0, 0.0, 25.0, 130.0)
    assert [e["obstacle_id"] for e in events] == [0, 1, 2] and events[0]["event"] == "contact"


def test_noise_and_misses_are_seeded(tmp_path):
    noisy = world(tmp_path, "noise_m = 3.0\nmiss_rate = 0.3")
    again = world(tmp_path, "noise_m = 3.0\nmiss_rate = 0.3")
    runs = [[(o.index, c) for o, _, c in r.sweep(0.0, 100.0)] for r in (noisy, again) for _ in range(20)]
    assert runs[:20] == runs[20:]
    reported = [c for sweep in runs[:20] for _, c in sweep]
    assert 30 < len(reported) < 60  # about 70 % of 60
    assert any(abs(c[0] - round(c[0])) > 1e-6 for c in reported)


def test_bad_radar_table_is_named(tmp_path):
    with pytest.raises(WorldError, match="miss_rate"):
        world(tmp_path, "miss_rate = 2.0")
    with pytest.raises(WorldError, match="unknown key 'colour'"):
        world(tmp_path, "colour = 1")
