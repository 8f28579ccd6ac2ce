"""A plan as a PNG: the map (thesis figures 4.1, 4.9-4.11, 6.3) over force and speed (4.2).

Map: north up -- x north is the vertical axis, y east the horizontal one -- at equal scale. It
shows each UAV's planned path and samples, the true obstacles filled and what the planner
avoided dashed, waypoints with their tolerance circles, the search area and what the camera saw,
the flown path, the points where radar contacts were made (with a line to the contact, as in
figure 4.11) and the re-planned paths. Below: |f| and |v| over time with the limits.

Drawn with matplotlib's object API on an Agg canvas: no screen, no pyplot global state, so it
is safe to call from any thread of the ground station.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch

from planning.geometry import Point
from planning.plan import Plan, UavPath

_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]
_MAX_CAMERA_CIRCLES = 400  # beyond this the circles are a grey smear; the shaded footprint says it


@dataclass(frozen=True, kw_only=True)
class Contact:
    """A radar contact as drawn: where the UAV was when it was made, and what it saw."""

    at: Point  # UAV position when the contact was made
    obstacle: Point | None = None  # the contact's position, if known
    label: str = ""


def render_plan(
    plan: Plan,
    out_path: str | Path,
    *,
    dpi: int = 110,
    **layers: Any,
) -> Path:
    """Write the PNG of `plan_figure(plan, **layers)` and return its path."""
    out = Path(out_path)
    plan_figure(plan, **layers).savefig(out, dpi=dpi, format="png")
    return out


def plan_figure(
    plan: Plan,
    *,
    waypoints: Sequence[Sequence[float]] = (),
    waypoint_tolerance: float = 5.0,
    search_area: Sequence[Point] | Sequence[float] | None = None,
    camera_range: float | None = None,
    flown: Sequence[Point] | Mapping[str, Sequence[Point]] | None = None,
    contacts: Sequence[Contact | Sequence[float]] = (),
    replans: Sequence[Plan | Sequence[Point]] = (),
    unknown_obstacles: Sequence[Sequence[Point]] = (),
    f_max: float | None = None,
    v_max: float | None = None,
    v_min: float | None = None,
    title: str | None = None,
    problem: Any = None,
) -> Figure:
    """The figure: map on top (axes 0), |f| and |v| below (axes 1 and 2).

    waypoints: (x, y) or (x, y, tolerance) each; search_area: corners, (x_min, y_min, x_max,
    y_max) or a shapely polygon; flown: one path, or one per UAV name; contacts: Contact or
    (x, y); replans: plans or paths; unknown_obstacles: true obstacles the planner was not told
    about (radar only). `problem` (a planning.problem.Problem, read by attribute only) fills in
    whatever of waypoints, limits, unknown obstacles and area bounds is not given.
    """
    bounds = None
    if problem is not None:
        if not waypoints:
            waypoints = [(*w.at, problem.tolerance(w)) for w in problem.waypoints]
        veh = problem.vehicle
        f_max = veh.f_max if f_max is None else f_max
        v_max = veh.v_max if v_max is None else v_max
        v_min = veh.v_min if v_min is None else v_min
        if not unknown_obstacles:
            unknown_obstacles = [o.polygon for o in problem.obstacles if not o.known]
        bounds = problem.bounds
    fig = Figure(figsize=(10.0, 11.0), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, height_ratios=[3.0, 1.0])
    ax = fig.add_subplot(grid[0, :])
    ax_f = fig.add_subplot(grid[1, 0])
    ax_v = fig.add_subplot(grid[1, 1])

    if bounds is not None:
        ax.add_patch(PolygonPatch(_ring(shapely.box(bounds.x_min, bounds.y_min, bounds.x_max,
                                                    bounds.y_max).exterior.coords),
                                  closed=True, fill=False, ec="#999999", lw=1.0, label="area bounds"))
    _draw_area_and_camera(ax, plan, search_area, camera_range)
    _draw_obstacles(ax, plan, unknown_obstacles)
    _draw_waypoints(ax, waypoints, waypoint_tolerance)
    drawn = {tuple(o.planned_polygon) for o in plan.obstacles}
    for r in replans:
        _draw_replan(ax, r, drawn)
    for i, u in enumerate(plan.uavs):
        _draw_path(ax, u, _COLOURS[i % len(_COLOURS)])
    _draw_launches(ax, plan)
    _draw_flown(ax, flown)
    _draw_contacts(ax, contacts)

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east y [m]")
    ax.set_ylabel("north x [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(handles=_dedupe(ax), loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(title if title is not None else _default_title(plan), fontsize=11)

    _draw_profiles(ax_f, ax_v, plan, f_max, v_max, v_min)
    _fit_to_map(fig, grid, ax)
    return fig


def _fit_to_map(fig, grid, ax) -> None:
    """Size the figure so the equal-scale map fills its panel instead of floating in white."""
    lim = ax.dataLim
    width, height = max(lim.width, 1.0), max(lim.height, 1.0)
    map_w = 7.2  # inches left of the legend
    map_h = float(np.clip(map_w * height / width, 3.5, 11.0))
    grid.set_height_ratios([map_h, 2.6])
    fig.set_size_inches(10.5, map_h + 3.4)


def _default_title(plan: Plan) -> str:
    parts = [f"status {plan.status}"]
    if plan.objective is not None:
        parts.append(f"objective {plan.objective:.4g}")
    if plan.mip_gap is not None:
        parts.append(f"gap {100 * plan.mip_gap:.1f}%")
    parts.append(f"solved in {plan.solve_time_s:.1f} s")
    parts.append("safe" if plan.safe else "NOT verified safe")
    cov = plan.extra.get("coverage")
    if isinstance(cov, Mapping) and "fraction" in cov:
        parts.append(f"coverage {100 * float(cov['fraction']):.1f}%")
    return ", ".join(parts)


def _xy(u: UavPath) -> np.ndarray:
    return np.array([(s.x, s.y) for s in u.samples], dtype=float).reshape(-1, 2)


def _ring(corners) -> np.ndarray:
    """(east, north) vertices for a patch: the map's horizontal axis is y."""
    c = np.asarray(corners, dtype=float).reshape(-1, 2)
    return c[:, ::-1]


