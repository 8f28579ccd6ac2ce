"""In-flight mission replacement on autopilots that store uploads in place (ArduPilot).

ArduPilot writes each uploaded item over its slot as it arrives, while the vehicle flies the mission
in that storage: a re-planned mission with different items in the slots the vehicle is flying would
be flown half old, half new until it is verified (or restored). So the new mission keeps the old one's
items up to and including the current one, unchanged, and puts the new route after them; the upload
then rewrites those slots with what they already hold, and the current leg stays the old verified one
until set-current moves the vehicle onto the new route.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from missions.items import MissionSet


def keep_flown_prefix(old: MissionSet, current_seq: int, new: MissionSet, index_map: Mapping[int, int], *,
                      home: bool = True) -> tuple[MissionSet, dict[int, int]]:
    """The new mission behind old items 0..current_seq, and its seq -> plan sample map shifted to match.

    `home`: `new`'s seq 0 is home (as ArduPilot's missions are) and is dropped, since the old seq 0
    already holds it. Also used on PX4 (home=False) to keep a take-off being flown ahead of a re-plan
    that starts where its climb-out ends."""
    first = 1 if home else 0
    keep = max(0, min(current_seq, len(old.mission) - 1)) + 1 if old.mission else 0
    if keep <= first:
        return new, dict(index_map)  # nothing flown beyond home: the new mission as it is
    route = new.mission[first:]
    shift = keep - first
    items = list(old.mission[:keep]) + [replace(item, seq=item.seq + shift, current=0) for item in route]
    shifted = {seq + shift: sample for seq, sample in index_map.items() if seq >= first}
    return replace(new, mission=tuple(items)), shifted
