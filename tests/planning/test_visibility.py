import heapq
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from planning.geometry import enlarge
from planning.visibility import NoPathError, build_graph, cost_to_go, shortest_path


def square(cx, cy, h):
    return [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)]


def length(path):
    return sum(math.dist(a, b) for a, b in zip(path, path[1:], strict=False))


def enters(path, polys):
    """Reference: does any segment of the path reach into a polygon's interior (shapely only)?"""
    for a, b in zip(path, path[1:], strict=False):
        seg = LineString([a, b])
        for p in polys:
            if seg.intersection(p.buffer(-1e-6)).length > 0:
                return True
    return False


def reference_length(start, goal, polys):
    """All corners, shapely predicates, plain Dijkstra: slow, obviously right."""
    shapes = [Polygon(p) for p in polys]
    pts = [tuple(start), tuple(goal)] + [c for p in polys for c in p]
    pts = [p for p in pts if not any(s.contains_properly(Point(p)) for s in shapes)]
    n = len(pts)

    def ok(a, b):
        seg = LineString([a, b]) if a != b else Point(a)
        return not any(seg.intersects(s) and not seg.touches(s) for s in shapes)

    dist = [math.inf] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v in range(n):
            if v != u and ok(pts[u], pts[v]):
                nd = d + math.dist(pts[u], pts[v])
                if nd < dist[v]:
                    dist[v] = nd
                    heapq.heappush(heap, (nd, v))
    return dist[1]


def test_direct_line_of_sight():
    assert shortest_path((0, 0), (100, 0), [square(50, 50, 20)]) == [(0.0, 0.0), (100.0, 0.0)]


def test_around_one_square_exact_length_and_corners():
    sq = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]
    path = shortest_path((-100.0, 50.0), (200.0, 50.0), [sq])
    assert length(path) == pytest.approx(2 * math.hypot(100, 50) + 100)
    assert path[1:3] in ([(0.0, 100.0), (100.0, 100.0)], [(0.0, 0.0), (100.0, 0.0)])
    # with a margin the route bends at the mitred corners, 10 m out
    path = shortest_path((-100.0, 50.0), (200.0, 50.0), [sq], margin=10.0)
    assert length(path) == pytest.approx(2 * math.hypot(90, 60) + 120)
    assert not enters(path, [Polygon(enlarge(sq, 10.0))])


def test_non_convex_notch_and_bounds():
    u_shape = [(0, 0), (100, 0), (100, 100), (70, 100), (70, 30), (30, 30), (30, 100), (0, 100)]
    # from inside the notch to below the U: out of the notch's mouth, then round a corner
    path = shortest_path((50.0, 50.0), (50.0, -50.0), [u_shape])
    assert not enters(path, [Polygon(u_shape)])
    assert length(path) == pytest.approx(reference_length((50, 50), (50, -50), [u_shape]))
    # a wall from y=-1000 to y=100: without bounds it is passed at its y=100 end...
    wall = [(40.0, -1000.0), (60.0, -1000.0), (60.0, 100.0), (40.0, 100.0)]
    free = shortest_path((0.0, 0.0), (100.0, 0.0), [wall])
    assert max(p[1] for p in free) == pytest.approx(100.0)
    # ... and with bounds that stop at y=80 it cannot be passed at all
    with pytest.raises(NoPathError, match="close it off"):
        shortest_path((0.0, 0.0), (100.0, 0.0), [wall], bounds=(-50.0, -50.0, 150.0, 80.0))
    with pytest.raises(NoPathError, match="outside the bounds"):
        shortest_path((0.0, 0.0), (100.0, 500.0), [wall], bounds=(-50.0, -50.0, 150.0, 80.0))


def test_abutting_obstacles_leave_no_seam():
    a = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]
    b = [(100.0, 0.0), (200.0, 0.0), (200.0, 100.0), (100.0, 100.0)]
    path = shortest_path((100.0, -50.0), (100.0, 150.0), [a, b])
    assert len(path) == 4  # round the merged rectangle, not along x = 100
    assert length(path) == pytest.approx(2 * math.hypot(100, 50) + 100)


def test_start_or_goal_not_free():
    sq = square(0, 0, 50)
    with pytest.raises(NoPathError, match="start .* inside obstacle 1$"):
        shortest_path((0.0, 0.0), (200.0, 0.0), [square(500, 500, 5), sq])
    # outside the true square but inside its margin: still refused, and said so
    with pytest.raises(NoPathError, match="goal .* inside obstacle 0 grown by the 10 m margin"):
        shortest_path((200.0, 0.0), (55.0, 0.0), [sq], margin=10.0)
    # on the boundary is free
    assert shortest_path((50.0, 0.0), (200.0, 0.0), [sq]) == [(50.0, 0.0), (200.0, 0.0)]


