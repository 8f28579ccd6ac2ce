"""Datum and track patterns (spiral, IAMSAR) shared among UAVs and flown with transits."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from planning.plan import UavPath
from planning.problem import Problem
from planning.search import iamsar, patch, spiral, tour
from planning.search.coverage import footprint
from planning.search.crossing import meets_obstacle
from planning.search.routing import SAMPLE_DT, Point, ends, known_region, route, route_through, turn_region
from planning.search.spec import SearchSpec
from planning.search.takeoff import departure, search_launches
from planning.search.timing import (
    TURN_MARGIN,
    Limits,
    Track,
    airborne,
    flyover_polyline,
    line,
    rounded_polyline,
    timed,
)
from planning.search.track_bypass import bypass_obstacles

# A replaced turn may drop pattern points up to this share of the camera range from its path:
# the camera still sees nearly all they saw, and the patch stops take care of the rest.
KEEP_WITHIN_CAMERA = 0.5


def flyable(trk: Track, problem: Problem, spec: SearchSpec, limits: Limits) -> Track:
    """The track with its turns too sharp for v_min replaced (flight.airborne), clear of obstacles."""
    return airborne(trk, limits, SAMPLE_DT, avoid=turn_region(problem),
                    keep_within=KEEP_WITHIN_CAMERA * spec.camera_range)


def pattern_track(problem: Problem, spec: SearchSpec, limits: Limits) -> tuple[Track, dict[str, Any]]:
    r, g = spec.camera_range, spec.gamma
    launch = search_launches(problem)[0].get(problem.uavs[0].name)
    # The first UAV flies straight in: from its base, or from its climb-out's end.
    base = ends(problem)[0][0] if launch is None else launch.end
    centre = spec.center
    if spec.pattern == "spiral":
        assert centre is not None and spec.radius is not None
        sp = spiral.design(centre, spec.radius, r, base, target_speed=spec.target_speed, v_lap=limits.v_max)
        sampled = sp.track(limits).length
        trk, end = spiral.flyable_track(sp, limits, r)
        info = {"spiral": {"rho": sp.rho, "a": sp.a, "b": sp.b, "psi_rad": sp.psi,
                           "theta_max_rad": sp.theta_max, "beta_m": sp.beta,
                           "length_closed_form_m": sp.length, "length_sampled_m": sampled,
                           "entry_tangent": sp.entry_tangent, "theta_end_rad": end.theta_end,
                           "end_radius_m": end.end_radius_m, "centre_passes": end.centre_passes,
                           "length_flown_m": trk.length}}
        notes = []
        if not sp.entry_tangent:
            notes.append("the base lies inside the spiral's first lap: no straight tangent entry exists")
        if end.theta_end < sp.theta_max:
            r_min = limits.turn_radius(limits.v_min)
            how = (f"then {end.centre_passes} straight pass(es) through the centre see the "
                   f"{end.unseen_m2:.0f} m^2 its camera missed" if end.centre_passes else
                   "its camera still sees the centre")
            notes.append(f"the spiral ends {end.end_radius_m:.0f} m from the centre, where its laps "
                         f"become tighter than the {r_min:.0f} m turn radius at the minimum airspeed "
                         f"{limits.v_min:g} m/s; {how}")
        if notes:
            info["notes"] = notes
        info["search_waypoints"] = [list(p) for p in sp.waypoints(spec.tolerance)]
        return trk, info
    heading = math.radians(spec.heading_deg) if spec.heading_deg is not None else None
    pts: list[tuple[float, float]] = []
    if spec.pattern in ("expanding_square", "sector"):
        assert centre is not None and spec.radius is not None
        h = heading if heading is not None else math.atan2(centre[1] - base[1], centre[0] - base[0])
        if spec.pattern == "expanding_square":
            pts = iamsar.expanding_square(centre, spec.area, r, g, h)
        else:
            pts = iamsar.sector(centre, spec.radius, h, iamsar.sector_passes(spec.radius, r))
    orders = {}
    if spec.pattern in ("expanding_square", "sector"):
        orders[""] = pts
    else:
        along = spec.pattern == "parallel_track"
        orders[""] = iamsar.parallel_tracks(spec.area, r, g, along_major=along)
        # Tracks closer than a v_min turn takes (10 % to spare, as the lawnmower's passes): also
        # flown in passes of every skip-th track, which a loop at each track end may beat or not.
        step = iamsar.track_spacing(r, g)
        skip = 1
        if limits.v_min > 0:
            skip = math.ceil(2.2 * TURN_MARGIN * limits.turn_radius(limits.v_min) / step)
        if skip > 1:
            orders[f", {skip} passes"] = iamsar.parallel_tracks(spec.area, r, g, along_major=along, skip=skip)
    # Turn points flown fly-by (corners cut by the turn arc) or fly-over (through each, turning
    # after), each judged as flown (its too-sharp turns already replaced): the fastest that sees
    # coverage_goal of the area on its own, else the one that sees most.
    tracks, way = {}, {}
    for suffix, order in orders.items():
        # Between passes the legs are long, so fly-by arcs would grow and cut the area's corners:
        # they are kept to a little over the v_min turn radius.
        cap = 1.1 * TURN_MARGIN * limits.turn_radius(limits.v_min) if suffix else None
        tracks["fly-by" + suffix] = flyable(rounded_polyline(order, limits, max_radius=cap), problem, spec,
                                            limits)
        tracks["fly-over" + suffix] = flyable(flyover_polyline(order, limits), problem, spec, limits)
        way["fly-by" + suffix] = way["fly-over" + suffix] = order
    seen = {k: _seen(t, spec) for k, t in tracks.items()}
    good = [k for k in tracks if seen[k] >= spec.coverage_goal] or [max(seen, key=seen.get)]
    if len(orders) > 1:
        pick = min(good, key=lambda k: timed(tracks[k], limits, SAMPLE_DT)[-1].t)
    else:
        pick = min(good, key=lambda k: tracks[k].length)
    return tracks[pick], {"search_waypoints": [list(p) for p in way[pick]], "corners": pick}


def _seen(trk: Track, spec: SearchSpec) -> float:
    foot = footprint(trk.xy, spec.camera_range, quad_segs=8)
    return float(foot.intersection(spec.area).area / spec.area.area)


def _blocked(trk: Track, problem: Problem) -> bool:
    return meets_obstacle(trk.xy, [o.shape for o in problem.known_obstacles])


def _clear_way(way: list[Point], problem: Problem, limits: Limits, *, rounded_first: bool,
               otherwise: Callable[[Track], Track] = lambda t: t) -> Track:
    """The routed corners `way` rounded (turning before each corner) or flown over (turning beyond
    it, with each turn tightened where it would swing into an obstacle), the first of the two, in
    the order asked, that stays clear of the known obstacles; else `otherwise` of the flown-over one."""
    flown_over = flyover_polyline(way, limits, avoid=known_region(problem))
    rounded = rounded_polyline(way, limits)
    tries = [rounded, flown_over] if rounded_first else [flown_over, rounded]
    clear = next((t for t in tries if not _blocked(t, problem)), None)
    return clear if clear is not None else otherwise(flown_over)


def fly_pattern(problem: Problem, trk: Track, limits: Limits) -> list[UavPath]:
    """Share the pattern among the UAVs by arc length and fly transit in, share, transit home."""
    uav_ends = ends(problem)
    stride = max(1, len(trk.xy) // 400)
    idx = list(range(0, len(trk.xy), stride))
    if idx[-1] != len(trk.xy) - 1:
        idx.append(len(trk.xy) - 1)
    stops = [tuple(map(float, trk.xy[i])) for i in idx]
    ranges = tour.split(stops, uav_ends) if len(uav_ends) > 1 else [(0, len(stops))]
    paths = []
    launches, _ = search_launches(problem)
    for u, (start, base), (a, b) in zip(problem.uavs, uav_ends, ranges, strict=True):
        if b <= a:
            samples = timed(line(start, base, limits), limits, SAMPLE_DT, mass=problem.vehicle.mass,
                            avoid=turn_region(problem))
            paths.append(UavPath(name=u.name, samples=tuple(samples), arrival_index=len(samples) - 1))
            continue
        lo, hi = idx[a], idx[b - 1] + (stride if b < len(idx) else 0)
        hi = min(hi, len(trk.xy) - 1)
        piece = Track(trk.xy[lo:hi + 1], trk.v_limit[lo:hi + 1])
        p0, p1 = tuple(map(float, piece.xy[0])), tuple(map(float, piece.xy[-1]))
        d = piece.xy[-1] - piece.xy[-2] if len(piece.xy) > 1 else np.array([1.0, 0.0])
        back = spiral.los_return(p1, math.atan2(d[1], d[0]), base, limits)
        if problem.known_obstacles and _blocked(back, problem):
            # Around the obstacles, first turning off the pattern's last heading (a fly-over turn:
            # a polyline joined at p1 would reverse there in one step).
            # If that turn's loop meets an obstacle, a rounded corner (slowing to turn) instead.
            lead_in = tuple(map(float, piece.xy[-2])) if len(piece.xy) > 1 else p1
            way = [lead_in, *route(p1, base, problem, limits)]
            back = _clear_way(way, problem, limits, rounded_first=False)
            back = Track(back.xy[1:], back.v_limit[1:]) if len(back.xy) > 1 else back
        d0 = piece.xy[1] - piece.xy[0] if len(piece.xy) > 1 else np.array([1.0, 0.0])
        h0 = math.atan2(d0[1], d0[0])
        # Arrive on the pattern's heading: the last leg is steered in by line of sight (from the
        # climb-out's end, for a UAV that takes off).
        climb, origin, straight = departure(launches.get(u.name), start, limits)
        corners = route(origin, p0, problem, limits)
        inbound = spiral.los_entry(corners[-2], p0, h0, limits)
        if len(corners) > 2:
            inbound = rounded_polyline(corners[:-1], limits) + inbound
        if problem.known_obstacles and _blocked(inbound, problem):
            # The steered-in leg swings into an obstacle: the routed corners instead, the last one
            # turned onto the pattern's first step. A rounded corner turns early, cutting towards
            # the obstacle it goes round (by up to 0.4 turn radii at a right angle, more than the
            # routing margin); flown over, it turns beyond the corner, away from it.
            way = [*corners, tuple(map(float, piece.xy[1]))] if len(piece.xy) > 1 else corners
            if len(piece.xy) > 1:
                piece = Track(piece.xy[1:], piece.v_limit[1:])
            inbound = _clear_way(way, problem, limits, rounded_first=True)
        full = inbound + piece + back
        if climb is not None:
            full = climb + full
        samples = timed(full, limits, SAMPLE_DT, mass=problem.vehicle.mass, avoid=turn_region(problem),
                        straight_until_m=straight)
        paths.append(UavPath(name=u.name, samples=tuple(samples), arrival_index=len(samples) - 1))
    return paths


def with_patches(trk: Track, problem: Problem, spec: SearchSpec, limits: Limits) -> tuple[Track, int]:
    """The track extended by stops over what it leaves unseen (planning/search/patch.py), flown
    on from its end (a fly-over turn off its last heading, legs routed around known obstacles),
    and how many stops were added."""
    trk = flyable(trk, problem, spec, limits)  # a bypass's joins may turn too sharply for v_min
    miss = patch.unseen([trk.xy], problem, spec, limits)
    runs = patch.patch_stops(miss, problem, spec, limits)
    if not runs or len(trk.xy) < 2:
        return trk, 0
    end = tuple(map(float, trk.xy[-1]))
    d = trk.xy[-1] - trk.xy[-2]
    # Stops in nearest-first order, and (for a vehicle that turns wide at v_min) nearest by the
    # turn it takes to reach them: whichever flies shorter once its turns are flyable.
    orders = [patch.chain(runs, end)]
    if limits.v_min > 0:
        turn = TURN_MARGIN * limits.turn_radius(limits.v_min)
        orders.append(patch.chain(runs, end, heading=math.atan2(d[1], d[0]), turn_radius=turn))
    best: tuple[float, Track] | None = None
    for order in orders:
        out = _patched(trk, [p for run in order for p in run], problem, spec, limits)
        t = timed(out, limits, SAMPLE_DT)[-1].t if len(orders) > 1 else 0.0
        if best is None or t < best[0]:
            best = (t, out)
    assert best is not None
    return best[1], sum(len(run) for run in runs)


def _patched(trk: Track, stops: list, problem: Problem, spec: SearchSpec, limits: Limits) -> Track:
    """The track flown on from its end through `stops`, flyable (see with_patches)."""
    way = route_through([tuple(map(float, trk.xy[-1])), *stops], problem, limits)
    lead_in = tuple(map(float, trk.xy[-2]))
    # The ring stops lie just outside the routing margin, well inside the band bypass_obstacles() cuts
    # out, so bypass_obstacles() is the last resort, for when neither way of joining the stops is clear.
    more = _clear_way([lead_in, *way], problem, limits, rounded_first=False,
                      otherwise=lambda t: bypass_obstacles(t, problem, limits)[0])
    return flyable(trk + Track(more.xy[1:], more.v_limit[1:]), problem, spec, limits)
