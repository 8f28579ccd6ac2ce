"""Seeded random missions through every format that imports: what comes back is what went in."""

from __future__ import annotations

import numpy as np
import pytest

from missions.formats import qgc_plan, wpl
from missions.items import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_RALLY,
    MissionItem,
    MissionSet,
    RawItem,
    raw_items_equal,
)

COMMANDS = (16, 17, 18, 19, 20, 21, 22, 31, 177, 178, 183, 189, 201, 206)
FRAMES = (0, 2, 3, 5, 6, 10, 11)


def _param(rng: np.random.Generator) -> float:
    kind = rng.integers(5)
    if kind == 0:
        return float("nan")
    if kind == 1:
        return 0.0
    if kind == 2:
        return float(rng.integers(-300, 300))
    return float(rng.normal(0, 10.0 ** rng.integers(-3, 6)))


def _lat(rng: np.random.Generator) -> int:
    return int(rng.integers(-900_000_000, 900_000_001))  # degrees * 1e7, poles included


def _lon(rng: np.random.Generator) -> int:
    return int(rng.integers(-1_800_000_000, 1_800_000_001))


def _mission(rng: np.random.Generator, n: int, *, with_home: bool) -> list[RawItem]:
    items = []
    if with_home:
        home_alt = float(rng.normal(100, 50))
        items.append(RawItem(seq=0, frame=0, command=16, x=_lat(rng), y=_lon(rng), z=home_alt))
    for seq in range(len(items), n):
        frame = int(rng.choice(FRAMES))
        global_frame = frame != 2
        items.append(RawItem(
            seq=seq, frame=frame, command=int(rng.choice(COMMANDS)), autocontinue=int(rng.integers(2)),
            param1=_param(rng), param2=_param(rng), param3=_param(rng), param4=_param(rng),
            x=_lat(rng) if global_frame else int(rng.integers(-1000, 1000)),
            y=_lon(rng) if global_frame else int(rng.integers(-1000, 1000)),
            z=float(rng.normal(0, 10.0 ** rng.integers(0, 4)))))
    return items


def _fence_and_rally(rng: np.random.Generator) -> tuple[tuple[RawItem, ...], tuple[RawItem, ...]]:
    fence: list[RawItem] = []
    for _ in range(int(rng.integers(0, 4))):
        n = int(rng.integers(3, 9))
        command = int(rng.choice((5001, 5002)))
        for _ in range(n):
            fence.append(RawItem(seq=len(fence), frame=0, command=command, autocontinue=0, param1=float(n),
                                 x=_lat(rng), y=_lon(rng), mission_type=MISSION_TYPE_FENCE))
    for _ in range(int(rng.integers(0, 3))):
        fence.append(RawItem(seq=len(fence), frame=0, command=int(rng.choice((5003, 5004))), autocontinue=0,
                             param1=float(rng.uniform(1, 5000)), x=_lat(rng), y=_lon(rng),
                             mission_type=MISSION_TYPE_FENCE))
    if rng.integers(2):
        fence.append(RawItem(seq=len(fence), frame=0, command=5000, autocontinue=0, x=_lat(rng), y=_lon(rng),
                             z=float(rng.uniform(0, 200)), mission_type=MISSION_TYPE_FENCE))
    rally = tuple(RawItem(seq=k, frame=3, command=5100, autocontinue=0, x=_lat(rng), y=_lon(rng),
                          z=float(rng.uniform(0, 300)), mission_type=MISSION_TYPE_RALLY)
                  for k in range(int(rng.integers(0, 4))))
    return tuple(fence), rally


@pytest.mark.parametrize("seed", range(20))
def test_waypoints_round_trip_random_missions(seed):
    rng = np.random.default_rng(seed)
    items = _mission(rng, int(rng.integers(1, 60)), with_home=bool(rng.integers(2)))
    assert raw_items_equal(wpl.parse(wpl.dump(items)), items)
    assert raw_items_equal([MissionItem.from_raw(i).to_raw(i.seq) for i in items], items)


@pytest.mark.parametrize("seed", range(20))
def test_plan_round_trip_random_mission_sets(seed):
    rng = np.random.default_rng(1000 + seed)
    ardupilot = bool(rng.integers(2))
    fence, rally = _fence_and_rally(rng)
    ms = MissionSet(mission=tuple(_mission(rng, int(rng.integers(1, 60)), with_home=ardupilot)), fence=fence,
                    rally=rally)
    text = qgc_plan.dump(ms, firmware_type=3 if ardupilot else 12, home=(1.0, 2.0, 3.0))
    back = qgc_plan.parse(text)
    for part in ("mission", "fence", "rally"):
        assert raw_items_equal(getattr(back, part), getattr(ms, part)), part


def test_written_mission_files_get_the_usual_mode_not_a_private_one(tmp_path):
    import os

    from missions.formats import write_text_atomic

    umask = os.umask(0o022)
    try:
        target = tmp_path / "m.waypoints"
        write_text_atomic(target, "QGC WPL 110\n")
        assert target.stat().st_mode & 0o777 == 0o644  # mkstemp alone gives 0600
        assert target.read_text() == "QGC WPL 110\n"
    finally:
        os.umask(umask)


def test_a_mission_set_is_written_whole_or_not_at_all(tmp_path):
    """A side file that cannot be written leaves none of the set behind (issue 15: a download
    of --type all left half the set on disk). Here the fence file's temporary name is past the
    255-byte name limit while the mission's is not."""
    from missions.formats import write_mission_file
    from missions.items import MissionSet
    from sitl.sample_missions import rally_points, square_fence, survey_mission

    target = tmp_path / ("a" * 230 + ".waypoints")  # 240 bytes: its temporary name fits, the fence's not
    with pytest.raises(OSError):
        write_mission_file(target, MissionSet(mission=survey_mission(5), fence=square_fence(),
                                              rally=rally_points(1)))
    assert list(tmp_path.iterdir()) == []  # neither the mission nor any temporary file
