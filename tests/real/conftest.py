"""The real-autopilot tier: fixtures that start ArduPlane and PX4 SITL (see tests/real/autopilots.py).

One vehicle of each kind serves the transfer tests of a module; flights get their own. Instance
numbers keep their ports apart, so two test runs on one machine would still collide: run one.
"""

from collections.abc import Iterator

import pytest

from tests.real.autopilots import RealAutopilot, arduplane, px4


@pytest.fixture(scope="module")
def ardu(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RealAutopilot]:
    with arduplane(1, tmp_path_factory.mktemp("ardu")) as vehicle:
        yield vehicle


@pytest.fixture(scope="module")
def px4_vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RealAutopilot]:
    with px4(1, tmp_path_factory.mktemp("px4")) as vehicle:
        yield vehicle


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def vehicle(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
            ) -> Iterator[RealAutopilot]:
    """Each test that takes `vehicle` runs once on ArduPlane and once on PX4."""
    start = arduplane if request.param == "ardupilot" else px4
    with start(2, tmp_path_factory.mktemp(request.param)) as v:
        yield v
