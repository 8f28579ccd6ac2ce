"""Contacts a sensor reports before the flight are planned round from the start."""

from __future__ import annotations

from gcs.contacts import Contact, square
from gcs.vehicle_starts import with_sighted
from planning.problem import Obstacle, Problem, Uav
from planning.site import Home


def test_contacts_seen_from_the_start_become_obstacles_and_known_ones_are_not_doubled():
    known = Obstacle(polygon=square((300.0, 0.0), 40.0))
    problem = Problem(home=Home(lat=63.43, lon=10.39, alt=0.0), obstacles=(known,),
                      uavs=(Uav(name="u", start=(0.0, 0.0, 20.0, 0.0), goal=(900.0, 0.0)),))
    asked: list[tuple[float, float]] = []

    def sighted(at):
        asked.append(at)
        return [Contact(id="radar:0", x=301.0, y=2.0, t=0.0, source="radar", half_size=40.0),  # the known one
                Contact(id="radar:1", x=600.0, y=50.0, t=0.0, source="radar", half_size=30.0)]

    said: list[str] = []
    out = with_sighted(problem, [(0.0, 0.0), (10.0, 0.0)], sighted, said.append)
    assert asked == [(0.0, 0.0), (10.0, 0.0)]
    assert len(out.obstacles) == 2 and out.obstacles[0] == known
    added = out.obstacles[1]
    assert added.known and added.name == "contact radar:1"
    assert added.shape.bounds == (570.0, 20.0, 630.0, 80.0)
    assert said == ["1 contact(s) seen before the flight (radar:1) are planned round as obstacles"]
    assert with_sighted(problem, [(0.0, 0.0)], lambda _at: [], None) is problem
