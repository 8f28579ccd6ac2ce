"""The lawnmower's heuristic tour (thesis 6.10 without the MILP): the waypoints shared between the
UAVs and flown, and the candidate that flies soonest and sees enough.

Candidates come from the split of the lanes' list (tour.py) along the columns and across them in
rows, with 2-opt, and from a bounded local search on those (tour_search.py); each is flown fly-over
and fly-by by the one timing model every lawnmower plan is judged on (timing.py), the MILP's visiting
orders included, and must prove its coverage with the seen fraction.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

from shapely.geometry import LineString
from shapely.geometry import Point as ShapelyPoint
from shapely.ops import unary_union

from planning.plan import Sample, UavPath
from planning.problem import Problem, Uav
from planning.search import lawnmower, patch, tour, tour_search
from planning.search.coverage import footprint
from planning.search.crossing import meets_obstacle
from planning.search.routing import (
    SAMPLE_DT,
    Point,
    ends,
    flight_time,
    known_region,
    path_with_visits,
    route,
    route_through,
    transit,
    turn_region,
)
from planning.search.spec import SearchSpec
from planning.search.takeoff import departure, search_launches
from planning.search.timing import Limits, Track, flyover_polyline, rounded_polyline, timed


def free_lanes(problem: Problem, lanes: list[list[Point]],
               limits: Limits) -> tuple[list[list[Point]], list[Point]]:
    """The lanes without the waypoints a UAV cannot fly over (inside a known obstacle grown by the
    routing margin), and those left out; a lane an obstacle cuts in two becomes two lanes."""
    blocked = patch.blocked_region(problem, limits)
    if blocked is None:
        return lanes, []
    kept: list[list[Point]] = []
    dropped: list[Point] = []
    for lane in lanes:
        run: list[Point] = []
        for p in lane:
            if blocked.contains(ShapelyPoint(p)):
                dropped.append(p)
                if run:
                    kept.append(run)
                run = []
            else:
                run.append(p)
        if run:
            kept.append(run)
    return kept, dropped


def patch_lanes(problem: Problem, spec: SearchSpec, lanes: list[list[Point]],
                 limits: Limits) -> list[list[Point]]:
    """Runs of extra waypoints over what the lanes cut by obstacles leave unseen, chained
    nearest-first from the last lane's end (the lanes as flown in order, legs between them routed)."""
    flown: list[Point] = []
    for lane in lanes:
        start = flown[-1] if flown else lane[0]
        flown.extend(route(start, lane[0], problem, limits)[1:] if flown else [lane[0]])
        flown.extend(lane[1:])
    miss = patch.unseen([flown], problem, spec, limits)
    runs = patch.patch_stops(miss, problem, spec, limits)
    if not runs:
        return []
    return patch.chain(runs, flown[-1])


def _fly_shares(problem: Problem, shares: list[list[Point]], index: dict[Point, int],
                limits: Limits, corners: Callable[..., Track],
                flown: dict[tuple, list[Sample]] | None = None) -> list[UavPath]:
    """Each UAV's share flown (`flown`: samples already flown, by UAV, corners and share; candidate
    orders often differ in one UAV's share only, and flying is most of the tour's time)."""
    paths = []
    claimed: set[Point] = set()  # a lane shared by two UAVs: its joint waypoint counts for the first
    launches, _ = search_launches(problem)
    for u, (start, base), share in zip(problem.uavs, ends(problem), shares, strict=True):
        key = (u.name, corners, tuple(share))
        samples = None if flown is None else flown.get(key)
        if samples is None:
            samples = _fly_share(problem, u, start, base, share, launches, limits, corners)
            if flown is not None:
                flown[key] = samples
        mine = list(dict.fromkeys(p for p in share if p not in claimed))  # a joint waypoint once
        claimed.update(mine)
        # Samples are SAMPLE_DT apart, so a passed waypoint is up to half a step from the nearest.
        reach = problem.planner.waypoint_tolerance + limits.v_max * SAMPLE_DT / 2
        paths.append(path_with_visits(u.name, samples, mine, [index[p] for p in mine], reach))
    return paths


def _fly_share(problem: Problem, u: Uav, start: Point, base: Point, share: list[Point],
               launches: dict, limits: Limits, corners: Callable[..., Track]) -> list[Sample]:
    straight = 0.0
    if not share:
        trk = transit(start, base, problem, limits)
    else:
        climb, origin, straight = departure(launches.get(u.name), start, limits)
        # One polyline from start to base, so every corner (also where a transit meets the
        # lanes) gets its turn arc instead of a jump in heading; after the climb-out, if any,
        # whose end turns onto it.
        trk = corners(route_through([origin, *share, base], problem, limits), limits)
        if climb is not None:
            trk = climb + trk
    return timed(trk, limits, SAMPLE_DT, mass=problem.vehicle.mass, avoid=turn_region(problem),
                 straight_until_m=straight)


