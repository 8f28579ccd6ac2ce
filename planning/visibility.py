"""Shortest obstacle-free routes and the receding-horizon cost-to-go, from a visibility graph.

The obstacles (optionally grown by a margin, with mitred corners) are merged, and the graph's
nodes are the corners of the merged shapes that point into free space: a shortest path among
polygons bends only there. Two nodes see each other when the straight segment between them does
not enter the interior of any obstacle -- running along an edge or through a corner is allowed,
and decided by shapely's exact predicates, not by sampling. Dijkstra on that graph gives exact
Euclidean shortest paths among the (grown) polygons.

`cost_to_go` is the terminal cost of Bellingham/Kuwata receding-horizon planning: the length of
the shortest route to the goal from every node, and from any point the minimum over the nodes it
sees of |point - node| + cost(node).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.strtree import STRtree

from planning.geometry import Point, as_polygon, enlarge
from planning.trajectory import WarmStart, warm_start_trajectory  # noqa: F401  (the planners' entry point)

Bounds4 = tuple[float, float, float, float]  # x_min, y_min, x_max, y_max


class NoPathError(ValueError):
    """No obstacle-free route exists between the two points (or one of them is not free)."""


class _ConvexSet:
    """Convex obstacles as padded arrays, for a vectorised separating-axis test.

    A segment misses the open interior of a convex polygon iff some axis -- an edge normal of the
    polygon or the segment's own normal -- has the two projections at most touching. Projections
    are taken relative to a point of the axis' own edge or segment, with plain elementwise
    arithmetic, so a node that is a polygon corner projects to exactly 0: running along an edge or
    leaving from a corner is not mistaken for entering. (A segment grazing a corner it does not end
    at may still round either way.)
    """

    def __init__(self, polys: Sequence[Polygon]):
        k = max(len(p.exterior.coords) - 1 for p in polys)
        self.v = np.empty((len(polys), k, 2))
        self.axis_ok = np.zeros((len(polys), k), dtype=bool)
        for i, p in enumerate(polys):
            c = np.asarray(shapely.geometry.polygon.orient(p, 1.0).exterior.coords)[:-1]
            self.v[i, : len(c)] = c
            # padding repeats the first corner, so the closing edge stays real and the padded
            # edges have zero length (no axis); the projections are unchanged
            self.v[i, len(c) :] = c[0]
            self.axis_ok[i, : len(c)] = True
        e = np.roll(self.v, -1, axis=1) - self.v
        self.n = np.stack([e[..., 1], -e[..., 0]], axis=-1)  # outward normals (ccw ring)
        # projections on edge i's normal measured from corner i: both ends of edge i give exactly
        # 0 (e*n = ex*ey - ey*ex), so touching an edge or a corner is exact
        rel = self.v[:, None, :, :] - self.v[:, :, None, :]  # (P, axis, vertex, 2)
        proj = _dot(rel, self.n[:, :, None, :])
        self.pmin = proj.min(axis=2)
        self.pmax = proj.max(axis=2)
        self.tree = STRtree(list(polys))

    def enters(self, a: np.ndarray, b: np.ndarray, geoms: np.ndarray) -> np.ndarray:
        seg, obs = self.tree.query(geoms)  # bounding boxes only; the test below is exact enough
        out = np.zeros(len(a), dtype=bool)
        for lo in range(0, len(seg), 50_000):  # bounded memory
            s, o = seg[lo : lo + 50_000], obs[lo : lo + 50_000]
            n, v = self.n[o], self.v[o]
            sa, sb = _dot(a[s, None, :] - v, n), _dot(b[s, None, :] - v, n)
            apart = (np.maximum(sa, sb) <= self.pmin[o]) | (np.minimum(sa, sb) >= self.pmax[o])
            sep = (apart & self.axis_ok[o]).any(axis=1)
            # the segment's own normal, relative to its start: both ends project to exactly 0
            # (b - a is d itself, and dx*dy - dy*dx == 0), so a corner at either end is 0 too
            d = b[s] - a[s]
            q = self.v[o] - a[s, None, :]
            pv = q[..., 0] * d[:, None, 1] - q[..., 1] * d[:, None, 0]
            moving = (d != 0).any(axis=1)
            sep |= moving & ((pv.min(axis=1) >= 0.0) | (pv.max(axis=1) <= 0.0))
            np.logical_or.at(out, s[~sep], True)
        return out


def _dot(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    return p[..., 0] * n[..., 0] + p[..., 1] * n[..., 1]


def _is_convex(poly: Polygon) -> bool:
    return not poly.interiors and len(_convex_corners(poly)) == len(poly.exterior.coords) - 1


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    nodes: np.ndarray  # (N, 2) free-space corners of the grown obstacles
    obstacles: tuple[Polygon, ...]  # merged grown obstacles (clipped to the bounds)
    grown: tuple[Polygon, ...]  # each input polygon grown by the margin, in input order
    area: Polygon | None  # the bounds, if any
    margin: float
    convex: _ConvexSet | None  # the convex ones among `obstacles`, tested with numpy
    other: tuple[Polygon, ...]  # the rest, tested with shapely predicates
    other_tree: STRtree | None

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For segments a[i]-b[i]: True where the segment enters an obstacle's interior."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        a, b = (np.ascontiguousarray(x) for x in np.broadcast_arrays(a, b))
        out = np.zeros(len(a), dtype=bool)
        if len(a) == 0 or not self.obstacles:
            return out
        same = np.all(a == b, axis=1)
        geoms = np.empty(len(a), dtype=object)
        if (~same).any():
            geoms[~same] = shapely.linestrings(np.stack([a[~same], b[~same]], axis=1))
        if same.any():
            geoms[same] = shapely.points(a[same])
        if self.convex is not None:
            out |= self.convex.enters(a, b, geoms)
        if self.other_tree is not None:
            seg, obs = self.other_tree.query(geoms, predicate="intersects")
            if len(seg):
                polys = np.asarray(self.other, dtype=object)
                enters = ~shapely.touches(geoms[seg], polys[obs])
                out[seg[enters]] = True
        return out

    def visible_from(self, p: Sequence[float]) -> np.ndarray:
        """Mask over `nodes`: which nodes the point p sees."""
        p = np.asarray(p, dtype=float)
        return ~self.blocked(np.broadcast_to(p, self.nodes.shape), self.nodes)

    def check_free(self, p: Sequence[float], what: str) -> None:
        """Raise NoPathError if p is inside a grown obstacle or outside the bounds."""
        q = shapely.points(np.asarray(p, dtype=float))
        if self.area is not None and not self.area.covers(q):
            raise NoPathError(f"{what} {tuple(map(float, p))} lies outside the bounds")
        for i, g in enumerate(self.grown):
            if g.contains_properly(q):
                extra = f" grown by the {self.margin:g} m margin" if self.margin > 0 else ""
                raise NoPathError(f"{what} {tuple(map(float, p))} lies inside obstacle {i}{extra}")


def build_graph(
    polygons: Sequence[Sequence[Point]], *, margin: float = 0.0, bounds: Bounds4 | None = None
) -> VisibilityGraph:
    """The visibility graph among `polygons` grown by `margin`, inside `bounds` if given."""
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    grown = tuple(as_polygon(enlarge(p, margin) if margin > 0 else p, name=f"obstacle {i}")
                  for i, p in enumerate(polygons))
    area = None
    if bounds is not None:
        x0, y0, x1, y1 = map(float, bounds)
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"bounds must be (x_min, y_min, x_max, y_max) with min < max, got {bounds}")
        area = box(x0, y0, x1, y1)
    merged = shapely.union_all(grown) if grown else shapely.Polygon()
    if area is not None:
        merged = merged.intersection(area)
    parts = tuple(g for g in shapely.get_parts(merged) if g.geom_type == "Polygon" and g.area > 0)
    nodes = [c for g in parts for c in _convex_corners(g)]
    arr = np.array(nodes, dtype=float).reshape(-1, 2)
    if area is not None and len(arr):
        inside = shapely.contains_xy(area, arr[:, 0], arr[:, 1])  # corners on the bounds are useless
        arr = arr[inside]
    convex = [g for g in parts if _is_convex(g)]
    other = tuple(g for g in parts if not _is_convex(g))
    return VisibilityGraph(
        nodes=arr, obstacles=parts, grown=grown, area=area, margin=margin,
        convex=_ConvexSet(convex) if convex else None,
        other=other, other_tree=STRtree(list(other)) if other else None,
    )


def _convex_corners(poly: Polygon) -> list[Point]:
    """Corners where the obstacle is convex, i.e. reflex corners of free space (on every ring)."""
    poly = shapely.geometry.polygon.orient(poly, 1.0)  # exterior ccw, holes cw: obstacle on the left
    out = []
    for ring in (poly.exterior, *poly.interiors):
        c = np.asarray(ring.coords)[:-1]
        e_in = c - np.roll(c, 1, axis=0)
        e_out = np.roll(c, -1, axis=0) - c
        cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
        out += [(float(x), float(y)) for (x, y), z in zip(c, cross, strict=True) if z > 0]
    return out


def _adjacency(points: np.ndarray, graph: VisibilityGraph) -> np.ndarray:
    """Dense matrix of segment lengths between mutually visible points, inf elsewhere."""
    n = len(points)
    w = np.full((n, n), np.inf)
    if n < 2:
        return w
    i, j = np.triu_indices(n, k=1)
    ok = ~graph.blocked(points[i], points[j])
    d = np.hypot(*(points[i[ok]] - points[j[ok]]).T)
    w[i[ok], j[ok]] = d
    w[j[ok], i[ok]] = d
    return w


def _dijkstra(w: np.ndarray, source: int) -> tuple[np.ndarray, np.ndarray]:
    n = len(w)
    dist = np.full(n, np.inf)
    prev = np.full(n, -1, dtype=int)
    dist[source] = 0.0
    done = np.zeros(n, dtype=bool)
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        nd = d + w[u]
        better = nd < dist
        for v in np.nonzero(better)[0]:
            dist[v] = nd[v]
            prev[v] = u
            heapq.heappush(heap, (float(nd[v]), int(v)))
    return dist, prev


def shortest_path(
    start: Sequence[float],
    goal: Sequence[float],
    polygons: Sequence[Sequence[Point]],
    *,
    margin: float = 0.0,
    bounds: Bounds4 | None = None,
) -> list[Point]:
    """Shortest route from start to goal around `polygons` grown by `margin` (inside `bounds`),
    as its corner points, start and goal included. Raises NoPathError if there is none."""
    graph = build_graph(polygons, margin=margin, bounds=bounds)
    s = (float(start[0]), float(start[1]))
    g = (float(goal[0]), float(goal[1]))
    graph.check_free(s, "start")
    graph.check_free(g, "goal")
    if not graph.blocked(np.array([s]), np.array([g]))[0]:
        return [s, g]
    pts = np.vstack([np.array([s, g]), graph.nodes])
    dist, prev = _dijkstra(_adjacency(pts, graph), 0)
    if not np.isfinite(dist[1]):
        raise NoPathError(f"no obstacle-free route from {s} to {g}: the obstacles close it off")
    route = [1]
    while route[-1] != 0:
        route.append(int(prev[route[-1]]))
    return [(float(pts[k][0]), float(pts[k][1])) for k in reversed(route)]


@dataclass(frozen=True, eq=False)
class CostToGo:
    """Shortest-route distance to `goal`; `nodes[-1]` is the goal itself."""

    graph: VisibilityGraph
    goal: Point
    nodes: np.ndarray  # (N + 1, 2)
    cost: np.ndarray  # (N + 1,) route length to the goal from each node, inf if cut off
    next_node: np.ndarray  # (N + 1,) next node on the route, -1 at the goal and where cut off

    def __call__(self, p: Sequence[float]) -> float:
        return self.cost_at(p)

    def cost_at(self, p: Sequence[float]) -> float:
        """min over visible nodes of |p - node| + cost(node); inf if p sees no node that reaches."""
        return float(self._via(p)[1])

    def aim_node(self, p: Sequence[float]) -> int:
        """The node the route from p goes through first (the goal's index if p sees it); -1 if none."""
        k, c = self._via(p)
        return k if np.isfinite(c) else -1

    def route_from(self, p: Sequence[float]) -> list[Point]:
        """The shortest route from p to the goal as corner points (p included)."""
        k = self.aim_node(p)
        if k < 0:
            raise NoPathError(f"no obstacle-free route from {tuple(map(float, p))} to the goal")
        out = [(float(p[0]), float(p[1]))]
        while k >= 0:
            out.append((float(self.nodes[k][0]), float(self.nodes[k][1])))
            k = int(self.next_node[k])
        return out

    def _via(self, p: Sequence[float]) -> tuple[int, float]:
        p = np.asarray(p, dtype=float)
        seen = ~self.graph.blocked(np.broadcast_to(p, self.nodes.shape), self.nodes)
        total = np.where(seen, np.hypot(*(self.nodes - p).T) + self.cost, np.inf)
        k = int(np.argmin(total))
        return k, float(total[k])


def cost_to_go(
    goal: Sequence[float],
    polygons: Sequence[Sequence[Point]],
    *,
    margin: float = 0.0,
    bounds: Bounds4 | None = None,
) -> CostToGo:
    """Distances to `goal` over the visibility graph among `polygons` grown by `margin`."""
    graph = build_graph(polygons, margin=margin, bounds=bounds)
    g = (float(goal[0]), float(goal[1]))
    graph.check_free(g, "goal")
    pts = np.vstack([graph.nodes, np.array([g])])
    gi = len(pts) - 1
    dist, prev = _dijkstra(_adjacency(pts, graph), gi)
    nxt = np.where(np.isfinite(dist), prev, -1)
    nxt[gi] = -1
    return CostToGo(graph=graph, goal=g, nodes=pts, cost=dist, next_node=nxt)

