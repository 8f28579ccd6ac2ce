"""Staggered take-offs: a UAV is held on its base only for the UAVs it would come too close to."""

import math

from planning.plan import Sample, UavPath
from planning.search.separation import closest_approach, delayed, separate


def _circling(name: str, cx: float, *, r: float = 100.0, seconds: int = 1500, rest: int = 3) -> UavPath:
    """At rest on its base for `rest` s, then circling (radius r, 0.2 rad/s) around (cx, 0)."""
    samples = [Sample(t=float(k), x=cx + r, y=0.0, vx=0.0, vy=0.0) for k in range(rest)]
    for k in range(seconds):
        a = 0.2 * k
        samples.append(Sample(t=float(rest + k), x=cx + r * math.cos(a), y=r * math.sin(a),
                              vx=-0.2 * r * math.sin(a), vy=0.2 * r * math.cos(a)))
    return UavPath(name=name, samples=tuple(samples))


def test_a_pair_before_it_that_cannot_be_kept_apart_does_not_hold_back_a_uav_far_away():
    # The first two circle one spot, 10 m across, for longer than any hold (600 s); the third is
    # 10 km off.
    paths = [_circling("a", 0.0, r=5.0), _circling("b", 0.0, r=5.0), _circling("c", 10_000.0)]
    out, notes = separate(list(paths), 50.0)
    assert closest_approach(out[:2]) < 50.0  # held the most it may be, still too close
    assert [n.split()[0] for n in notes] == ["b"]  # only b is held; c takes off on time
    assert out[2] is paths[2]


def test_a_uav_sharing_the_base_is_held_until_it_keeps_its_distance():
    paths = [_circling("a", 0.0, seconds=60), _circling("b", 0.0, seconds=60)]
    out, notes = separate(list(paths), 50.0)
    assert closest_approach(out) >= 50.0
    held = float(notes[0].split()[3])
    assert held % 5 == 0 and closest_approach([paths[0], delayed(paths[1], held - 5.0)]) < 50.0
