"""Mission items: the raw wire form shared by every transfer backend and file format.

`RawItem` mirrors MAVLink's MISSION_ITEM_INT field for field (lat/lon as degrees x 1e7), so that
what is compared after an upload is exactly what crossed the link.
"""

from __future__ import annotations

from dataclasses import dataclass

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2


@dataclass(frozen=True, kw_only=True)
class RawItem:
    """One MISSION_ITEM_INT, independent of pymavlink."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude in degrees * 1e7 (or local x for LOCAL frames)
    y: int = 0  # longitude in degrees * 1e7
    z: float = 0.0  # altitude in metres, datum given by frame
    mission_type: int = MISSION_TYPE_MISSION

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7


@dataclass(frozen=True, kw_only=True)
class MissionSet:
    """Everything one vehicle gets: mission, geofence and rally points, each as raw items."""

    mission: tuple[RawItem, ...] = ()
    fence: tuple[RawItem, ...] = ()
    rally: tuple[RawItem, ...] = ()
