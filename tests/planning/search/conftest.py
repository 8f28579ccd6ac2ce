import pytest

from planning.problem import Problem, Uav, Vehicle
from planning.site import Home


def make_problem(*bases: tuple[float, float], f_max: float = 15.0, **planner) -> Problem:
    from planning.problem import PlannerSettings

    uavs = tuple(Uav(name=f"uav{i + 1}", start=(b[0], b[1], 0.0, 0.0), base=b) for i, b in enumerate(bases))
    return Problem(home=Home(lat=67.28, lon=14.40, alt=0.0), vehicle=Vehicle(f_max=f_max),
                   planner=PlannerSettings(**planner), uavs=uavs)


@pytest.fixture
def one_uav() -> Problem:
    return make_problem((0.0, 0.0))


@pytest.fixture
def two_uavs() -> Problem:
    return make_problem((0.0, 0.0), (400.0, 0.0))
