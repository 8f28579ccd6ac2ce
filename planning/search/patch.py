"""Patches for what a search track left unseen around known obstacles.

Going around an obstacle (a lawnmower lane cut where its waypoints fall inside it, a pattern's
bypass) keeps the UAV a routing margin and more away from it, and on the far side of the way
around the camera misses a strip it could have seen. The patch puts stops back where they help:

  * waypoints of the lawnmower grid over each unseen piece, those clear of the obstacles kept;
  * where an unseen piece lies along an obstacle, the ring around that obstacle just outside the
    routing margin (flying it sees r_cam minus the margin into the obstacle and all around it).

What lies deeper inside an obstacle than the camera reaches from the ring cannot be seen at all;
`blind` is that part, and the certificate's notes say how much of the area it is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely import contains_xy
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from planning.geometry import enlarge
from planning.problem import Problem
from planning.search import dubins, lawnmower
from planning.search.coverage import footprint
from planning.search.routing import Point, route_margin
from planning.search.spec import SearchSpec
from planning.search.timing import Limits

RING_CLEARANCE_M = 2.0  # the ring sits this far outside the routing margin, so it is clear of it
SLIVER = 1e-3  # unseen pieces smaller than this share of the area are not worth a stop


def blocked_region(problem: Problem, limits: Limits) -> BaseGeometry | None:
    """Known obstacles grown by the routing margin: where no stop may lie. Mitred like the
    visibility graph's growth (planning.geometry.enlarge), so a stop just outside it is never
    inside the grown obstacle a route starts from."""
    shapes = [Polygon(enlarge(o.polygon, route_margin(limits))) for o in problem.known_obstacles]
    return unary_union(shapes) if shapes else None


def blind_region(problem: Problem, spec: SearchSpec, limits: Limits) -> BaseGeometry | None:
    """The part of the area no flyable point sees: deeper than r_cam inside the blocked region."""
    blocked = blocked_region(problem, limits)
    if blocked is None:
        return None
    ring = blocked.buffer(RING_CLEARANCE_M, join_style="mitre")
    return ring.buffer(-spec.camera_range).intersection(spec.area)


def seen_by(lines: Sequence[Sequence[Point]], r_cam: float) -> BaseGeometry:
    return unary_union([footprint(xy, r_cam, quad_segs=8) for xy in lines if len(xy)])


def unseen(lines: Sequence[Sequence[Point]], problem: Problem, spec: SearchSpec,
           limits: Limits) -> BaseGeometry:
    """What of the area the flown lines miss and some flyable point could see."""
    miss = spec.area.difference(seen_by(lines, spec.camera_range))
    blind = blind_region(problem, spec, limits)
    return miss.difference(blind) if blind is not None else miss


def _ring_stops(component: BaseGeometry, blocked: BaseGeometry, r_cam: float, step: float) -> list[Point]:
    """Points on the ring around `blocked` that see part of `component`, in order along the ring,
    starting after the longest run of useless points so the kept ones form one run."""
    out: list[Point] = []
    for piece in getattr(blocked, "geoms", [blocked]):
        if piece.distance(component) > r_cam:
            continue
        ring = piece.buffer(RING_CLEARANCE_M, join_style="mitre").exterior
        n = max(8, math.ceil(ring.length / step))
        pts = [ring.interpolate(k / n, normalized=True) for k in range(n)]
        useful = [p.distance(component) < r_cam * 0.95 for p in pts]
        if not any(useful):
            continue
        if all(useful):
            out.extend((p.x, p.y) for p in pts)
            continue
        # Rotate so the list starts just after a useless point: the useful ones then come in runs.
        first = next(i for i in range(n) if not useful[i - 1] and useful[i])
        order = [(first + k) % n for k in range(n)]
        run = [(pts[i].x, pts[i].y) for i in order if useful[i]]
        out.extend(run)
    return out


def patch_stops(miss: BaseGeometry, problem: Problem, spec: SearchSpec,
                limits: Limits) -> list[list[Point]]:
    """Runs of stops that see the unseen pieces of `miss` (see the module docstring)."""
    if miss.is_empty or miss.area < SLIVER * spec.area.area:
        return []
    blocked = blocked_region(problem, limits)
    r, g = spec.camera_range, spec.gamma
    runs: list[list[Point]] = []
    pieces = sorted((p for p in getattr(miss, "geoms", [miss]) if p.area > 0), key=lambda p: -p.area)
    for piece in pieces:
        if piece.area < SLIVER * spec.area.area / 10:
            continue
        rest = piece
        if blocked is not None and piece.distance(blocked) < r:
            ring = _ring_stops(piece, blocked, r, step=lawnmower.spacing(r, g))
            if ring:
                runs.append(ring)
                rest = piece.difference(seen_by([ring], r))
        for part in getattr(rest, "geoms", [rest]):
            if not isinstance(part, Polygon) or part.area < SLIVER * spec.area.area / 10:
                continue
            for lane in lawnmower.lanes(part, r, g):
                free = [p for p in lane if blocked is None or not contains_xy(blocked, p[0], p[1])]
                if free:
                    runs.append(free)
    return runs


def chain(runs: list[list[Point]], start: Point, *, heading: float | None = None,
          turn_radius: float = 0.0) -> list[list[Point]]:
    """The runs in nearest-first order from `start`, each turned to be flown from its nearer end.

    With a `heading` at `start` and a `turn_radius` (the vehicle's at v_min), "nearest" is the
    shortest Dubins path onto the run's first leg: a wide-turning vehicle then takes a lane it can
    turn into rather than the neighbouring one behind it, which would need a loop."""
    left = [list(r) for r in runs]
    here: Point = start
    out: list[list[Point]] = []
    h = heading
    while left:
        if h is None or turn_radius <= 0:
            k, flip = min(((i, f) for i in range(len(left)) for f in (False, True)),
                          key=lambda kf: math.dist(here, left[kf[0]][-1 if kf[1] else 0]))
        else:
            k, flip = min(((i, f) for i in range(len(left)) for f in (False, True)),
                          key=lambda kf: _turn_cost(here, h, left[kf[0]][::-1] if kf[1] else left[kf[0]],
                                                    turn_radius))
        run = left.pop(k)
        if flip:
            run.reverse()
        prev = out[-1][-1] if out else here
        out.append(run)
        a, b = (run[-2], run[-1]) if len(run) > 1 else (prev, run[-1])
        h = math.atan2(b[1] - a[1], b[0] - a[0]) if math.dist(a, b) > 1e-9 else h
        here = run[-1]
    return out


def _turn_cost(here: Point, heading: float, run: list[Point], radius: float) -> float:
    """Length of the shortest Dubins path from (here, heading) onto the run's first leg."""
    first = run[0]
    if math.dist(here, first) < 1e-9:
        return 0.0
    nxt = run[1] if len(run) > 1 else None
    if nxt is None or math.dist(first, nxt) < 1e-9:
        h1 = math.atan2(first[1] - here[1], first[0] - here[0])
    else:
        h1 = math.atan2(nxt[1] - first[1], nxt[0] - first[0])
    ways = dubins.paths(here, heading, first, h1, radius)
    return ways[0].length if ways else math.inf
