import math
import struct

import numpy as np
import pytest
from matplotlib.image import imread

from planning.plan import Plan, PlannedObstacle, Sample, UavPath, Visit
from planning.plot import Contact, plan_figure, render_plan
from planning.site import Home

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def make_plan(paths, obstacles=(), safe=True):
    uavs = []
    for i, pts in enumerate(paths):
        samples = tuple(
            Sample(t=3.0 * k, x=float(x), y=float(y), vx=3.0, vy=4.0, fx=0.5 * math.sin(k), fy=0.3)
            for k, (x, y) in enumerate(pts)
        )
        visits = (Visit(waypoint=0, index=len(pts) // 2),)
        uavs.append(UavPath(name=f"uav{i + 1}", samples=samples, visits=visits, arrival_index=len(pts) - 1))
    return Plan(
        status="optimal", objective=10.0, bound=9.95, mip_gap=0.005, solve_time_s=0.4, dt=3.0,
        home=Home(lat=67.28, lon=14.4, alt=0.0), altitude=100.0, uavs=tuple(uavs),
        obstacles=tuple(obstacles), safe=safe,
    )


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def colour_pixels(img, rgb, tol=0.04):
    return int((np.abs(img[..., :3] - np.array(rgb)) < tol).all(axis=-1).sum())


SQUARE = PlannedObstacle(
    polygon=((150.0, 50.0), (250.0, 50.0), (250.0, 150.0), (150.0, 150.0)),
    planned_polygon=((140.0, 40.0), (260.0, 40.0), (260.0, 160.0), (140.0, 160.0)),
)


def test_full_figure_is_a_valid_png_of_reasonable_size(tmp_path):
    line = [(k * 20.0, 10.0 * math.sin(k / 3)) for k in range(25)]
    plan = make_plan([line, [(x, y + 200) for x, y in line]], obstacles=[SQUARE])
    out = render_plan(
        plan, tmp_path / "plan.png", waypoints=[(240.0, 10.0), (300.0, 200.0, 20.0)],
        search_area=(0.0, -50.0, 500.0, 300.0), camera_range=60.0, flown={"uav1": line[:10]},
        contacts=[Contact(at=(200.0, 5.0), obstacle=(200.0, 100.0), label="contact 1"), (300.0, 0.0)],
        replans=[line[5:], plan], unknown_obstacles=[[(400, 0), (420, 0), (420, 20), (400, 20)]],
        f_max=1.5, v_max=20.0, v_min=5.0,
    )
    assert out == tmp_path / "plan.png"
    w, h = png_size(out)
    assert 800 <= w <= 2500 and 600 <= h <= 2500
    assert 20_000 < out.stat().st_size < 3_000_000


def test_obstacle_fill_is_drawn(tmp_path):
    line = [(k * 20.0, 0.0) for k in range(20)]
    with_obs = imread(render_plan(make_plan([line], obstacles=[SQUARE]), tmp_path / "a.png"))
    without = imread(render_plan(make_plan([line]), tmp_path / "b.png"))
    # #7f7f7f at alpha 0.8 over white
    grey = [0.8 * 127 / 255 + 0.2] * 3
    assert colour_pixels(with_obs, grey) > 20_000
    assert colour_pixels(without, grey) < 5_000  # anti-aliased text and lines only


def test_north_is_up_and_scale_is_equal():
    # x is north: the vertical axis of the map; y is east: the horizontal one
    path = [(k * 50.0, 10.0 * k) for k in range(10)]
    fig = plan_figure(make_plan([path]))
    ax = fig.axes[0]
    (line,) = [ln for ln in ax.lines if ln.get_label() == "uav1 planned"]
    assert list(line.get_xdata()) == [y for _, y in path]
    assert list(line.get_ydata()) == [x for x, _ in path]
    assert ax.get_aspect() == 1.0
    assert "north" in ax.get_ylabel() and "east" in ax.get_xlabel()
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"uav1 planned", "uav1 samples", "start", "arrival"} <= labels


def test_profiles_show_force_speed_and_limits():
    path = [(k * 20.0, 0.0) for k in range(12)]
    fig = plan_figure(make_plan([path]), f_max=1.5, v_max=20.0, v_min=5.0)
    ax_f, ax_v = fig.axes[1], fig.axes[2]
    (f_line,) = [ln for ln in ax_f.lines if ln.get_label() == "uav1"]
    np.testing.assert_allclose(f_line.get_ydata(), [math.hypot(0.5 * math.sin(k), 0.3) for k in range(12)])
    (v_line,) = [ln for ln in ax_v.lines if ln.get_label() == "uav1"]
    np.testing.assert_allclose(v_line.get_ydata(), 5.0)
    assert f_line.get_drawstyle() == "steps-post"  # forces are held over each step
    lines = (*ax_f.lines, *ax_v.lines)
    limits = {ln.get_label(): ln.get_ydata()[0] for ln in lines if ln.get_label() != "uav1"}
    assert limits == {"f_max": 1.5, "v_max": 20.0, "v_min": 5.0}


def test_degenerate_plans_still_render(tmp_path):
    empty = Plan(status="infeasible", objective=None, bound=None, mip_gap=None, solve_time_s=2.0, dt=3.0,
                 home=Home(lat=0.0, lon=0.0, alt=0.0), altitude=100.0, uavs=())
    png_size(render_plan(empty, tmp_path / "empty.png", title="infeasible: horizon too short"))
    one = make_plan([[(0.0, 0.0)]])
    png_size(render_plan(one, tmp_path / "one.png", camera_range=50.0))
    many = make_plan([[(k * 3.0, 100 * math.sin(k / 40)) for k in range(600)]])
    out = render_plan(many, tmp_path / "many.png", camera_range=80.0, search_area=[(0, -100), (4500, -100),
                                                                                    (4500, 100), (0, 100)])
    png_size(out)


def test_unwritable_path_raises(tmp_path):
    with pytest.raises(OSError):
        render_plan(make_plan([[(0.0, 0.0), (10.0, 0.0)]]), tmp_path / "missing-dir" / "p.png")


def test_problem_fills_in_waypoints_limits_unknown_obstacles_and_bounds():
    from planning.problem import Obstacle, Problem, Uav, Vehicle, Waypoint
    from planning.site import Bounds

    problem = Problem(
        home=Home(lat=67.28, lon=14.4, alt=0.0),
        vehicle=Vehicle(v_max=18.0, v_min=4.0, f_max=2.0),
        uavs=(Uav(name="uav1", start=(0.0, 0.0, 4.0, 4.0)),),
        waypoints=(Waypoint(at=(300.0, 50.0), tolerance=12.0), Waypoint(at=(100.0, 80.0))),
        obstacles=(Obstacle.square((200.0, 0.0), 20.0, known=False),),
        bounds=Bounds(x_min=-50.0, y_min=-100.0, x_max=400.0, y_max=200.0),
    )
    fig = plan_figure(make_plan([[(k * 20.0, 0.0) for k in range(16)]]), problem=problem)
    ax = fig.axes[0]
    labels = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"waypoint", "waypoint tolerance", "obstacle unknown to planner", "area bounds"} <= labels
    radii = sorted(p.get_radius() for p in ax.patches if p.get_label() == "waypoint tolerance")
    assert radii == [5.0, 12.0]  # the planner's default tolerance, and the waypoint's own
    limits = {ln.get_label(): ln.get_ydata()[0] for ln in (*fig.axes[1].lines, *fig.axes[2].lines)
              if ln.get_label() != "uav1"}
    assert limits == {"f_max": 2.0, "v_max": 18.0, "v_min": 4.0}


def test_replans_show_the_obstacles_they_avoided_once():
    first = make_plan([[(k * 20.0, 0.0) for k in range(10)]])
    contact = PlannedObstacle(polygon=((90.0, -10.0), (110.0, -10.0), (110.0, 10.0), (90.0, 10.0)),
                              planned_polygon=((80.0, -20.0), (120.0, -20.0), (120.0, 20.0), (80.0, 20.0)))
    again = make_plan([[(60.0 + k * 10, 30.0) for k in range(6)]], obstacles=[contact])
    fig = plan_figure(first, replans=[again, again, [(0.0, 0.0), (50.0, 50.0)]])
    ax = fig.axes[0]
    dashed = [p for p in ax.patches if p.get_label() == "obstacle as re-planned (with margin)"]
    assert len(dashed) == 1
    assert sorted(map(tuple, dashed[0].get_xy()[:-1])) == sorted((y, x) for x, y in contact.planned_polygon)
    assert len([ln for ln in ax.lines if ln.get_label() == "re-planned path"]) == 3
