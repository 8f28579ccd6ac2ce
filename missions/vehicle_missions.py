"""One UAV's mission, geofence and rally points from a plan, built in one place.

`gcs export` writes what this returns and `gcs plan-and-upload` / `gcs fly` upload it, so a file
exported from a scenario (or from its plan.json, which carries the scenario's bounds, bases and
waypoint tolerance) holds exactly what would be sent to the vehicle for it.

The geofence: each known obstacle an exclusion polygon; the scenario's bounds an inclusion polygon,
or for a search plan (whose area cannot be the fence: the UAVs fly to it and turn outside it) a
4-corner inclusion rectangle around the search area, every path and base, `margin_m` out. Rally
points: every base, the one this UAV's path ends nearest first (the fence's breach return point).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

from missions.commands import NAV_TO_POSITION
from missions.convert import (
    ConversionError,
    ConvertedMission,
    ConvertOptions,
    ends_at_rest,
    plan_to_missions,
)
from missions.fence_rally import operating_area, plan_fence_and_rally
from missions.items import MissionSet, RawItem
from planning.plan import Plan, UavPath

XY = tuple[float, float]
MAV_CMD_NAV_WAYPOINT = 16
DEFAULT_TOLERANCE_M = 5.0  # the planner's default Δ, for plans that do not say theirs


@dataclass(frozen=True, kw_only=True)
class FenceOptions:
    enabled: bool = True
    margin_m: float = 100.0  # a search plan's inclusion rectangle lies this far outside all it flies


@dataclass(frozen=True, kw_only=True)
class UavMissions:
    """What one vehicle gets: its mission (with the map back to plan samples) and fence and rally."""

    converted: ConvertedMission
    fence_and_rally: MissionSet
    note: str = ""  # said to the operator: what was changed to make a drawing possible

    @property
    def mission_set(self) -> MissionSet:
        return self.converted.mission_set(self.fence_and_rally)

    @property
    def index_map(self) -> dict[int, int]:
        """Mission seq of each NAV item -> the plan sample it flies to (for MISSION_CURRENT)."""
        items, samples = self.converted.items, self.converted.sample_of_seq
        return {seq: k for seq, k in enumerate(samples)
                if k is not None and items[seq].command in NAV_TO_POSITION}


def tolerance_of(plan: Plan, fallback: float = DEFAULT_TOLERANCE_M) -> float:
    return fallback if plan.waypoint_tolerance is None else plan.waypoint_tolerance


def bases_of(plan: Plan) -> list[XY]:
    """The scenario's bases when the plan carries them, else where its paths end at rest."""
    if plan.bases is not None:
        return [(float(x), float(y)) for x, y in plan.bases]
    return [(u.samples[-1].x, u.samples[-1].y) for u in plan.uavs if u.samples and ends_at_rest(u)]


def inclusion_area(plan: Plan, *, margin_m: float = FenceOptions().margin_m) -> list[XY] | None:
    """The inclusion fence: the scenario's bounds, else a search plan's rectangle, else none."""
    if plan.bounds is not None:
        return list(plan.bounds.corners())
    search_area = plan.extra.get("search_area")
    if search_area:
        return operating_area(plan, areas=[search_area], bases=bases_of(plan), margin_m=margin_m)
    return None


def uav_missions(plan: Plan, uav: str, options: ConvertOptions, *, fence: FenceOptions = FenceOptions(),
                 area: list[XY] | None = None, drawing: bool = False) -> UavMissions:
    """Mission, fence and rally for the UAV named `uav`; ConversionError says why not.

    The plan's own waypoint tolerance, if it has one, overrides `options.waypoint_tolerance_m`.
    `area`: the inclusion fence when the caller already worked it out (inclusion_area) for all UAVs.
    `drawing`: for a map rather than a vehicle, a path no automatic end suits is drawn without one.
    """
    tolerance = tolerance_of(plan, options.waypoint_tolerance_m)
    options = dataclasses.replace(options, waypoint_tolerance_m=tolerance)
    path = _path(plan, uav)
    note = ""
    try:
        converted = plan_to_missions(plan, uav=uav, options=options)
    except ConversionError as exc:
        if not drawing or options.end != "auto":
            raise
        try:
            converted = plan_to_missions(plan, uav=uav, options=dataclasses.replace(options, end="none"))
        except ConversionError:
            raise exc from None
        note = f"drawn without an end item: {exc}"
    converted = _accept_within(converted, tolerance)
    extra = MissionSet()
    if fence.enabled:
        if area is None:
            area = inclusion_area(plan, margin_m=fence.margin_m)
        extra = plan_fence_and_rally(plan, home=plan.home, area=area, bases=_own_first(bases_of(plan), path),
                                     rally_altitude_m=options.altitude_m or plan.altitude)
    return UavMissions(converted=converted, fence_and_rally=extra, note=note)


def all_uav_missions(plan: Plan, names: Sequence[str] | None, options: ConvertOptions, *,
                     fence: FenceOptions = FenceOptions(), drawing: bool = False) -> dict[str, UavMissions]:
    """uav_missions for each UAV named (None: every UAV of the plan), in that order."""
    names = [u.name for u in plan.uavs] if names is None else list(names)
    area = inclusion_area(plan, margin_m=fence.margin_m) if fence.enabled else None
    return {name: uav_missions(plan, name, options, fence=fence, area=area, drawing=drawing)
            for name in names}


def _accept_within(converted: ConvertedMission, tolerance: float) -> ConvertedMission:
    """Accept every planned waypoint within the planner's tolerance Δ rather than half a step's
    travel: a fixed-wing that switches legs early turns inside the corner, towards the obstacle
    the plan bends around; one that switches late swings outside it. And the goal is then reached
    where the plan reaches it."""
    cap = float(max(1, math.floor(tolerance)))
    items: list[RawItem] = [
        dataclasses.replace(i, param2=min(i.param2, cap))
        if i.command == MAV_CMD_NAV_WAYPOINT and converted.sample_of_seq[i.seq] is not None else i
        for i in converted.items]
    return dataclasses.replace(converted, items=tuple(items))


def _path(plan: Plan, uav: str) -> UavPath:
    for u in plan.uavs:
        if u.name == uav:
            return u
    raise ConversionError(f"the plan has no UAV {uav!r}; it has {', '.join(u.name for u in plan.uavs)}")


def _own_first(bases: list[XY], path: UavPath) -> list[XY]:
    """All bases, the one nearest where this UAV's path ends first (its fence breach return point)."""
    if not bases or not path.samples:
        return bases
    end = path.samples[-1]
    own = min(range(len(bases)), key=lambda k: math.hypot(bases[k][0] - end.x, bases[k][1] - end.y))
    return [bases[own], *bases[:own], *bases[own + 1:]]