def seen_fraction(paths: Sequence[UavPath], spec: SearchSpec) -> float:
    seen = unary_union([footprint([(s.x, s.y) for s in p.samples], spec.camera_range, quad_segs=8)
                        for p in paths if p.samples])
    return float(seen.intersection(spec.area).area / spec.area.area)


def _clear_of_obstacles(paths: Sequence[UavPath], problem: Problem) -> bool:
    shapes = [o.shape for o in problem.obstacles]
    return not any(meets_obstacle([(s.x, s.y) for s in p.samples], shapes) for p in paths)


# Waypoints per UAV up to which fewer UAVs are tried too. The split's straight-line lengths do not
# tell: over the case-3 area (8 waypoints, three bases) two UAVs' longest route is 1.39x the three's
# and still flies sooner, 68 s against 73 s. At 10 per UAV (robustness seed 0, the 1.5 N vehicle)
# the extra candidates tripled the tour's time, to 1.25 s, and none of them won.
CREW_WAYPOINTS = 4


# Waypoints up to which each UAV alone is a candidate too when smaller crews are not: the sharing
# note needs the best single UAV's time to say what several saved (polygon field, 17 waypoints and
# three UAVs: 8 more flights of 0.01 s each).
SOLO_WAYPOINTS = 60


def _crews(n: int) -> list[tuple[int, ...]]:
    """The sets of UAVs (indices) the tour shares the work between: all of them, then every set of
    one fewer (and, for up to three UAVs, every smaller set too)."""
    sizes = range(n, 0, -1) if n <= 3 else (n, n - 1)
    return [c for k in sizes for c in itertools.combinations(range(n), k)]


def heuristic_tour(problem: Problem, spec: SearchSpec, lanes: list[list[Point]],
                    limits: Limits,
                    polish: bool = True) -> tuple[list[UavPath], list[list[Point]], dict[str, Any]]:
    """The fastest of a few tours that sees at least `spec.coverage_goal` of the area (else the
    one that sees most), and how it was chosen.

    Candidates: shares cut only between lanes, or anywhere (a UAV starting mid-lane first flies
    to the previous UAV's last waypoint so the lane stays whole); with a free order also both
    shortened by 2-opt (not for a skip order: 2-opt would join the columns it keeps apart); each
    flown fly-over (through every waypoint, then turning) and fly-by
    (corners cut by the turn arc). Waypoints 2*r_cam*gamma apart only guarantee coverage when
    flown lane by lane (for gamma > 0.71 a grid cell's centre is beyond r_cam of all four
    corners), so every candidate must prove itself with the seen fraction."""
    uav_ends = ends(problem)
    wps = [p for lane in lanes for p in lane]
    index = {p: i for i, p in enumerate(wps)}
    # The split balances straight-line lengths, not flight times: on a small area a third UAV's
    # share can cost more in transit and a staggered take-off than it saves (thesis case-3 area,
    # three bases: 73 s against two UAVs' 66 s). So fewer UAVs are candidates too, the rest idle.
    # Flying a candidate is most of the tour's time (0.6 s each on 500 waypoints), and a smaller
    # crew only pays where transit and take-off weigh as much as the lanes: a few waypoints per UAV.
    everyone = tuple(range(len(uav_ends)))
    crews = _crews(len(uav_ends)) if len(wps) <= CREW_WAYPOINTS * len(uav_ends) else [everyone]
    if len(uav_ends) > 1 and len(wps) <= SOLO_WAYPOINTS and len(crews) == 1:
        crews += [(k,) for k in everyone]  # each alone too, so the notes can say what sharing saved
    free = spec.order == "free" and polish  # 2-opt would join columns a skip order keeps apart
    orders = _split_orders(lanes, uav_ends, crews, free)
    if free:
        orders += _searched_orders(orders, lanes, uav_ends, crews,
                                   lawnmower.spacing(spec.camera_range, spec.gamma))
    paths, order, chosen = fly_best(problem, spec, orders, index, limits)
    return paths, order, {**chosen, "candidates": 2 * len(orders)}


def _split_orders(lanes: list[list[Point]], uav_ends: Sequence[tuple[Point, Point]],
                  crews: Sequence[tuple[int, ...]], polish: bool) -> list[list[list[Point]]]:
    """Per crew, the lanes' list cut into one run per UAV between lanes, or anywhere (a UAV starting
    mid-lane first flies to the previous UAV's last waypoint so the lane stays whole), and with
    `polish` each of those shortened by 2-opt."""
    wps = [p for lane in lanes for p in lane]
    lane_starts = set(itertools.accumulate([0] + [len(run) for run in lanes]))
    orders = []
    # Cuts between lanes and anywhere often give a UAV the same share (always for one UAV), and
    # 2-opt is most of the split's time on a large field (0.7 s on 2000 waypoints).
    polished = functools.cache(lambda s, sh, b: tuple(tour.two_opt(s, list(sh), b)) if len(sh) > 2 else sh)
    for crew in crews:
        for cuts in (sorted(lane_starts), None):
            ranges = tour.split(wps, [uav_ends[p] for p in crew], cuts, lanes_from=lane_starts)
            shares: list[list[Point]] = [[] for _ in uav_ends]
            for p, (a, b) in zip(crew, ranges, strict=True):
                share = list(wps[a:b])
                if share and a not in lane_starts:
                    share.insert(0, wps[a - 1])  # finish the lane the previous UAV left
                shares[p] = share
            orders.append(shares)
            if polish:
                orders.append([list(polished(s, tuple(sh), b))
                               for (s, b), sh in zip(uav_ends, shares, strict=True)])
    return orders


