"""The time limit covers building the model too: a build the limit cuts short is no plan, with a
sentence saying how far it got, instead of minutes of building under a 5 s limit."""

from __future__ import annotations

from pathlib import Path

from gcs.read_and_plan import read_scenario
from planning.milp import solve

FIELD = Path(__file__).parents[2] / "scenarios" / "random_field_s1.toml"


class Ticking:
    """A clock that moves on by `step` seconds each time it is read."""

    def __init__(self, step: float) -> None:
        self.now, self.step = 0.0, step

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def test_a_build_past_the_time_limit_is_stopped_and_says_where():
    problem = read_scenario(FIELD).problem
    clock = Ticking(1.0)  # every reading of the clock costs a second: the build cannot finish
    plan = solve(problem, time_limit=3.0, clock=clock)
    assert plan.status == "no_solution"
    stopped = plan.extra["stopped"]
    assert "time limit ran out while the model was being built" in stopped and "binaries so far" in stopped
    assert clock.now < 20.0  # stopped within a few readings of the deadline, not after the build


def test_a_build_within_the_time_limit_is_not_stopped():
    problem = read_scenario(FIELD).problem
    plan = solve(problem, time_limit=30.0)
    assert plan.status in ("optimal", "feasible") and "stopped" not in plan.extra