def _draw_area_and_camera(ax, plan: Plan, area, camera_range) -> None:
    poly = None
    if isinstance(area, shapely.Polygon):
        poly = area
    elif area is not None:
        a = list(area)
        if len(a) == 4 and all(isinstance(v, int | float) for v in a):
            x0, y0, x1, y1 = map(float, a)
            poly = shapely.box(x0, y0, x1, y1)
        else:
            poly = shapely.Polygon(a)
    if poly is not None:
        ax.add_patch(PolygonPatch(_ring(poly.exterior.coords), closed=True, fill=False, ec="black",
                                  lw=1.5, ls="-.", label="search area"))
    if camera_range is None or camera_range <= 0:
        return
    paths = [_xy(u) for u in plan.uavs if u.samples]
    seen = shapely.union_all([
        (shapely.LineString(p) if len(p) > 1 else shapely.Point(p[0])).buffer(camera_range) for p in paths
    ]) if paths else None
    if seen is not None and not seen.is_empty:
        for part in shapely.get_parts(seen):
            ax.add_patch(PolygonPatch(_ring(part.exterior.coords), closed=True, fc="#9ecae1", ec="none",
                                      alpha=0.35, label="camera footprint", zorder=0))
    n = sum(len(p) for p in paths)
    if n <= _MAX_CAMERA_CIRCLES:
        alpha = float(np.clip(25.0 / max(n, 1), 0.15, 0.5))  # many circles: fainter, or they blot
        for p in paths:
            for x, y in p:
                ax.add_patch(Circle((y, x), camera_range, fill=False, ec="#3182bd", lw=0.4, alpha=alpha,
                                    label="camera range at samples"))


def _draw_obstacles(ax, plan: Plan, unknown) -> None:
    for o in plan.obstacles:
        ax.add_patch(PolygonPatch(_ring(o.polygon), closed=True, fc="#7f7f7f", ec="#404040", alpha=0.8,
                                  label="obstacle (true)", zorder=2))
        if tuple(o.planned_polygon) != tuple(o.polygon):
            ax.add_patch(PolygonPatch(_ring(o.planned_polygon), closed=True, fill=False, ec="#404040",
                                      ls="--", lw=1.0, label="obstacle as planned (margin)", zorder=2))
    for corners in unknown:
        ax.add_patch(PolygonPatch(_ring(corners), closed=True, fc="none", ec="#d62728", hatch="///",
                                  lw=1.0, label="obstacle unknown to planner", zorder=2))


def _draw_waypoints(ax, waypoints, default_tol: float) -> None:
    for w in waypoints:
        x, y = float(w[0]), float(w[1])
        tol = float(w[2]) if len(w) > 2 else default_tol
        ax.plot([y], [x], marker="*", ms=12, color="#e6ab02", mec="black", mew=0.6, ls="none",
                label="waypoint", zorder=5)
        if tol > 0:
            ax.add_patch(Circle((y, x), tol, fill=False, ec="#e6ab02", lw=1.0, label="waypoint tolerance",
                                zorder=5))


def _draw_path(ax, u: UavPath, colour: str) -> None:
    p = _xy(u)
    if len(p) == 0:
        return
    ax.plot(p[:, 1], p[:, 0], "-", color=colour, lw=1.6, label=f"{u.name} planned", zorder=4)
    ax.plot(p[:, 1], p[:, 0], "o", color=colour, ms=3, label=f"{u.name} samples", zorder=4)
    ax.plot([p[0, 1]], [p[0, 0]], marker="s", ms=8, color=colour, mec="black", ls="none", label="start",
            zorder=6)
    if u.arrival_index is not None and 0 <= u.arrival_index < len(p):
        k = u.arrival_index
        ax.plot([p[k, 1]], [p[k, 0]], marker="D", ms=7, color=colour, mec="black", ls="none",
                label="arrival", zorder=6)
    for n, v in enumerate(u.visits, start=1):
        if 0 <= v.index < len(p):
            ax.annotate(str(n), (p[v.index, 1], p[v.index, 0]), textcoords="offset points", xytext=(5, 5),
                        fontsize=8, color=colour, zorder=7)


