"""Dynamics and actuator limits: exact ZOH double integrator, M-sided force/speed polygons, v_min."""

from __future__ import annotations

import math

import numpy as np

from planning.launch import on_ground
from planning.milp.builder import INF
from planning.milp.model import Model
from planning.milp.reach import axis_range


def directions(sides: int) -> np.ndarray:
    """Unit vectors of (3.54)-(3.55): component m is (sin 2πm/M, cos 2πm/M)."""
    th = 2 * np.pi * np.arange(1, sides + 1) / sides
    return np.stack([np.sin(th), np.cos(th)], axis=1)


def add_states(m: Model) -> None:
    """State, force and fuel-slack columns plus the exact zero-order-hold dynamics (3.24)."""
    pr, b, n = m.problem, m.b, m.n_steps
    veh, dt = pr.vehicle, pr.planner.dt
    vmax, fmax = veh.v_max_outer, veh.f_max / math.cos(math.pi / veh.polygon_sides)
    wind = pr.wind.velocity
    fuel_cost = pr.planner.cost == "fuel" or (pr.planner.cost == "mixed" and pr.planner.fuel_weight > 0)
    w_fuel = 1.0 if pr.planner.cost == "fuel" else pr.planner.fuel_weight
    for p, u in enumerate(pr.uavs):
        cols = np.zeros((n + 1, 4), dtype=np.int64)
        for k in range(n + 1):
            if k == 0:
                for i in range(4):
                    cols[0, i] = b.var(u.start[i], u.start[i])
                continue
            x0, y0, x1, y1 = _position_box(m, p, k)
            cols[k, 0] = b.var(x0, x1)
            cols[k, 1] = b.var(y0, y1)
            dv = math.inf if m.dv_max is None else m.dv_max
            # ground velocity = airspeed (inside the polygon) + the wind
            cols[k, 2] = b.var(max(wind[0] - vmax, u.start[2] - dv), min(wind[0] + vmax, u.start[2] + dv))
            cols[k, 3] = b.var(max(wind[1] - vmax, u.start[3] - dv), min(wind[1] + vmax, u.start[3] + dv))
        f = np.array([[b.var(-fmax, fmax), b.var(-fmax, fmax)] for _ in range(n)], dtype=np.int64)
        m.state.append(cols)
        m.force.append(f)
        # fuel (3.69)-(3.70): w >= |f| per axis; with no fuel term a tiny weight keeps forces calm
        w_eff = w_fuel if fuel_cost else 1e-4
        w = np.array([[b.var(0.0, fmax, w_eff), b.var(0.0, fmax, w_eff)] for _ in range(n)], dtype=np.int64)
        m.fuel.append(w)
        for k in range(n):
            for a in range(2):
                b.ge([int(w[k, a]), int(f[k, a])], [1.0, -1.0], 0.0, "fuel")
                b.ge([int(w[k, a]), int(f[k, a])], [1.0, 1.0], 0.0, "fuel")
        c1, c2 = dt * dt / (2 * veh.mass), dt / veh.mass
        for k in range(n):
            s0, s1 = cols[k], cols[k + 1]
            for a in range(2):
                b.eq([int(s1[a]), int(s0[a]), int(s0[2 + a]), int(f[k, a])], [1.0, -1.0, -dt, -c1], 0.0,
                     "dynamics")
                b.eq([int(s1[2 + a]), int(s0[2 + a]), int(f[k, a])], [1.0, -1.0, -c2], 0.0, "dynamics")


def _position_box(m: Model, p: int, k: int) -> tuple[float, float, float, float]:
    bounds = m.problem.bounds
    box = (-INF, -INF, INF, INF)
    if bounds is not None:
        box = (bounds.x_min, bounds.y_min, bounds.x_max, bounds.y_max)
    if not m.formulation.prune:
        return box
    x0, y0, x1, y1 = axis_range(m.bounding_set(p, k))
    return max(box[0], x0), max(box[1], y0), min(box[2], x1), min(box[3], y1)


