"""Which vehicle flies which UAV: several UAVs may share a link only under different sysids."""

import pytest

from gcs.flight import FlightError
from gcs.pipeline import select_targets
from planning.scenario_spec import parse_scenario

HEAD = """
[home]
lat = 63.4
lon = 10.4
"""


def uavs(*tables: str):
    text = HEAD + "".join(f"[[uav]]\nstart = [{30.0 * i}, 0.0, 0.0, 0.0]\ngoal = [{30.0 * i}, 300.0]\n{t}\n"
                          for i, t in enumerate(tables))
    return parse_scenario(text, "s.toml")


def test_one_link_with_a_sysid_each_flies_both():
    scenario = uavs('name = "a"\nsysid = 1', 'name = "b"\nsysid = 2')
    targets = select_targets(scenario, "udpin:0.0.0.0:14550", None)
    assert [(t.index, t.name, t.connect, t.sysid) for t in targets] == [
        (0, "a", "udpin:0.0.0.0:14550", 1), (1, "b", "udpin:0.0.0.0:14550", 2)]


def test_uavs_sharing_a_vehicle_are_refused_unless_one_is_picked():
    scenario = uavs('name = "a"', 'name = "b"\nconnect = "tcp:127.0.0.1:5770"', 'name = "c"')
    with pytest.raises(FlightError, match=r"3 UAVs \(a, b, c\) and a, c would all go to one vehicle "
                                          r"\(tcp:127.0.0.1:5760\)"):
        select_targets(scenario, "tcp:127.0.0.1:5760", None)
    (c,) = select_targets(scenario, "tcp:127.0.0.1:5760", "c")
    assert (c.index, c.name, c.connect) == (2, "c", "tcp:127.0.0.1:5760")
    (b,) = select_targets(scenario, "tcp:127.0.0.1:5760", "b")  # its own vehicle before --connect
    assert (b.index, b.connect) == (1, "tcp:127.0.0.1:5770")


def test_a_picked_uav_needs_a_vehicle_only_for_itself():
    scenario = uavs('name = "a"', 'name = "b"\nconnect = "tcp:127.0.0.1:5770"', 'name = "c"')
    assert [t.name for t in select_targets(scenario, None, "b")] == ["b"]
    with pytest.raises(FlightError, match=r"uav\[2\] \('c'\) has no vehicle to fly it"):
        select_targets(scenario, None, "c")
