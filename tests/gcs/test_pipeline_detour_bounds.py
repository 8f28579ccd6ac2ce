"""The detour rung keeps to the operating area: it is the vehicle's inclusion fence now."""

import pytest

from gcs.flight import ReplanFailed
from gcs.flight.replanners import DetourPlanner
from planning.problem import PlannerSettings, Problem, Uav, Vehicle
from planning.site import Bounds, Home

CONTACT = ((-60.0, 180.0), (60.0, 180.0), (60.0, 240.0), (-60.0, 240.0))


def problem(bounds: Bounds | None) -> Problem:
    return Problem(home=Home(lat=63.4, lon=10.4, alt=0.0), vehicle=Vehicle(v_min=10.0, f_max=8.0),
                   planner=PlannerSettings(dt=3.0), bounds=bounds,
                   uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 12.0), goal=(0.0, 400.0)),))


def test_a_detour_inside_the_bounds_is_flown():
    bounds = Bounds(x_min=-300, y_min=-100, x_max=300, y_max=500)
    plan = DetourPlanner(problem(bounds), 0)((0.0, 100.0, 0.0, 12.0), [CONTACT])
    samples = plan.uavs[0].samples
    assert max(abs(s.x) for s in samples) >= 60.0 - 1e-6  # round the contact's corner
    assert all(bounds.contains((s.x, s.y)) for s in samples)


def test_a_detour_leaving_the_bounds_is_refused_not_flown_into_the_fence():
    free = DetourPlanner(problem(None), 0)((0.0, 100.0, 0.0, 12.0), [CONTACT])
    widest = max(abs(s.x) for s in free.uavs[0].samples)
    tight = Bounds(x_min=-(widest - 5.0), y_min=-100, x_max=widest - 5.0, y_max=500)
    with pytest.raises(ReplanFailed, match="leaves the operating area"):
        DetourPlanner(problem(tight), 0)((0.0, 100.0, 0.0, 12.0), [CONTACT])