# Starting orders the local search improves, and searched orders flown beside the split's: each
# search costs up to tour_search.MOVE_BUDGET moves and each flight 0.6 s on 500 waypoints.
SEARCH_STARTS = 3
SEARCHED_FLIGHTS = 3


def _makespan(order: Sequence[Sequence[Point]],
              uav_ends: Sequence[tuple[Point, Point]]) -> tuple[float, float]:
    lengths = [tour_search.route_length(a, sh, b) for (a, b), sh in zip(uav_ends, order, strict=True)]
    return max(lengths), sum(lengths)


def _searched_orders(orders: list[list[list[Point]]], lanes: list[list[Point]],
                     uav_ends: Sequence[tuple[Point, Point]], crews: Sequence[tuple[int, ...]],
                     step: float) -> list[list[list[Point]]]:
    """Orders the split does not reach: the waypoints swept in rows instead of columns
    (lawnmower.rows), and the straight-line-best few of all after moving stops between and within
    UAVs (tour_search). The best few of these by straight-line makespan, none already in `orders`.
    Weighing corners by what the flyer loses in them ranked no better: over the robustness bench's
    80 fields it saved 0.1 % of flight time and cost up to 12 s of planning."""
    rows = _split_orders(lawnmower.rows(lanes, step), uav_ends, crews, True)
    starts = _distinct(sorted(orders + rows, key=lambda o: _makespan(o, uav_ends)))[:SEARCH_STARTS]
    searched = [tour_search.improve(o, uav_ends) for o in starts]
    fresh = [o for o in _distinct(rows + searched) if o not in orders]
    return sorted(fresh, key=lambda o: _makespan(o, uav_ends))[:SEARCHED_FLIGHTS]


def _distinct(orders: Sequence[list[list[Point]]]) -> list[list[list[Point]]]:
    out: list[list[list[Point]]] = []
    for o in orders:
        if o not in out:
            out.append(o)
    return out


def fly_best(problem: Problem, spec: SearchSpec, orders: Sequence[list[list[Point]]], index: dict[Point, int],
             limits: Limits) -> tuple[list[UavPath], list[list[Point]], dict[str, Any]]:
    """Each order (the stops each UAV visits) flown fly-over and fly-by by the one timing model all
    lawnmower plans share; the fastest that is clear of known obstacles and sees at least
    `spec.coverage_goal` of the area (else the one that sees most), and how it was chosen."""
    styles = {"fly-over": functools.partial(flyover_polyline, avoid=known_region(problem)),
              "fly-by": rounded_polyline}
    flown, labels, used = [], [], []
    shares: dict[tuple, list[Sample]] = {}
    for order in orders:
        for name, corners in styles.items():
            flown.append(_fly_shares(problem, order, index, limits, corners, shares))
            labels.append(name)
            used.append(order)
    # Fly-by arcs can cut into an obstacle next to a routed corner: such candidates go last.
    safe = [k for k in range(len(flown)) if _clear_of_obstacles(flown[k], problem)] or list(range(len(flown)))
    seen = {k: seen_fraction(flown[k], spec) for k in safe}
    good = [k for k in safe if seen[k] >= spec.coverage_goal] or [max(safe, key=lambda k: seen[k])]
    best = min(good, key=lambda k: flight_time(flown[k]))
    by_crew: dict[str, float] = {}  # fastest candidate per number of UAVs with a share (JSON keys)
    for k in good:
        crew = str(sum(1 for sh in used[k] if sh))
        by_crew[crew] = min(by_crew.get(crew, math.inf), flight_time(flown[k]))
    # A UAV given no share sits on its base: one sample, no line.
    track = unary_union([LineString([(s.x, s.y) for s in u.samples]) if len(u.samples) > 1
                         else ShapelyPoint(u.samples[0].x, u.samples[0].y) for u in flown[best]])
    miss = max(track.distance(ShapelyPoint(p)) for p in index)
    return flown[best], used[best], {"corners": labels[best], "waypoint_miss_max_m": miss,
                                     "waypoints_visited": sum(len(u.visits) for u in flown[best]),
                                     "flight_by_crew_s": by_crew, "seen_fraction": seen[best]}
