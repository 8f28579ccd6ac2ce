"""The take-off as the real ArduPlane flies it: the launch model's climb-out is never shorter than
the real one (so the plan's first turn comes no earlier than the plane's), the simulator's neither,
and a plan with an obstacle up the runway is flown clear of it, taking the vehicle's own heading.
"""

from __future__ import annotations

import json
import math

import pytest
from shapely.geometry import LineString, Polygon

from gcs.cli import main
from planning.problem import LaunchModel
from sitl import Sitl, SitlConfig
from tests.planning.test_launch import BASE
from tests.real.autopilots import arduplane
from tests.real.climb import fly_take_off

INSTANCE = 5
HOME = (63.43, 10.39, 0.0)  # as tests/planning/test_launch.py's scenarios
HEADING = 30.0
ALTITUDES = (20.0, 40.0, 60.0)


@pytest.fixture(scope="module", params=["arduplane", "sitl"])
def climb(request, tmp_path_factory):
    """One take-off to 60 m along 030 deg, on the real plane and on the simulator."""
    if request.param == "arduplane":
        with arduplane(INSTANCE, tmp_path_factory.mktemp("launch"), home=(*HOME, HEADING)) as v:
            return fly_take_off(v.connect_url, HOME, HEADING, ALTITUDES[-1])
    config = SitlConfig(listen="tcpin:127.0.0.1:0", home=HOME, heading_deg=HEADING, speedup=10.0,
                        boot_no_space_s=0.0)
    with Sitl(config) as sim:
        return fly_take_off(sim.connect_url, HOME, HEADING, ALTITUDES[-1])


def test_the_launch_model_climb_out_is_never_shorter_than_the_flown_one(climb):
    model = LaunchModel()
    for altitude in ALTITUDES:
        flown = climb.along_at(altitude)
        # never shorter: the plan's first turn is where the plane can turn, or later
        assert flown <= model.length(altitude), (altitude, flown)
        # and not so long that plans lose the room near the runway (measured within 25 m)
        assert flown >= 0.6 * model.length(altitude), (altitude, flown)
    assert climb.done_along <= model.length(ALTITUDES[-1])
    # straight along the launch heading, well inside the corridor the plan keeps clear
    assert climb.max_across() < model.lateral


def test_a_mast_up_the_runway_is_cleared_taking_off_along_the_vehicles_heading(tmp_path, capsys):
    # The mast stands 250-350 m up the runway (030 deg): a take-off to the mission's 100 m would
    # climb 333 m along it. No heading in the scenario: the plane's own is taken.
    h = math.radians(HEADING)
    fwd, right = (math.cos(h), math.sin(h)), (-math.sin(h), math.cos(h))

    def at(a: float, c: float) -> list[float]:
        return [round(a * fwd[0] + c * right[0], 1), round(a * fwd[1] + c * right[1], 1)]

    mast = [at(250, -60), at(350, -60), at(350, 60), at(250, 60)]
    goal = at(200, 700)
    path = tmp_path / "runway.toml"
    obstacle = f"[[obstacle]]\nname = \"mast\"\npolygon = {json.dumps(mast)}\n"
    # ArduPlane's L1 guidance overshoots the plan's first turn by up to about 35 m here (issue 16,
    # part 4: margins from measured tracking are not built yet), so the scenario gives the room.
    text = BASE.format(home_extra="", goal=json.dumps(goal), obstacles=obstacle, uav_extra="")
    path.write_text(text.replace("[planner]", "[planner]\nclearance = 20.0"), encoding="utf-8")
    log = tmp_path / "flight.jsonl"
    with arduplane(INSTANCE, tmp_path, home=(*HOME, HEADING)) as v:
        code = main(["fly", str(path), "--connect", v.connect_url, "--arm", "--timeout", "180",
                     "--log", str(log), "--state-dir", str(tmp_path / "s"),
                     "--out", str(tmp_path / "p.json")])
    out, err = capsys.readouterr()
    assert code == 0, err
    plan = json.loads((tmp_path / "p.json").read_text())
    (launch,) = plan["launch"]
    assert abs(launch["heading_deg"] - HEADING) < 3.0  # the vehicle's, as it reported it
    assert launch["altitude_m"] < 100.0 and "takes off along its vehicle's heading" in err
    events = [json.loads(line) for line in log.read_text().splitlines()]
    (flown,) = [e for e in events if e["type"] == "track"]
    track = [tuple(p) for p in flown["points"]]
    assert len(track) > 20
    shape = Polygon(mast)
    assert LineString(track).distance(shape) > 0.0, "the flown track entered the mast"
