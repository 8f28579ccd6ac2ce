import math

import numpy as np
import pytest
import shapely

from planning.geometry import as_polygon, corner_cutting_margin, enlarge, thesis_margin
from planning.plan import Plan, Sample, UavPath
from planning.safety import check_plan
from planning.site import Home

SQUARE = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]


def make_plan(*paths, dt=3.0, t0=None):
    uavs = []
    for i, pts in enumerate(paths):
        start = 0.0 if t0 is None else t0[i]
        samples = tuple(
            Sample(t=start + k * dt, x=float(x), y=float(y), vx=0.0, vy=0.0) for k, (x, y) in enumerate(pts)
        )
        uavs.append(UavPath(name=f"uav{i + 1}", samples=samples))
    return Plan(
        status="optimal", objective=0.0, bound=0.0, mip_gap=0.0, solve_time_s=0.0, dt=dt,
        home=Home(lat=0.0, lon=0.0, alt=0.0), altitude=100.0, uavs=tuple(uavs),
    )


def test_corner_cut_between_clear_samples_is_caught_with_its_depth():
    # both samples are outside the square, the chord between them cuts the corner at (100, 100)
    plan = make_plan([(70.0, 120.0), (120.0, 70.0)])
    rep = check_plan(plan, [SQUARE])
    assert not rep.safe
    (v,) = rep.violations
    assert (v.kind, v.uav, v.k, v.obstacle) == ("obstacle", "uav1", 0, 0)
    # the chord x + y = 190 is inside for x in [90, 100]; deepest at (95, 95), 5 m from both edges
    assert v.depth == pytest.approx(5.0, abs=1e-6)
    assert v.point == pytest.approx((95.0, 95.0), abs=1e-4)
    assert v.t == pytest.approx(1.5, abs=1e-5)


def test_path_along_edge_and_through_corner_is_safe():
    along = [(-10.0, 100.0), (50.0, 100.0), (110.0, 100.0)]  # runs on the edge y = 100
    grazing = [(50.0, 150.0), (150.0, 50.0)]  # touches the corner (100, 100) only
    rep = check_plan(make_plan(along, grazing), [SQUARE])
    assert rep.safe, rep.summary()
    assert rep.segments_checked == 3


def test_sample_inside_and_single_sample_path():
    rep = check_plan(make_plan([(50.0, 60.0)]), [SQUARE])
    (v,) = rep.violations
    assert v.k == 0 and v.depth == pytest.approx(40.0)


def test_stationary_samples_inside_obstacle():
    rep = check_plan(make_plan([(-50.0, 50.0), (10.0, 50.0), (10.0, 50.0)]), [SQUARE])
    assert [v.k for v in rep.violations] == [0, 1]
    assert rep.violations[1].depth == pytest.approx(10.0)


def test_tolerance_ignores_solver_noise_but_not_real_entry():
    noisy = make_plan([(-10.0, 100.0 - 1e-7), (110.0, 100.0 - 1e-7)])
    assert check_plan(noisy, [SQUARE]).safe
    real = make_plan([(-10.0, 99.0), (110.0, 99.0)])
    (v,) = check_plan(real, [SQUARE]).violations
    assert v.depth == pytest.approx(1.0, abs=1e-6)


def test_non_convex_obstacle_notch_is_free():
    u_shape = [(0, 0), (100, 0), (100, 100), (70, 100), (70, 30), (30, 30), (30, 100), (0, 100)]
    inside_notch = make_plan([(50.0, 120.0), (50.0, 40.0)])
    assert check_plan(inside_notch, [u_shape]).safe
    through_arm = make_plan([(-10.0, 50.0), (50.0, 50.0)])
    (v,) = check_plan(through_arm, [u_shape]).violations
    assert v.depth == pytest.approx(15.0, abs=1e-6)  # the arm is 30 m wide


def test_separation_closest_approach_is_exact_between_samples():
    # head-on on parallel lines 10 m apart: they pass at t = 1.5 s, between samples
    a = [(0.0, 0.0), (60.0, 0.0)]
    b = [(60.0, 10.0), (0.0, 10.0)]
    plan = make_plan(a, b)
    assert check_plan(plan, [], separation=9.0).safe
    rep = check_plan(plan, [], separation=20.0)
    (v,) = rep.violations
    assert (v.kind, v.uav, v.other, v.k, v.other_k) == ("separation", "uav1", "uav2", 0, 0)
    assert v.distance == pytest.approx(10.0)
    assert v.t == pytest.approx(1.5)
    assert v.point == pytest.approx((30.0, 0.0))
    assert rep.pairs_checked == 1


