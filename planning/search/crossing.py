"""Does a flown polyline meet an obstacle? The one test the search planners share.

Touching counts as meeting: a search track is judged before any margin of its own is added, so a
track grazing an obstacle is treated as blocked and routed around. The strict continuous-time
check of a finished plan (interiors only, with a depth tolerance) is planning/safety.py.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

Point = tuple[float, float]


def meets_obstacle(points: Sequence[Point] | np.ndarray, obstacles: Sequence[BaseGeometry], *,
                   margin: float = 0.0) -> bool:
    """True when the polyline through `points` meets any of `obstacles` grown by `margin` metres.

    Fewer than two points fly no segment and meet nothing. `margin` is what the caller must keep
    between the polyline and the obstacles (e.g. the chord allowance of a bypass); 0 is the
    obstacles themselves.
    """
    if len(points) < 2 or not obstacles:
        return False
    line = LineString(points)
    if margin <= 0.0:
        return any(line.intersects(o) for o in obstacles)
    # Grown as one region: where two grown obstacles overlap there is no gap to fly through either.
    return line.intersects(unary_union(list(obstacles)).buffer(margin))
