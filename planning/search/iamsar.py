"""The IAMSAR search patterns (IAMSAR Manual vol. II, ch. 5), sized to the camera.

Track spacing S = 2 * r_cam * gamma: neighbouring tracks' camera swaths overlap by 2*r_cam*(1-gamma),
the same margin the lawnmower waypoints use. Each function returns the turn points of the pattern;
the caller rounds the corners to the vehicle's turn radius and flies it.

  * expanding square (SS): from the datum, legs S, S, 2S, 2S, 3S, ... with 90-degree right turns,
    until the outermost tracks are within r_cam of the area's far edges.
  * sector search (VS): three triangles of side R through the datum, 120-degree right turns,
    nine legs; seen area thins towards the rim, so for a radius beyond 2 r_cam the pattern is
    flown again turned (IAMSAR's second search at 30 degrees, generalised to k passes).
  * parallel track (PS) / creeping line (CS): straight tracks S apart, parallel to the area's
    major axis (PS) or to its minor axis (CS), at most S apart spread evenly, the first S/2 in, their ends
    r_cam*sqrt(1-gamma^2) in from the edge so the corners stay within r_cam.
"""

from __future__ import annotations

import math

from shapely import affinity
from shapely.geometry import Polygon

from planning.search import lawnmower

Point = tuple[float, float]


def track_spacing(r_cam: float, gamma: float) -> float:
    return 2.0 * r_cam * gamma


def _unit(heading: float) -> tuple[float, float]:
    return math.cos(heading), math.sin(heading)


def expanding_square(datum: Point, area: Polygon, r_cam: float, gamma: float, heading: float) -> list[Point]:
    s = track_spacing(r_cam, gamma)
    # Chebyshev half-extent of the area around the datum in the pattern's own frame.
    local = affinity.rotate(affinity.translate(area, -datum[0], -datum[1]), -heading, origin=(0, 0),
                            use_radians=True)
    x0, y0, x1, y1 = local.bounds
    need = (x1 - r_cam, -(y0 + r_cam), -(x0 + r_cam), y1 - r_cam)  # +x, -y(right), -x, +y sides
    pts = [(0.0, 0.0)]
    reach = [0.0, 0.0, 0.0, 0.0]
    # Right turns in x-north/y-east coordinates: +x (north), +y (east), -x, -y ...
    dirs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    leg = 0
    while True:
        length = s * (leg // 2 + 1)
        dx, dy = dirs[leg % 4]
        x, y = pts[-1]
        pts.append((x + dx * length, y + dy * length))
        # The side this leg lies on (a track, not just a corner) is now seen out to there.
        if dx:  # along x at constant y
            side = 3 if y > 0 else 1
            reach[side] = max(reach[side], abs(y))
        else:  # along y at constant x
            side = 0 if x > 0 else 2
            reach[side] = max(reach[side], abs(x))
        # Stop once every side has a track far enough out.
        if all(r >= n for r, n in zip(reach, need, strict=True)):
            break
        leg += 1
        if leg > 4000:
            raise ValueError("expanding square does not converge (area too large for the camera)")
    c, sn = math.cos(heading), math.sin(heading)
    return [(datum[0] + c * x - sn * y, datum[1] + sn * x + c * y) for x, y in pts]


MAX_SECTOR_PASSES = 6  # radials every 10 degrees; what more passes would add the patch flies instead


def sector_passes(radius: float, r_cam: float) -> int:
    """How many sector patterns, each turned 60/k degrees on from the last, put every point of the
    disc within r_cam of a radial leg: the farthest point sits R sin(30/k deg) from the nearest
    radial. One for R <= 2 r_cam; two (the IAMSAR second search turned 30 degrees) up to about 3.9 r_cam."""
    half = math.degrees(math.asin(min(1.0, r_cam / radius)))
    return max(1, min(MAX_SECTOR_PASSES, math.ceil(30.0 / half - 1e-9)))


def sector(datum: Point, radius: float, heading: float, passes: int = 1) -> list[Point]:
    """Nine legs: out, across, back through the datum, three times (each triangle 120 deg on); with
    `passes` > 1 the whole pattern again, each time turned 60/passes degrees."""
    pts = [datum]
    for k in range(passes):
        h = heading + math.radians(60.0 * k / passes)
        for _ in range(3):
            for j in range(3):
                ux, uy = _unit(h)
                x, y = pts[-1]
                pts.append((x + radius * ux, y + radius * uy))
                if j < 2:  # the third leg ends at the datum: carry straight on through it
                    h += math.radians(120.0)  # +angle is a right turn with x north, y east
    return pts


def _major_axis_deg(area: Polygon) -> float:
    rect = area.minimum_rotated_rectangle
    xs, ys = rect.exterior.coords.xy
    e1 = (xs[1] - xs[0], ys[1] - ys[0])
    e2 = (xs[2] - xs[1], ys[2] - ys[1])
    major = e1 if math.hypot(*e1) >= math.hypot(*e2) else e2
    return math.degrees(math.atan2(major[1], major[0]))


def parallel_tracks(area: Polygon, r_cam: float, gamma: float, *, along_major: bool,
                    skip: int = 1) -> list[Point]:
    """Turn points of PS (tracks along the major axis) or CS (tracks along the minor axis).

    With `skip` > 1 the tracks are flown in that many passes, each taking every skip-th track
    (lawnmower.skip_order), for a vehicle that cannot turn into the neighbouring one above v_min."""
    axis = _major_axis_deg(area) + (0.0 if along_major else 90.0)
    offsets = (r_cam * gamma, r_cam * math.sqrt(max(0.0, 1.0 - gamma * gamma)))
    # lanes() draws columns along its frame's y axis; turning by axis - 90 puts them along `axis`.
    angle = axis - 90.0
    if skip > 1:  # ordered in the lanes' own frame, where a column has one x
        centre = area.centroid
        work = affinity.rotate(area, -angle, origin=centre)
        local = lawnmower.skip_order(lawnmower.lanes(work, r_cam, gamma, offsets=offsets, even=True), skip)
        a = math.radians(angle)
        ca, sa = math.cos(a), math.sin(a)
        runs = [[(centre.x + ca * (x - centre.x) - sa * (y - centre.y),
                  centre.y + sa * (x - centre.x) + ca * (y - centre.y)) for x, y in lane] for lane in local]
    else:
        runs = lawnmower.lanes(area, r_cam, gamma, angle_deg=angle, offsets=offsets, even=True)
    pts: list[Point] = []
    for run in runs:
        pts.extend([run[0], run[-1]] if len(run) > 1 else run)
    return pts