def add_motion_limits(m: Model) -> None:
    """Force polygon (3.54) at steps 0..N-1 and speed polygon (3.55, upper side) at 1..N; the speed
    polygon bounds the airspeed v - w: d·v <= v_max + d·w."""
    veh = m.problem.vehicle
    d = directions(veh.polygon_sides)
    shift = d @ np.array(m.problem.wind.velocity)
    for p in range(len(m.problem.uavs)):
        for k in range(m.n_steps):
            fx, fy = (int(c) for c in m.force[p][k])
            for dx, dy in d:
                m.b.le([fx, fy], [dx, dy], veh.f_max, "force")
        for k in range(1, m.n_steps + 1):
            vx, vy = int(m.state[p][k, 2]), int(m.state[p][k, 3])
            for (dx, dy), dw in zip(d, shift, strict=True):
                m.b.le([vx, vy], [dx, dy], veh.v_max + dw, "speed")


def min_speed_relax(m: Model, p: int, k: int) -> tuple[bool, int | None]:
    """(active, relax column): is v_min enforced at step k, and which column switches it off."""
    pr = m.problem
    u, v_min, n = pr.uavs[p], pr.vehicle.v_min, m.n_steps
    if v_min <= 0:
        return False, None
    if on_ground(u, pr) and k <= pr.planner.takeoff_steps:
        return False, None  # take-off phase (6.21): slower through the air than v_min
    kind = m.arrival_kind(p)
    lands = u.lands(v_min)
    if kind == "end":
        if lands and k > n - pr.planner.landing_steps:
            return False, None  # landing phase (6.23)
        return True, None
    if kind == "arrival":
        if lands:
            return True, m.arrived_col(p, min(n, k + pr.planner.landing_steps))
        return True, m.arrived_col(p, k - 1)  # after arrival the path is not flown
    return True, None


def add_min_speed(m: Model) -> None:
    """Speed >= v_min while airborne: at least one polygon direction carries v_min.

    "direction": one binary per direction (the thesis's M). "log": the direction is chosen by a
    ceil(log2 M)-bit code, each code's row switched off by its Hamming distance to the bits.
    """
    pr = m.problem
    v_min, sides = pr.vehicle.v_min, pr.vehicle.polygon_sides
    d = directions(sides)
    shift = d @ np.array(pr.wind.velocity)  # the airspeed v - w carries v_min: d·v >= v_min + d·w
    # d·(v - w) is at least -v_max_outer, so this big-M is as valid in wind as in calm air
    big = v_min + pr.vehicle.v_max_outer if m.formulation.tight_big_m else m.thesis_big_m
    n_bits = max(1, math.ceil(math.log2(sides)))
    for p in range(len(pr.uavs)):
        for k in range(1, m.n_steps + 1):
            active, relax = min_speed_relax(m, p, k)
            if not active:
                continue
            vx, vy = int(m.state[p][k, 2]), int(m.state[p][k, 3])
            r_idx = [relax] if relax is not None else []
            r_val = [big] if relax is not None else []
            if m.formulation.min_speed_encoding == "direction":
                z = [m.b.binary("min_speed") for _ in range(sides)]
                m.speed_binaries[(p, k)] = z
                m.b.ge(z + r_idx, [1.0] * sides + [1.0] * len(r_idx), 1.0, "min_speed")
                for i, (dx, dy) in enumerate(d):
                    m.b.ge([vx, vy, z[i]], [dx, dy, -big], v_min + shift[i] - big, "min_speed")
                continue
            z = [m.b.binary("min_speed") for _ in range(n_bits)]
            m.speed_binaries[(p, k)] = z
            if sides < 2**n_bits:  # codes >= M would repeat directions: symmetric copies, cut them off
                m.b.le(z, [float(2**j) for j in range(n_bits)], float(sides - 1), "min_speed")
            for code in range(sides):
                dx, dy = d[code]
                bits = [(code >> j) & 1 for j in range(n_bits)]
                signs = [-big if bit else big for bit in bits]
                m.b.ge([vx, vy, *z, *r_idx], [dx, dy, *signs, *r_val], v_min + shift[code] - big * sum(bits),
                       "min_speed")
