"""Write seeded random obstacle fields as scenario files (scenarios/random_field_s<seed>.toml).

Usage: python bench/milp_fields.py [SEED ...]   (default seeds 1 2 3). Deterministic per seed.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "scenarios"

TEMPLATE = """# Seeded random obstacle field (bench/milp_fields.py, seed {seed}): min fuel from (20, 20)
# through one waypoint to ({gx}, {gy}) at the last step, {n} rectangles inside a 700 m square. f_max = 3 N
# (turn radius about 370 m at 20 m/s instead of the thesis's 740 m) so that the field is not a
# test of sluggishness alone.
[home]
lat = 67.28
lon = 14.40
alt = 0.0

[vehicle]
mass = 2.8
v_max = 20.0
v_min = 5.0
f_max = 3.0
polygon_sides = 10
altitude = 100.0

[planner]
dt = 3.0
horizon = 120.0
cost = "fuel"
waypoint_tolerance = 5.0
time_limit = 60.0
corner_cutting = "inter_sample"

[bounds]
corners = [0.0, 0.0, 700.0, 700.0]

[[uav]]
name = "uav1"
start = [20.0, 20.0, 6.0, 6.0]
goal = [{gx}, {gy}]

[[waypoint]]
at = [{wx}, {wy}]
"""


def field(seed: int) -> str:
    rng = random.Random(seed)
    goal = (650.0, 650.0)
    wp = (round(rng.uniform(150, 550), 1), round(rng.uniform(150, 550), 1))
    keep_clear = [(20.0, 20.0), goal, wp]
    rects: list[tuple[float, float, float, float]] = []
    while len(rects) < 6:
        cx, cy = rng.uniform(100, 600), rng.uniform(100, 600)
        hx, hy = rng.uniform(20, 45), rng.uniform(20, 45)
        if any(abs(cx - p[0]) < hx + 40 and abs(cy - p[1]) < hy + 40 for p in keep_clear):
            continue
        if any(abs(cx - (r[0] + r[2]) / 2) < hx + (r[2] - r[0]) / 2 + 30
               and abs(cy - (r[1] + r[3]) / 2) < hy + (r[3] - r[1]) / 2 + 30 for r in rects):
            continue
        rects.append((round(cx - hx, 1), round(cy - hy, 1), round(cx + hx, 1), round(cy + hy, 1)))
    text = TEMPLATE.format(seed=seed, gx=goal[0], gy=goal[1], wx=wp[0], wy=wp[1], n=len(rects))
    for r in rects:
        text += f"\n[[obstacle]]\ncorners = [{r[0]}, {r[1]}, {r[2]}, {r[3]}]\n"
    return text


def main(argv: list[str]) -> int:
    seeds = [int(a) for a in argv] or [1, 2, 3]
    for s in seeds:
        path = OUT / f"random_field_s{s}.toml"
        path.write_text(field(s), encoding="utf-8")
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
