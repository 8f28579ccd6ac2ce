"""Where the vehicle is in its mission: mission items (seq) against the plan samples behind them.

The vehicle reports items; the plan knows samples, waypoints and obstacles. `index_map` (mission
seq -> plan sample index, from the converter) joins the two. Pure functions of those values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from gcs.contacts import VehiclePose
from missions.items import MissionSet
from planning.plan import Sample, UavPath

MISSION_STATE_NO_MISSION = 1  # MAVLink MISSION_STATE enum: none, or (PX4) one its check refused
MISSION_STATE_COMPLETE = 5
LOITER_COMMANDS = (17, 18, 19, 31)  # MAV_CMD_NAV_LOITER_UNLIM, _TURNS, _TIME, _TO_ALT
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LAND = 21
NAV_COMMAND_LIMIT = 100  # MAV_CMD_NAV_* are below 100

XY = tuple[float, float]


def remaining_path(samples: Sequence[Sample], index_map: Mapping[int, int], current_seq: int,
                   pose: VehiclePose | None) -> list[XY]:
    """What the vehicle will fly: from where it is straight to its current item, then the plan's
    samples from there on (the thinned items lie on them)."""
    mapped = sorted(s for s in index_map if s >= current_seq)
    first = index_map[mapped[0]] if mapped else len(samples) - 1
    pts = [(s.x, s.y) for s in samples[first:]]
    if pose is not None:
        pts.insert(0, (pose.x, pose.y))
    return pts


def first_item_ahead(samples: Sequence[Sample], index_map: Mapping[int, int], at: XY) -> int:
    """The mapped item at the end of the plan leg nearest `at`."""
    seqs = sorted(index_map)
    if not seqs:
        return 0
    pts = [(samples[index_map[s]].x, samples[index_map[s]].y) for s in seqs]
    best, best_d = 0, math.inf
    for i in range(len(pts) - 1):
        d = point_segment_distance(at, pts[i], pts[i + 1])
        if d < best_d - 1e-9:
            best, best_d = i + 1, d
    return seqs[best]


def passed_waypoints(path: UavPath, index_map: Mapping[int, int], current_seq: int) -> set[int]:
    """Scenario waypoints `path` visits before the item the vehicle is flying to."""
    target = index_map.get(current_seq)
    if target is None:
        return set()
    return {v.waypoint for v in path.visits if v.index < target}


def loitering_at_end(samples: Sequence[Sample], missions: MissionSet, index_map: Mapping[int, int],
                     current_seq: int, pose: VehiclePose | None) -> bool:
    """A plan ending in a loiter is flown once the vehicle circles there (a loiter without end
    is never reported reached)."""
    if not index_map or pose is None or current_seq != max(index_map):
        return False
    item = next((i for i in missions.mission if i.seq == current_seq), None)
    if item is None or item.command not in LOITER_COMMANDS:
        return False
    s = samples[index_map[current_seq]]
    radius = abs(item.param2 if item.command == 31 else item.param3) or 60.0
    return math.dist((pose.x, pose.y), (s.x, s.y)) <= 1.5 * radius + 10.0


def on_final_landing(missions: MissionSet, current_seq: int) -> bool:
    """The vehicle's current item is the mission's last navigation item and it is a landing.

    ArduPlane never reports such an item reached nor the mission complete: it lands, disarms and
    stays on the item. Together with the disarm, this is how the end of the flight shows.
    """
    nav = [i for i in missions.mission if i.command < NAV_COMMAND_LIMIT]
    return bool(nav) and nav[-1].seq == current_seq and nav[-1].command == MAV_CMD_NAV_LAND


def point_segment_distance(p: XY, a: XY, b: XY) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n = dx * dx + dy * dy
    u = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / n))
    return math.hypot(p[0] - ax - u * dx, p[1] - ay - u * dy)
