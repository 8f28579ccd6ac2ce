"""Obstacles as the MILP sees them: convex pieces with outward half-planes n·p >= b.

Non-convex obstacles are split into triangles (shapely's constrained Delaunay), since "outside at
least one side" is only exact for convex sets. In "margin" mode every piece grows by the thesis's
safety margin (3.66) so that corners cut between samples stay clear of the true obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from planning.problem import Obstacle, Problem


@dataclass(frozen=True)
class Piece:
    """One convex region the path must stay out of."""

    obstacle: int  # index into problem.obstacles
    polygon: Polygon  # what the planner avoids (with margin if any)
    normals: np.ndarray  # (n, 2) unit outward normals
    offsets: np.ndarray  # (n,) outside side i  <=>  normals[i] @ p >= offsets[i]


def safety_margin(problem: Problem) -> float:
    """Thesis (3.66): delta > v_max * dt / 2 * sin 45 deg (strictly: a small extra 1 %), with v_max
    the fastest ground speed: in wind a chord is as long as the ground speed makes it."""
    v = problem.ground_speed_max
    return 1.01 * v * problem.planner.dt / 2.0 * math.sin(math.pi / 4)


def _convex_parts(shape: Polygon) -> list[Polygon]:
    if shape.convex_hull.area - shape.area <= 1e-9 * max(shape.area, 1.0):
        return [shape]
    tris = shapely.constrained_delaunay_triangles(shape)
    return [t for t in tris.geoms if t.area > 1e-9]


def _half_planes(poly: Polygon) -> tuple[np.ndarray, np.ndarray]:
    ring = poly.exterior if poly.exterior.is_ccw else poly.exterior.reverse()
    pts = np.asarray(ring.coords)[:-1]
    normals, offsets = [], []
    for i in range(len(pts)):
        a, b = pts[i], pts[(i + 1) % len(pts)]
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-9:
            continue
        n = np.array([d[1], -d[0]]) / length  # right of a CCW edge = outside
        normals.append(n)
        offsets.append(float(n @ a))
    return np.array(normals), np.array(offsets)


def _margin(problem: Problem) -> float:
    corner = safety_margin(problem) if problem.planner.corner_cutting == "margin" else 0.0
    return corner + problem.planner.clearance


def pieces(problem: Problem, obstacles: tuple[Obstacle, ...] | None = None) -> list[Piece]:
    obstacles = problem.obstacles if obstacles is None else obstacles
    margin = _margin(problem)
    out = []
    for j, o in enumerate(obstacles):
        if not o.known:
            continue
        for part in _convex_parts(o.shape):
            planned = part.buffer(margin, join_style="mitre", mitre_limit=10.0) if margin > 0 else part
            planned = shapely.simplify(planned, 1e-6)
            n, b = _half_planes(planned)
            out.append(Piece(obstacle=j, polygon=planned, normals=n, offsets=b))
    return out


def planned_polygon(problem: Problem, obstacle: Obstacle) -> Polygon:
    """The region the planner keeps out of for one obstacle (union of its pieces)."""
    margin = _margin(problem)
    if margin <= 0:
        return obstacle.shape
    return obstacle.shape.buffer(margin, join_style="mitre", mitre_limit=10.0)
