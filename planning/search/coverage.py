"""Coverage certificate: how much of the search area the camera actually saw along the flown path.

`fraction` is exact up to shapely's buffer resolution: the union over UAVs of the camera range
around the continuous flown path (straight between samples), intersected with the area. Overlap
and timing need to know *when* each spot is seen, so they are measured on a grid of cell centres:
a spot is seen twice when the camera leaves it and comes back later (or a second UAV sees it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import shapely
from shapely import STRtree, contains_xy, make_valid
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from planning.plan import UavPath


@dataclass(frozen=True, kw_only=True)
class Coverage:
    fraction: float  # seen area / area
    overlap_fraction: float  # area seen on two or more separate passes / area
    seen_area_m2: float
    area_m2: float
    first_seen_s: float | None  # time the camera first sees part of the area
    last_seen_s: float | None  # time the last spot of the area is first seen

    def to_dict(self) -> dict[str, float | None]:
        return asdict(self)


FOOTPRINT_CHUNK = 256  # points per buffered piece of a path


def footprint(xy: Sequence[tuple[float, float]] | np.ndarray, r_cam: float,
              quad_segs: int = 32) -> BaseGeometry:
    """The ground within r_cam of the polyline through `xy`.

    Buffered in overlapping pieces and united: GEOS's buffer of one long polyline that crosses and
    doubles back on itself (an expanding square's legs, a bypass) can come back invalid and too
    large (measured: 11.75 km2 instead of 11.25, hiding a 0.3 km2 gap), the pieces' union does not."""
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return Polygon()
    if len(pts) == 1:
        return Point(pts[0]).buffer(r_cam, quad_segs=quad_segs)
    parts = [LineString(pts[i:i + FOOTPRINT_CHUNK + 1]).buffer(r_cam, quad_segs=quad_segs)
             for i in range(0, len(pts) - 1, FOOTPRINT_CHUNK)]
    out = unary_union(parts)
    return out if out.is_valid else make_valid(out)


def _densified(path: UavPath, step: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([s.t for s in path.samples])
    xy = np.array([(s.x, s.y) for s in path.samples])
    if len(t) < 2:
        return t, xy
    seg = np.hypot(*np.diff(xy, axis=0).T)
    n = np.maximum(1, np.ceil(seg / step)).astype(int)
    out_t, out_xy = [t[:1]], [xy[:1]]
    for i, k in enumerate(n):
        f = np.arange(1, k + 1) / k
        out_t.append(t[i] + (t[i + 1] - t[i]) * f)
        out_xy.append(xy[i] + (xy[i + 1] - xy[i]) * f[:, None])
    return np.concatenate(out_t), np.vstack(out_xy)


def certify(paths: Sequence[UavPath], area: Polygon, r_cam: float, *, cells: int = 20000) -> Coverage:
    """The certificate for the UAV paths flown over `area` with a camera of range r_cam."""
    if r_cam <= 0:
        raise ValueError("camera range must be > 0")
    footprints = [footprint([(s.x, s.y) for s in p.samples], r_cam) for p in paths if p.samples]
    seen = unary_union(footprints).intersection(area) if footprints else Polygon()
    area_m2 = float(area.area)

    # Grid of spots inside the area, about `cells` of them.
    x0, y0, x1, y1 = area.bounds
    h = max(math.sqrt((x1 - x0) * (y1 - y0) / cells), r_cam / 50.0)
    gx, gy = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    gx, gy = gx.ravel(), gy.ravel()
    inside = contains_xy(area, gx, gy)
    gx, gy = gx[inside], gy[inside]
    passes = np.zeros(len(gx), dtype=int)
    first = np.full(len(gx), np.inf)
    tree = STRtree(shapely.points(gx, gy)) if len(gx) else None
    for p in paths:
        t, xy = _densified(p, step=r_cam / 20.0)
        if tree is None or not len(t):
            continue
        # Which spots each path point sees, as (point, spot) pairs: a spatial index instead of the
        # full spots x points distance matrix (25 s of a 27 s plan on a long track).
        pt, spot = tree.query(shapely.points(xy), predicate="dwithin", distance=r_cam)
        if not len(pt):  # this UAV sees none of the area (e.g. it stays on a far base)
            continue
        order = np.lexsort((pt, spot))
        pt, spot = pt[order], spot[order]
        new_spot = np.concatenate([[True], spot[1:] != spot[:-1]])
        # A pass starts at a spot's first seeing point and wherever the points seeing it skip one.
        starts = new_spot | np.concatenate([[True], np.diff(pt) > 1])
        passes += np.bincount(spot[starts], minlength=len(gx))
        heads = spot[new_spot]
        first[heads] = np.minimum(first[heads], t[pt[new_spot]])
    seen_spots = np.isfinite(first)
    n = max(len(gx), 1)
    return Coverage(
        fraction=float(seen.area / area_m2) if area_m2 > 0 else 0.0,
        overlap_fraction=float(np.count_nonzero(passes >= 2) / n),
        seen_area_m2=float(seen.area),
        area_m2=area_m2,
        first_seen_s=float(first[seen_spots].min()) if seen_spots.any() else None,
        last_seen_s=float(first[seen_spots].max()) if seen_spots.any() else None,
    )
