from shapely.geometry import box

from planning.search.crossing import meets_obstacle

SQUARE = box(0.0, 0.0, 10.0, 10.0)


def test_a_line_through_an_obstacle_meets_it_and_one_beside_it_does_not():
    assert meets_obstacle([(-5.0, 5.0), (15.0, 5.0)], [SQUARE])
    assert not meets_obstacle([(-5.0, 12.0), (15.0, 12.0)], [SQUARE])


def test_touching_the_obstacle_counts_as_meeting_it():
    assert meets_obstacle([(-5.0, 10.0), (15.0, 10.0)], [SQUARE])


def test_the_margin_grows_the_obstacle_by_that_many_metres():
    passing = [(-5.0, 10.9), (15.0, 10.9)]
    assert not meets_obstacle(passing, [SQUARE])
    assert meets_obstacle(passing, [SQUARE], margin=1.0)
    assert not meets_obstacle(passing, [SQUARE], margin=0.8)


def test_a_polyline_is_checked_on_every_leg_not_only_at_its_points():
    around = [(-5.0, -5.0), (15.0, 15.0), (30.0, 15.0)]  # corners outside, first leg cuts through
    assert meets_obstacle(around, [SQUARE])


def test_a_single_point_or_no_obstacle_meets_nothing():
    assert not meets_obstacle([(5.0, 5.0)], [SQUARE])
    assert not meets_obstacle([(-5.0, 5.0), (15.0, 5.0)], [])


def test_any_of_several_obstacles_is_enough():
    far = box(100.0, 100.0, 110.0, 110.0)
    assert meets_obstacle([(95.0, 105.0), (120.0, 105.0)], [SQUARE, far])