def test_enclosed_goal_has_no_path():
    # four overlapping walls enclose a courtyard; their union is a polygon with a hole
    walls = [
        [(-100, -100), (100, -100), (100, -80), (-100, -80)],
        [(-100, 80), (100, 80), (100, 100), (-100, 100)],
        [(-100, -100), (-80, -100), (-80, 100), (-100, 100)],
        [(80, -100), (100, -100), (100, 100), (80, 100)],
    ]
    assert len(build_graph(walls).obstacles[0].interiors) == 1
    with pytest.raises(NoPathError):
        shortest_path((0.0, 0.0), (300.0, 0.0), walls)
    # inside the enclosure, routes still work around an inner obstacle
    path = shortest_path((-50.0, 0.0), (50.0, 0.0), walls + [square(0, 0, 10)])
    assert length(path) == pytest.approx(2 * math.hypot(40, 10) + 20)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_fields_match_brute_force_and_stay_clear(seed):
    rng = np.random.default_rng(seed)
    polys = []
    for cx, cy in rng.uniform(0, 600, (12, 2)):
        k = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(15, 40)
        polys.append([(cx + r * np.cos(a), cy + r * np.sin(a)) for a in ang])
    polys = [p for p in polys if Polygon(p).is_valid and Polygon(p).area > 1]
    start, goal = (-20.0, -20.0), (620.0, 620.0)
    path = shortest_path(start, goal, polys)
    assert path[0] == start and path[-1] == goal
    assert not enters(path, [Polygon(p) for p in polys])
    assert length(path) == pytest.approx(reference_length(start, goal, polys), rel=1e-9)


def test_cost_to_go_matches_shortest_paths():
    obstacles = [square(0, 200, 40), square(150, 150, 40), square(-30, 250, 15)]
    goal = (0.0, 320.0)
    ctg = cost_to_go(goal, obstacles, margin=5.0)
    assert ctg.cost[-1] == 0.0 and tuple(ctg.nodes[-1]) == goal
    for start in [(0.0, 0.0), (300.0, 100.0), (-200.0, 150.0)]:
        route = shortest_path(start, goal, obstacles, margin=5.0)
        assert ctg(start) == pytest.approx(length(route))
        assert np.allclose(ctg.route_from(start), route)
    # from every node: cost_at is the node's own shortest route; the stored cost (routes that turn
    # there) is never shorter, and equal for the nodes on the routes above
    starts = [(0.0, 0.0), (300.0, 100.0), (-200.0, 150.0)]
    on_routes = {tuple(p) for s in starts for p in ctg.route_from(s)[1:-1]}
    for k in range(len(ctg.nodes) - 1):
        n = tuple(ctg.nodes[k])
        own = length(shortest_path(n, goal, obstacles, margin=5.0))
        assert ctg(n) == pytest.approx(own)
        assert ctg.cost[k] >= own - 1e-9
        if n in on_routes:
            assert ctg.cost[k] == pytest.approx(own)
    assert on_routes
    assert ctg.aim_node((0.0, 310.0)) == len(ctg.nodes) - 1  # sees the goal
    assert math.isinf(ctg((150.0, 150.0)))  # inside an obstacle: no visible node


def test_graph_nodes_are_only_convex_corners():
    u_shape = [(0, 0), (100, 0), (100, 100), (70, 100), (70, 30), (30, 30), (30, 100), (0, 100)]
    g = build_graph([u_shape])
    assert {tuple(n) for n in g.nodes} == {(0, 0), (100, 0), (100, 100), (70, 100), (30, 100), (0, 100)}


def test_vectorised_blocking_test_agrees_with_shapely_predicates():
    rng = np.random.default_rng(7)
    polys = []
    for cx, cy in rng.uniform(0, 1000, (25, 2)):
        k = int(rng.integers(3, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(10, 60)
        polys.append([(cx + r * np.cos(a), cy + r * np.sin(a)) for a in ang])
    polys = [p for p in polys if Polygon(p).is_valid and Polygon(p).area > 1]
    g = build_graph(polys)
    assert g.convex is not None
    corners = g.nodes  # (corners where overlapping polygons cross are rounded: not nodes, not tested)
    assert len(corners) > 50
    a = np.vstack([rng.uniform(-50, 1050, (1500, 2)), corners[rng.integers(0, len(corners), 1500)]])
    b = np.vstack([rng.uniform(-50, 1050, (1500, 2)), corners[rng.integers(0, len(corners), 1500)]])
    got = g.blocked(a, b)
    want = np.array([
        any(LineString([p, q]).intersects(s) and not LineString([p, q]).touches(s) for s in g.obstacles)
        for p, q in zip(a, b, strict=True)
    ])
    assert want.sum() > 300 and (~want).sum() > 300
    # half the segments end at obstacle corners: touching must never count as entering
    assert (got == want).all()