def _draw_launches(ax, plan: Plan) -> None:
    """The take-off's climb-out (planning/launch.py): where the first turn may start, how high."""
    for entry in plan.extra.get("launch", ()):
        (x0, y0), (x1, y1) = entry["start"], entry["end"]
        ax.plot([y0, y1], [x0, x1], "-", color="#8c564b", lw=4.0, alpha=0.5, solid_capstyle="butt",
                label="take-off climb-out", zorder=3)
        ax.plot([y1], [x1], marker="^", ms=8, color="#8c564b", mec="black", ls="none",
                label="take-off altitude reached", zorder=6)
        ax.annotate(f"{entry['altitude_m']:g} m, {entry['heading_deg']:03.0f} deg", (y1, x1),
                    textcoords="offset points", xytext=(6, -10), fontsize=8, color="#8c564b", zorder=7)


def _draw_replan(ax, r, drawn: set) -> None:
    """A re-planned path, and (once each) the obstacles it avoided that the first plan did not know."""
    paths = [_xy(u) for u in r.uavs] if isinstance(r, Plan) else [np.asarray(r, dtype=float).reshape(-1, 2)]
    for o in r.obstacles if isinstance(r, Plan) else ():
        key = tuple(o.planned_polygon)
        if key not in drawn:
            drawn.add(key)
            outline = _ring(o.planned_polygon)
            ax.add_patch(PolygonPatch(outline, closed=True, fill=False, ec="#d62728", ls="--",
                                      lw=1.0, label="obstacle as re-planned (with margin)", zorder=2))
    for p in paths:
        if len(p):
            ax.plot(p[:, 1], p[:, 0], ":", color="#636363", lw=1.2, label="re-planned path", zorder=3)


def _draw_flown(ax, flown) -> None:
    if flown is None:
        return
    tracks = flown.items() if isinstance(flown, Mapping) else [("", flown)]
    for name, track in tracks:
        p = np.asarray(track, dtype=float).reshape(-1, 2)
        if len(p):
            ax.plot(p[:, 1], p[:, 0], "-", color="black", lw=1.0, alpha=0.8,
                    label="flown" + (f" {name}" if name else ""), zorder=5)


def _draw_contacts(ax, contacts) -> None:
    for i, c in enumerate(contacts):
        c = c if isinstance(c, Contact) else Contact(at=(float(c[0]), float(c[1])))
        colour = _COLOURS[(i + 1) % len(_COLOURS)]
        ax.plot([c.at[1]], [c.at[0]], marker="X", ms=9, color=colour, mec="black", ls="none",
                label="radar contact made", zorder=8)
        if c.obstacle is not None:
            ax.plot([c.at[1], c.obstacle[1]], [c.at[0], c.obstacle[0]], "-", color=colour, lw=1.0, zorder=8)
        if c.label:
            ax.annotate(c.label, (c.at[1], c.at[0]), textcoords="offset points", xytext=(6, -10), fontsize=8)


def _draw_profiles(ax_f, ax_v, plan: Plan, f_max, v_max, v_min) -> None:
    for i, u in enumerate(plan.uavs):
        if not u.samples:
            continue
        colour = _COLOURS[i % len(_COLOURS)]
        t = np.array([s.t for s in u.samples])
        f = np.array([math.hypot(s.fx, s.fy) for s in u.samples])
        v = np.array([math.hypot(s.vx, s.vy) for s in u.samples])
        # the force is held over each step (zero-order hold): a staircase, not a line
        ax_f.step(t, f, where="post", color=colour, lw=1.2, label=u.name)
        ax_v.plot(t, v, "-o", color=colour, ms=2.5, lw=1.2, label=u.name)
    for a, lim, what, style in ((ax_f, f_max, "f_max", "--"), (ax_v, v_max, "v_max", "--"),
                                (ax_v, v_min, "v_min", ":")):
        if lim is not None:
            a.axhline(lim, color="black", ls=style, lw=0.9, label=what)
    ax_f.set_title("|f| (desired force)", fontsize=10)
    ax_f.set_xlabel("t [s]")
    ax_f.set_ylabel("N")
    ax_v.set_title("|v| (speed)", fontsize=10)
    ax_v.set_xlabel("t [s]")
    ax_v.set_ylabel("m/s")
    for a in (ax_f, ax_v):
        a.grid(True, alpha=0.3)
        a.set_ylim(bottom=0)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="best")


def _dedupe(ax) -> list:
    handles, labels = ax.get_legend_handles_labels()
    seen: dict[str, object] = {}
    for h, lab in zip(handles, labels, strict=True):
        if lab and not lab.startswith("_") and lab not in seen:
            seen[lab] = h
    out = []
    for lab, h in seen.items():
        if isinstance(h, Circle):  # a ring reads better in the legend than a filled box
            ring = Line2D([], [], marker="o", ms=9, mfc="none", mec=h.get_edgecolor(), ls="none", label=lab)
            out.append(ring)
        else:
            out.append(h)
    return out
