"""Shortest obstacle-free routes and the receding-horizon cost-to-go, from a visibility graph.

The obstacles (optionally grown by a margin, with mitred corners) are merged, and the graph's
nodes are the corners of the merged shapes that point into free space: a shortest path among
polygons bends only there, and only along lines tangent to the obstacle at that corner, so other
edges are never tested (the reduced visibility graph). Two points see each other when the
straight segment between them does not enter the interior of any obstacle -- running along an
edge or through a corner is allowed. That is decided without sampling: a vectorised
separating-axis test for convex obstacles, shapely's predicates for the others and for seams
where obstacles abut. Dijkstra on that graph gives exact Euclidean shortest paths among the
(grown) polygons.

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
        mid = np.array([(p.bounds[0] + p.bounds[2], p.bounds[1] + p.bounds[3]) for p in polys]) / 2
        self.centre = mid
        radius = np.hypot(*(self.v - mid[:, None, :]).transpose(2, 0, 1)).max(axis=1) * (1 + 1e-9) + 1e-9
        self.radius2 = radius * radius

    def enters(self, a: np.ndarray, b: np.ndarray, geoms: np.ndarray) -> np.ndarray:
        seg, obs = self.tree.query(geoms)  # bounding boxes only; the test below is exact enough
        # cheap first cut: a segment that stays out of a polygon's enclosing disc (with room for
        # rounding) cannot enter it; most box candidates of long segments go here
        ax, ay = a[:, 0][seg], a[:, 1][seg]
        dx, dy = b[:, 0][seg] - ax, b[:, 1][seg] - ay
        cx, cy = self.centre[:, 0][obs] - ax, self.centre[:, 1][obs] - ay
        dd = dx * dx + dy * dy
        t = np.clip((cx * dx + cy * dy) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        ex, ey = t * dx - cx, t * dy - cy
        near = ex * ex + ey * ey < self.radius2[obs]
        seg, obs = seg[near], obs[near]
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
    before: np.ndarray  # (N, 2) the corner before each node on its ring ...
    after: np.ndarray  # (N, 2) ... and the one after
    obstacles: tuple[Polygon, ...]  # merged grown obstacles (clipped to the bounds)
    grown: tuple[Polygon, ...]  # each input polygon grown by the margin, in input order
    area: Polygon | None  # the bounds, if any
    margin: float
    convex: _ConvexSet | None  # the convex ones among `grown`, tested with numpy
    other: tuple[Polygon, ...]  # the rest, tested with shapely predicates
    other_tree: STRtree | None
    seams: tuple = ()  # edges where two obstacles abut: inside the merged obstacle
    seam_tree: STRtree | None = None

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For segments a[i]-b[i]: True where the segment enters an obstacle's interior."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.atleast_2d(np.asarray(b, dtype=float))
        a, b = (np.ascontiguousarray(x) for x in np.broadcast_arrays(a, b))
        out = np.zeros(len(a), dtype=bool)
        if len(a) == 0 or not self.grown:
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
        if self.seam_tree is not None:
            seg, sm = self.seam_tree.query(geoms, predicate="intersects")
            if len(seg):
                along = shapely.length(shapely.intersection(geoms[seg], np.asarray(self.seams)[sm])) > 0
                out[seg[along]] = True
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
    corners = [_corner_arrays(g) for g in parts]
    arr, before, after = (np.vstack([c[k] for c in corners]).reshape(-1, 2) if corners else np.zeros((0, 2))
                          for k in range(3))
    if area is not None and len(arr):
        inside = shapely.contains_xy(area, arr[:, 0], arr[:, 1])  # corners on the bounds are useless
        arr, before, after = arr[inside], before[inside], after[inside]
    # Blocking is tested against each grown polygon, not the merged shapes: convex ones (the
    # usual case) go to the numpy test. A segment can enter the merged interior without entering
    # any single polygon only along a seam, where two polygons abut edge to edge; seams are
    # tested separately.
    convex = [g for g in grown if _is_convex(g)]
    other = tuple(g for g in grown if not _is_convex(g))
    seams = _seams(grown)
    return VisibilityGraph(
        nodes=arr, before=before, after=after, obstacles=parts, grown=grown, area=area, margin=margin,
        convex=_ConvexSet(convex) if convex else None,
        other=other, other_tree=STRtree(list(other)) if other else None,
        seams=seams, seam_tree=STRtree(list(seams)) if seams else None,
    )


def _seams(polys: Sequence[Polygon]) -> tuple:
    """Boundary stretches shared by two polygons whose interiors do not overlap."""
    if len(polys) < 2:
        return ()
    tree = STRtree(list(polys))
    a, b = tree.query(list(polys), predicate="touches")
    keep = a < b
    out = []
    for i, j in zip(a[keep], b[keep], strict=True):
        shared = shapely.intersection(polys[i].boundary, polys[j].boundary)
        out += [g for g in shapely.get_parts(shapely.line_merge(shapely.union_all(
            [g for g in shapely.get_parts(shared) if g.geom_type == "LineString" and g.length > 0]
        ))) if g.geom_type == "LineString" and g.length > 0] if not shared.is_empty else []
    return tuple(out)


def _convex_corners(poly: Polygon) -> list[Point]:
    """Corners where the obstacle is convex, i.e. reflex corners of free space (on every ring)."""
    return [(float(x), float(y)) for x, y in _corner_arrays(poly)[0]]


def _corner_arrays(poly: Polygon) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convex corners with the corner before and after each on its ring."""
    poly = shapely.geometry.polygon.orient(poly, 1.0)  # exterior ccw, holes cw: obstacle on the left
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for ring in (poly.exterior, *poly.interiors):
        c = np.asarray(ring.coords)[:-1]
        before, after = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
        e_in, e_out = c - before, after - c
        convex = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0] > 0
        out.append((c[convex], before[convex], after[convex]))
    return tuple(np.vstack([o[k] for o in out]).reshape(-1, 2) for k in range(3))  # type: ignore[return-value]


