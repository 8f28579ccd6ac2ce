"""The vehicle's own limits, read by parameter name, fit the planner's vehicle or refuse it."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.flight.vehicle_limits import LimitsError, VehicleLimits, fit_to_vehicle, read_limits, read_param
from planning.problem import Problem, Uav, Vehicle
from planning.site import Home


def problem(**vehicle) -> Problem:
    return Problem(home=Home(lat=63.43, lon=10.39, alt=0.0), vehicle=Vehicle(**vehicle),
                   uavs=(Uav(name="u", start=(0.0, 0.0, 0.0, 0.0), goal=(0.0, 500.0)),))


def test_older_arduplane_names_and_their_units_are_read_when_the_new_ones_are_missing():
    values = {"TRIM_ARSPD_CM": 1800.0, "ARSPD_FBW_MIN": 9.0, "ARSPD_FBW_MAX": 25.0, "LIM_ROLL_CD": 4500.0}
    asked = []

    def read(name):
        asked.append(name)
        return values.get(name)

    limits = read_limits(read, "ardupilot")
    assert limits == VehicleLimits(cruise=18.0, v_min=9.0, v_max=25.0, bank_deg=45.0)
    assert asked[0] == "AIRSPEED_CRUISE" and "TRIM_ARSPD_CM" in asked
    px4 = read_limits({"FW_AIRSPD_TRIM": 15.0, "FW_AIRSPD_MIN": 10.0, "FW_AIRSPD_MAX": 20.0,
                       "FW_R_LIM": 50.0}.get, "px4")
    assert px4 == VehicleLimits(cruise=15.0, v_min=10.0, v_max=20.0, bank_deg=50.0)


def test_read_param_asks_again_and_passes_other_messages_on():
    now = [0.0]
    sent, seen = [], []
    answers = [None] * 6 + [mav.MAVLink_heartbeat_message(1, 3, 0, 0, 3, 3),
                            mav.MAVLink_param_value_message(b"AIRSPEED_MIN", 10.0, 9, 900, 3)]

    def recv(timeout):
        now[0] += timeout
        return answers.pop(0) if answers else None

    value = read_param(sent.append, recv, lambda: now[0], (1, 1), "AIRSPEED_MIN", on_message=seen.append)
    assert value == 10.0 and len(sent) == 2  # the first request went unanswered within 0.5 s
    assert [m.get_type() for m in seen] == ["HEARTBEAT"]
    assert read_param(sent.append, lambda t: now.__setitem__(0, now[0] + t), lambda: now[0], (1, 1),
                      "NOPE", tries=3) is None
    assert len(sent) == 5


def test_the_planner_is_fitted_into_the_vehicles_range_and_bank_with_a_note_each():
    fitted = fit_to_vehicle(problem(v_min=5.0, v_max=40.0, f_max=60.0, mass=2.8),
                            VehicleLimits(cruise=22.0, v_min=10.0, v_max=30.0, bank_deg=45.0), "u")
    v = fitted.problem.vehicle
    assert (v.v_min, v.v_max) == (10.0, 30.0)
    assert math.degrees(math.atan(v.f_max / v.mass / 9.80665)) == pytest.approx(45.0)
    assert len(fitted.notes) == 3 and "raised to it" in fitted.notes[0] and "lowered to" in fitted.notes[2]
    same = problem(v_min=12.0, v_max=20.0, f_max=10.0)
    assert fit_to_vehicle(same, VehicleLimits(v_min=10.0, v_max=30.0, bank_deg=65.0), "u").problem is same


def test_a_scenario_slower_than_the_vehicle_can_fly_is_refused():
    with pytest.raises(LimitsError, match=r"plans 5 to 8 m/s, but the vehicle flies 10 to 30 m/s"):
        fit_to_vehicle(problem(v_min=5.0, v_max=8.0), VehicleLimits(v_min=10.0, v_max=30.0), "u")


def test_the_l1_period_and_bank_limit_make_the_tracking_models_tuning():
    from gcs.flight.as_flown_check import guidance_of
    from planning.tracking import ARDUPLANE_PERIOD_SCALE

    values = {"AIRSPEED_CRUISE": 22.0, "ROLL_LIMIT_DEG": 45.0, "NAVL1_PERIOD": 18.0}
    limits = read_limits(values.get, "ardupilot")
    assert limits.l1_period == 18.0

    class Port:
        pass

    port = Port()
    port.limits = limits
    g = guidance_of(port)
    assert g.period_s == 18.0 * ARDUPLANE_PERIOD_SCALE and g.roll_limit_deg == 45.0
    port.limits = None  # nothing read: ArduPlane's defaults
    assert guidance_of(port).period_s == 15.0 * ARDUPLANE_PERIOD_SCALE
