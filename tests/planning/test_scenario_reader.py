import pytest

from planning.scenario_reader import ScenarioError, load_scenario_tables, problem_from_tables
from planning.scenario_spec import parse_scenario

BASE = """
[home]
lat = 67.28
lon = 14.40
alt = 0.0
[vehicle]
mass = 2.8
[planner]
dt = 3.0
horizon = 60.0
cost = "fuel"
[[uav]]
name = "uav1"
start = [0.0, 0.0, 4.0, 4.0]
goal = [300.0, 0.0]
[[waypoint]]
at = [150.0, 50.0]
[[obstacle]]
at = [100.0, 100.0]
half_size = 20.0
"""


def _problem(text: str, source: str = "<scenario>"):
    return parse_scenario(text, source).problem


def test_base_scenario_loads_with_thesis_defaults():
    p = _problem(BASE)
    assert p.vehicle.v_max == 20.0 and p.vehicle.f_max == 1.5 and p.vehicle.polygon_sides == 10
    assert p.uavs[0].goal == (300.0, 0.0)
    assert p.obstacles[0].polygon[0] == (80.0, 80.0)
    assert p.planner.horizon == 60.0


def test_lat_lon_is_converted_to_local_north_east():
    p = _problem(BASE.replace("at = [150.0, 50.0]", "lat_lon = [67.281, 14.40]"))
    x, y = p.waypoints[0].at
    assert x == pytest.approx(111.6, abs=1.0)  # 0.001 deg of latitude is ~111.6 m north at 67 deg
    assert abs(y) < 0.5


@pytest.mark.parametrize("old,new,expected", [
    ("half_size = 20.0", "half_size = -1.0", "obstacle[0].half_size: must be a positive number"),
    ("half_size = 20.0", 'half_size = "big"', "obstacle[0].half_size: must be a number"),
    ("mass = 2.8", "mass = 0", "vehicle.mass: must be a positive number"),
    ("mass = 2.8", "masss = 2.8", "vehicle.masss: unknown key"),
    ('cost = "fuel"', 'cost = "speed"', "planner.cost: must be one of"),
    ("start = [0.0, 0.0, 4.0, 4.0]", "start = [0.0, 0.0]", "uav[0].start: must be a list of 4 numbers"),
    ('name = "uav1"\n', 'name = "uav1"\ncolour = 1\n', "uav[0].colour: unknown key"),
    ("at = [150.0, 50.0]", "tolerance = 3.0", "waypoint[0].at: missing"),
    ("start = [0.0, 0.0, 4.0, 4.0]", "start = [100.0, 100.0, 0.0, 0.0]",
     "uav[0].start: lies inside obstacle[0]"),
    ("at = [100.0, 100.0]\nhalf_size = 20.0", "polygon = [[0, 0], [10, 10], [10, 0], [0, 10]]",
     "obstacle[0].polygon: must be a simple polygon"),
    ("lat = 67.28", "lat = 97.28", "home.lat: must be between"),
])
def test_bad_fields_are_named(old, new, expected):
    assert old in BASE
    with pytest.raises(ScenarioError) as err:
        _problem(BASE.replace(old, new, 1), "s.toml")
    assert expected in str(err.value)
    assert str(err.value).startswith("s.toml:")


def test_error_gives_the_line_of_the_field():
    text = BASE.replace("half_size = 20.0", "half_size = -1.0")
    line = text.splitlines().index("half_size = -1.0") + 1
    with pytest.raises(ScenarioError, match=rf"^s.toml:{line}: "):
        _problem(text, "s.toml")


def test_missing_tables_and_syntax_errors_are_reported():
    with pytest.raises(ScenarioError, match="home: missing table"):
        _problem(BASE.replace("[home]\nlat = 67.28\nlon = 14.40\nalt = 0.0\n", ""))
    with pytest.raises(ScenarioError, match="not valid TOML"):
        _problem("[home\nlat=1")
    with pytest.raises(ScenarioError, match="bogus: unknown table"):
        _problem(BASE + "\n[bogus]\nx = 1\n")
    with pytest.raises(ScenarioError, match=r"^s\.toml:1: home: must be a table \[home\]"):
        _problem("home = 3\n" + BASE.replace("[home]\nlat = 67.28\nlon = 14.40\nalt = 0.0\n", ""), "s.toml")


def test_search_table_and_base_are_accepted_and_tables_are_reusable():
    text = BASE.replace('goal = [300.0, 0.0]', 'base = [0.0, 0.0]') + '\n[search]\npattern = "spiral"\n'
    tables = load_scenario_tables(text)
    assert tables["search"]["pattern"] == "spiral"
    p = problem_from_tables(tables)
    assert p.uavs[0].base == (0.0, 0.0)


def test_obstacle_polygon_in_lat_lon_becomes_local_corners():
    corners = "polygon_lat_lon = [[67.2809, 14.4019], [67.2809, 14.4030], [67.2815, 14.4030]]"
    p = _problem(BASE.replace("at = [100.0, 100.0]\nhalf_size = 20.0", corners))
    xs, ys = zip(*p.obstacles[0].polygon, strict=True)
    assert min(xs) == pytest.approx(100.4, abs=1.0) and max(xs) == pytest.approx(167.4, abs=1.0)
    # 0.001 deg of longitude is ~43 m east at 67.28 deg
    assert min(ys) == pytest.approx(81.7, abs=1.5) and max(ys) == pytest.approx(129.0, abs=1.5)
    bad = BASE.replace("at = [100.0, 100.0]\nhalf_size = 20.0",
                       "polygon_lat_lon = [[67.28, 14.40], [95.0, 1.0], [1, 2]]")
    with pytest.raises(ScenarioError, match=r"obstacle\[0\]\.polygon_lat_lon: latitude must be in"):
        _problem(bad)


def test_two_uavs_starting_inside_their_separation_are_refused_naming_both():
    from planning.choose import plan
    from planning.problem import ProblemError

    second = '[[uav]]\nname = "uav2"\nstart = [5.0, 3.0, 4.0, 4.0]\ngoal = [300.0, 100.0]\n'
    with pytest.raises(ProblemError) as err:
        plan(_problem(BASE + second), time_limit=5.0)
    message = str(err.value)
    assert message.startswith("uav[1].start") and "'uav1' (uav[0])" in message
    assert "separation of 20 m" in message
    # 25 m apart along east is outside the separation (per axis): planned
    far = plan(_problem(BASE + second.replace("[5.0, 3.0,", "[5.0, 25.0,")), time_limit=3.0)
    assert len(far.uavs) == 2
