from planning.plan import Home, Plan, PlannedObstacle, Sample, UavPath, Visit


def test_plan_json_round_trip_keeps_every_field_and_extras():
    plan = Plan(
        status="optimal", objective=1.5, bound=1.5, mip_gap=0.0, solve_time_s=0.2, dt=3.0,
        home=Home(lat=67.28, lon=14.4, alt=0.0), altitude=100.0,
        uavs=(UavPath(name="uav1", samples=(Sample(t=0, x=0, y=0, vx=4, vy=4),
                                            Sample(t=3, x=12, y=12, vx=4, vy=4, fx=0.1)),
                      visits=(Visit(waypoint=0, index=1),), arrival_index=1),),
        obstacles=(PlannedObstacle(polygon=((0, 0), (1, 0), (1, 1)),
                                   planned_polygon=((0, 0), (2, 0), (2, 2))),),
        safe=True, extra={"coverage": {"fraction": 0.99}},
    )
    back = Plan.from_json(plan.to_json())
    assert back == plan
    assert plan.to_dict()["coverage"] == {"fraction": 0.99}