def _tangent(a: np.ndarray, b: np.ndarray, before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Whether the line a-b only touches the obstacle at corner b (both ring neighbours of b on
    one side): a shortest route turns at a corner only along such lines, so the others need no
    visibility test (the reduced visibility graph)."""
    d = b - a
    s1 = d[:, 0] * (before[:, 1] - b[:, 1]) - d[:, 1] * (before[:, 0] - b[:, 0])
    s2 = d[:, 0] * (after[:, 1] - b[:, 1]) - d[:, 1] * (after[:, 0] - b[:, 0])
    return ~(((s1 > 0) & (s2 < 0)) | ((s1 < 0) & (s2 > 0)))


def _adjacency(points: np.ndarray, graph: VisibilityGraph, node_of: np.ndarray) -> np.ndarray:
    """Dense matrix of segment lengths between mutually visible points, inf elsewhere.
    node_of[p] is point p's index in graph.nodes (-1 for start/goal); edges into a node are kept
    only if tangent there."""
    n = len(points)
    w = np.full((n, n), np.inf)
    if n < 2:
        return w
    i, j = np.triu_indices(n, k=1)
    keep = np.ones(len(i), dtype=bool)
    for end, other in ((i, j), (j, i)):
        at = node_of[end] >= 0
        k = node_of[end[at]]
        keep[at] &= _tangent(points[other[at]], points[end[at]], graph.before[k], graph.after[k])
    i, j = i[keep], j[keep]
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
    node_of = np.concatenate([[-1, -1], np.arange(len(graph.nodes))])
    dist, prev = _dijkstra(_adjacency(pts, graph, node_of), 0)
    if not np.isfinite(dist[1]):
        raise NoPathError(f"no obstacle-free route from {s} to {g}: the obstacles close it off")
    route = [1]
    while route[-1] != 0:
        route.append(int(prev[route[-1]]))
    return [(float(pts[k][0]), float(pts[k][1])) for k in reversed(route)]


@dataclass(frozen=True, eq=False)
class CostToGo:
    """Shortest-route distance to `goal`; `nodes[-1]` is the goal itself.

    cost[k] is the shortest route to the goal that goes on from node k along a line tangent to
    its obstacle -- i.e. the rest of any route that turns at k, which is every shortest route
    through k. Routes *starting* at k may leave it in other directions, so cost[k] can be larger
    than cost_at(nodes[k]); the terminal cost min_k |p - node_k| + cost[k] over the nodes p sees
    is exact either way, because the first corner of a shortest route from p is turned at.
    """

    graph: VisibilityGraph
    goal: Point
    nodes: np.ndarray  # (N + 1, 2)
    cost: np.ndarray  # (N + 1,) as above; inf if cut off from the goal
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
    node_of = np.concatenate([np.arange(len(graph.nodes)), [-1]])
    dist, prev = _dijkstra(_adjacency(pts, graph, node_of), gi)
    nxt = np.where(np.isfinite(dist), prev, -1)
    nxt[gi] = -1
    return CostToGo(graph=graph, goal=g, nodes=pts, cost=dist, next_node=nxt)

