"""Obstacles (3.61, convex polygons, one binary per side) and UAV separation (6.1).

"inter_sample": one set of side binaries per segment k -> k+1, and both ends must be outside the
chosen side, so the straight segment between them is outside too (Richards & Turnbull). "margin":
per-sample avoidance of obstacles enlarged by (3.66). Pruning: a segment whose reachable hull does
not meet the obstacle gets no rows; a side that no reachable position can be outside of gets no
binary; a single remaining side becomes a hard row.
"""

from __future__ import annotations

import math

import numpy as np

from planning.milp.model import Model, SeparationBinaries, SideBinaries


def _disjunction(m: Model, family: str, sides: list[list[tuple[list[int], list[float], float, float]]],
                 relax: list[int]) -> list[int]:
    """At least one side holds: each side is a list of rows (idx, coefs, rhs, big) meaning
    coefs·x >= rhs when the side is chosen, coefs·x >= rhs - big otherwise. `relax` columns, when
    1, release the whole disjunction (the vehicle has arrived)."""
    if not sides:
        if not relax:
            m.blocked.append((family, "leaves no reachable position outside it"))
            m.b.ge([], [], 1.0, family)  # keeps the model honest: infeasible
        else:
            m.b.ge(relax, [1.0] * len(relax), 1.0, family)
        return []
    if len(sides) == 1 and m.formulation.prune:
        for idx, coefs, rhs, big in sides[0]:
            if relax:
                m.b.ge(idx + relax, coefs + [big] * len(relax), rhs, family)
            else:
                m.b.ge(idx, coefs, rhs, family)
        return []
    t = []
    for rows in sides:
        s = m.b.binary("avoidance")
        t.append(s)
        for idx, coefs, rhs, big in rows:
            if big > 0:
                m.b.ge(idx + [s], coefs + [-big], rhs - big, family)
    m.b.ge(t + relax, [1.0] * (len(t) + len(relax)), 1.0, family)
    return t


def _relax(m: Model, p: int, k: int) -> list[int]:
    c = m.arrived_col(p, k)
    return [c] if c is not None else []


def add_obstacles(m: Model) -> None:
    inter = m.problem.planner.corner_cutting == "inter_sample"
    n = m.n_steps
    for piece in m.pieces:
        fam = f"obstacle[{piece.obstacle}]"
        for p in range(len(m.problem.uavs)):
            m.check_time(f"avoiding obstacle {piece.obstacle} of {len(m.problem.obstacles)}")
            spans = [(k, k + 1) for k in range(n)] if inter else [(k, k) for k in range(1, n + 1)]
            for k0, k1 in spans:
                ends = sorted({k0, k1})
                full = [m.reach[p].full[k] for k in ends]
                if m.formulation.prune:
                    hull = full[0].union(full[-1]).convex_hull if len(full) > 1 else full[0]
                    if not hull.intersects(piece.polygon):
                        continue
                sides = []
                side_planes = []
                always = False
                for normal, off in zip(piece.normals, piece.offsets, strict=True):
                    rows = []
                    possible = True
                    satisfied = True
                    for k in ends:
                        lo_full, hi_full = m.reach[p].span("full", k, normal)
                        if k == 0:
                            val = float(normal @ np.array(m.problem.uavs[p].start[:2]))
                            possible &= val >= off - 1e-7
                            satisfied &= val >= off - 1e-7
                            continue
                        if m.formulation.prune:
                            possible &= hi_full >= off
                            satisfied &= lo_full >= off
                        else:
                            satisfied = False
                        big = _big(m, p, k, normal, off)
                        x, y = int(m.state[p][k, 0]), int(m.state[p][k, 1])
                        rows.append(([x, y], [float(normal[0]), float(normal[1])], float(off), big))
                    if m.formulation.prune and satisfied and possible:
                        always = True
                        break
                    if possible:
                        sides.append(rows)
                        side_planes.append((normal, float(off)))
                if always:
                    continue
                cols = _disjunction(m, fam, sides, _relax(m, p, k0 if inter else k1))
                if cols:
                    m.side_binaries.append(SideBinaries(p, ends, list(zip(side_planes, cols, strict=True))))


def _big(m: Model, p: int, k: int, normal: np.ndarray, off: float) -> float:
    if not m.formulation.tight_big_m:
        return m.thesis_big_m
    lo, _ = m.bounding_span(p, k, normal)
    return max(0.0, off - lo)


def add_separation(m: Model) -> None:
    """Per axis at least `separation` apart (6.1), sharing the side over a segment when inter-sample."""
    pr = m.problem
    d = pr.planner.separation
    if d <= 0 or len(pr.uavs) < 2:
        return
    inter = pr.planner.corner_cutting == "inter_sample"
    n = m.n_steps
    axes = [np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, -1.0])]
    for p in range(len(pr.uavs)):
        for q in range(p + 1, len(pr.uavs)):
            m.check_time(f"separating {pr.uavs[p].name} and {pr.uavs[q].name}")
            sp, sq = np.array(pr.uavs[p].start[:2]), np.array(pr.uavs[q].start[:2])
            # A shared base is the search planner's (its patterns hold to stagger the departures);
            # trajectory plans refuse shared starts before solving (Problem.check_starts_apart).
            shared_start = float(np.max(np.abs(sp - sq))) < d
            spans = [(k, k + 1) for k in range(n)] if inter else [(k, k) for k in range(1, n + 1)]
            for k0, k1 in spans:
                if shared_start and k1 <= pr.planner.takeoff_steps + 1:
                    continue  # leaving a shared base: the thesis staggers take-offs instead
                sides = []
                side_axes = []
                always = False
                for a in axes:
                    rows = []
                    possible = satisfied = True
                    for k in sorted({k0, k1}):
                        lo_f, hi_f = _diff_range(m.reach[p].span("full", k, a), m.reach[q].span("full", k, a))
                        if k == 0:
                            val = float(a @ (sp - sq))
                            possible &= val >= d
                            satisfied &= val >= d
                            continue
                        if m.formulation.prune:
                            possible &= hi_f >= d
                            satisfied &= lo_f >= d
                        else:
                            satisfied = False
                        lo, _ = _diff_range(m.bounding_span(p, k, a), m.bounding_span(q, k, a))
                        big = max(0.0, d - lo) if m.formulation.tight_big_m else 2 * m.thesis_big_m
                        cols = [int(m.state[p][k, 0]), int(m.state[p][k, 1]),
                                int(m.state[q][k, 0]), int(m.state[q][k, 1])]
                        rows.append((cols, [a[0], a[1], -a[0], -a[1]], d, big))
                    if m.formulation.prune and satisfied and possible:
                        always = True
                        break
                    if possible:
                        sides.append(rows)
                        side_axes.append(a)
                if always:
                    continue
                k = k0 if inter else k1
                cols = _disjunction(m, "separation", sides, _relax(m, p, k) + _relax(m, q, k))
                if cols:
                    steps = sorted({k0, k1} - {0})
                    apart = list(zip(side_axes, cols, strict=True))
                    m.separation_binaries.append(SeparationBinaries(p, q, steps, apart))


def _diff_range(sp: tuple[float, float], sq: tuple[float, float]) -> tuple[float, float]:
    """Range of a·(p - q) from the ranges of a·p and a·q."""
    (lo_p, hi_p), (lo_q, hi_q) = sp, sq
    if math.isinf(lo_p) or math.isinf(lo_q):
        return math.inf, -math.inf
    return lo_p - hi_q, hi_p - lo_q
