"""The speed and bank limits gcs reads from each real autopilot by name, and the simulator answering
the same names with its own airframe."""

from __future__ import annotations

from gcs.flight.vehicle_limits import VehicleLimits, read_limits, read_param
from gcs.link import open_link
from sitl import Sitl, SitlConfig
from sitl.autopilot import NAVL1_PERIOD


def limits_of(url: str, sysid: int | None = None) -> tuple[str, VehicleLimits]:
    link = open_link(url, timeout_s=10.0, sysid=sysid)
    try:
        v = link.vehicle
        assert v is not None

        def read(name: str) -> float | None:
            return read_param(link.send, link.recv, link.clock, (v.sysid, v.compid), name, tries=5)

        return v.autopilot, read_limits(read, v.autopilot)
    finally:
        link.close()


def test_each_autopilot_answers_its_speed_and_bank_limits(vehicle):
    autopilot, limits = limits_of(vehicle.connect_url, vehicle.sysid)
    assert autopilot == vehicle.autopilot
    if autopilot == "ardupilot":  # as ArduPilot's plane.parm sets them
        assert limits == VehicleLimits(cruise=22.0, v_min=10.0, v_max=30.0, bank_deg=65.0, l1_period=15.0)
    else:
        assert None not in (limits.cruise, limits.v_min, limits.v_max, limits.bank_deg), limits
        assert limits.v_min < limits.cruise < limits.v_max and 0 < limits.bank_deg < 90
    # the simulator answers the same names, with its airframe's values
    sim_autopilot = "px4" if autopilot == "px4" else "ardupilot"
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=sim_autopilot, boot_no_space_s=0.0)) as sim:
        _, simulated = limits_of(sim.connect_url)
    af = sim.vehicle.airframe
    assert simulated == VehicleLimits(cruise=af.cruise_airspeed, v_min=af.min_airspeed, v_max=af.max_airspeed,
                                      bank_deg=af.max_bank_deg,
                                      l1_period=NAVL1_PERIOD if sim_autopilot == "ardupilot" else None)
