"""Search plans from the ground: each UAV's track starts with its take-off's climb-out.

A plane takes off the way it points and climbs straight to its take-off altitude before it can
turn (planning/launch.py). A search from a UAV on the ground with a known launch heading so flies
the climb-out line first, then turns (at the line's end, never before) onto its route to the
pattern; the search's safety check and the mission's as-flown check then cover the take-off too.
The climb-out is the launch planner's: the highest take-off altitude whose climb-out clears every
known obstacle and leaves room to turn, or a LaunchError naming the obstacle and the headings that
would clear it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planning.launch import Launch, launch_altitudes, launches_needed, make_launch
from planning.plan import UavPath
from planning.problem import Problem
from planning.search.timing import Limits, Track, line

Point = tuple[float, float]

SHARED_RUNWAY_NOTE = (
    "the take-offs' climb-outs are not part of this plan: UAVs taking off from one runway one after "
    "another are not sequenced yet, so the search starts airborne at their bases, and the climb-outs "
    "are not checked against the obstacles")


def search_launches(problem: Problem) -> tuple[dict[str, Launch], list[str]]:
    """The climb-out of every UAV that starts on the ground with a known launch heading, and any
    note on why there are none. LaunchError (a ProblemError) where no climb-out is clear."""
    needed = launches_needed(problem)
    if not needed:
        return {}, []
    sep = max(problem.planner.separation, 1.0)
    starts = [problem.uavs[i].start[:2] for i, _ in needed]
    if any(math.dist(a, b) < sep for k, a in enumerate(starts) for b in starts[k + 1:]):
        return {}, [SHARED_RUNWAY_NOTE]
    out = {}
    for i, heading in needed:
        uav = problem.uavs[i]
        altitude = launch_altitudes(problem, uav, heading, problem.launch)[0]
        out[uav.name], _ = make_launch(problem, uav, heading, altitude, problem.launch)
    return out, []


def departure(launch: Launch | None, start: Point, limits: Limits) -> tuple[Track | None, Point, float]:
    """(the climb-out as track, where the route on from it begins, its length): nothing, the
    start and 0 without a launch."""
    if launch is None:
        return None, start, 0.0
    return line(launch.start, launch.end, limits), launch.end, launch.length


def launch_entries(paths: Sequence[UavPath], launches: dict[str, Launch]) -> list[dict[str, object]]:
    """plan.extra["launch"] for the paths that fly their climb-out: `steps` is the first sample at
    or past its end (the mission's waypoints begin after it, with the take-off item before them)."""
    out = []
    for p in paths:
        launch = launches.get(p.name)
        if launch is None or len(p.samples) < 2:
            continue
        xy = np.array([(s.x, s.y) for s in p.samples])
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        past = np.flatnonzero(along >= launch.length - 1.0)
        if not len(past) or past[0] == 0:
            continue  # a UAV that stays on its base takes no share and does not take off
        out.append({**launch.to_dict(), "steps": int(past[0])})
    return out


def with_launch_notes(extra: dict[str, object], entries: list[dict[str, object]]) -> dict[str, object]:
    notes = list(extra.get("notes", ()))  # type: ignore[call-overload]
    for e in entries:
        notes.append(f"{e['uav']} takes off along {e['heading_deg']:03.0f} deg to {e['altitude_m']:g} m and "
                     f"turns onto the search after {e['length_m']:.0f} m of climb-out")
    return {**extra, "launch": entries, "notes": notes}