def test_separation_crossing_paths_at_different_times_is_safe():
    a = [(0.0, -50.0), (0.0, 0.0), (0.0, 50.0)]
    b = [(-50.0, 0.0), (-25.0, 0.0), (0.0, 0.0)]  # reaches the crossing at t=6, a was there at t=3
    rep = check_plan(make_plan(a, b), [], separation=20.0)
    t = np.linspace(0, 6, 60001)
    pa = np.column_stack([np.zeros_like(t), np.interp(t, [0, 3, 6], [-50, 0, 50])])
    pb = np.column_stack([np.interp(t, [0, 3, 6], [-50, -25, 0]), np.zeros_like(t)])
    true_min = np.hypot(*(pa - pb).T).min()
    assert true_min > 20.0
    assert rep.safe
    (v,) = check_plan(make_plan(a, b), [], separation=true_min + 0.5).violations
    assert v.distance == pytest.approx(true_min, abs=1e-3)


def test_separation_with_different_time_grids():
    a = [(0.0, 0.0), (30.0, 0.0), (60.0, 0.0)]
    b = [(30.0, 5.0), (30.0, 5.0)]  # starts at t=3 and hovers 5 m from a's t=3 position
    rep = check_plan(make_plan(a, b, t0=[0.0, 3.0]), [], separation=6.0)
    (v,) = rep.violations
    assert v.distance == pytest.approx(5.0) and v.t == pytest.approx(3.0)


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="obstacle 1"):
        check_plan(make_plan([(0, 0)]), [SQUARE, [(0, 0), (1, 1), (0, 1), (1, 0)]])
    plan = make_plan([(0, 0), (1, 1)])
    bad = Plan(**{**plan.__dict__, "uavs": (UavPath(name="u", samples=plan.uavs[0].samples[::-1]),)})
    with pytest.raises(ValueError, match="increase"):
        check_plan(bad, [])


def test_many_segments_vectorised():
    rng = np.random.default_rng(1)
    xy = np.cumsum(rng.normal(0, 20, size=(3000, 2)), axis=0)
    corners = rng.uniform(-500, 500, (50, 2))
    squares = [[(x, y), (x + 30, y), (x + 30, y + 30), (x, y + 30)] for x, y in corners]
    rep = check_plan(make_plan(xy), squares)
    polys = np.array([as_polygon(s) for s in squares], dtype=object)
    lines = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    inside = shapely.length(shapely.intersection(lines[:, None], polys[None, :]))  # brute force
    expected = {(int(k), int(j)) for k, j in zip(*np.nonzero(inside > 1e-2), strict=True)}
    found = {(v.k, v.obstacle) for v in rep.violations}
    assert len(expected) >= 20 and expected <= found
    assert all(v.depth > 0 for v in rep.violations)


def test_thesis_margin_keeps_any_chord_off_the_true_square():
    dt, v_max = 3.0, 20.0
    delta = thesis_margin(v_max, dt)
    assert delta == pytest.approx(30 * math.sqrt(2) / 2)
    assert corner_cutting_margin(v_max, dt, SQUARE) == pytest.approx(delta)
    m = delta * 1.001
    big = enlarge(SQUARE, m)
    assert len(big) == 4 and as_polygon(big).bounds == pytest.approx((-m, -m, 100 + m, 100 + m))
    # chords of length v_max*dt with both ends on the enlarged boundary around a corner
    L = v_max * dt
    paths = []
    c = 100 + delta * 1.001
    for ang in np.linspace(5, 85, 33):
        a = math.radians(ang)
        # ends on edge x = c and on edge y = c of the enlarged square's corner region
        bx = L * math.cos(a)
        by = L * math.sin(a)
        paths.append([(c, c - by), (c - bx, c)])
    rep = check_plan(make_plan(*paths), [SQUARE])
    assert rep.safe, rep.summary()
    # with 10% less margin the 45-degree chord reaches the true square
    c2 = 100 + delta * 0.9
    b = L / math.sqrt(2)
    assert not check_plan(make_plan([(c2, c2 - b), (c2 - b, c2)]), [SQUARE]).safe


def test_sharper_corner_needs_more_margin():
    triangle = [(0.0, 0.0), (100.0, 0.0), (50.0, 30.0)]
    assert corner_cutting_margin(20, 3, triangle) > thesis_margin(20, 3)
