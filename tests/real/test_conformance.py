"""sitl/ against the real autopilot: one scripted conversation (sitl/conformance.py) on both.

Every answer must agree, except those listed in sitl.conformance.KEPT with their reason. A fix to
sitl/ that makes a kept entry agree fails this test too, so the table is kept true both ways.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from sitl import Sitl, SitlConfig
from sitl.conformance import KEPT, converse, differences
from tests.real.autopilots import HOME, arduplane, px4

INSTANCE = 8  # ports of its own (see tests/real/conftest.py)


def _where_it_stands(url: str) -> tuple[float, float, float]:
    """The vehicle's own position (lat, lon, alt AMSL): PX4 SIH boots where its build says.
    Waiting for it also lets the estimator settle: until then PX4's heartbeat says UNINIT, and
    on a loaded machine it can still say so a while after the first position fix."""
    link = mavutil.mavlink_connection(url, source_system=246)
    try:
        end = time.monotonic() + 60.0
        where, ready = None, False
        while time.monotonic() < end and (where is None or not ready):
            msg = link.recv_match(type=["GLOBAL_POSITION_INT", "HEARTBEAT"], blocking=True, timeout=1.0)
            if msg is None:
                continue
            if msg.get_type() == "HEARTBEAT":
                if msg.autopilot != mavutil.mavlink.MAV_AUTOPILOT_INVALID:
                    ready = msg.system_status != mavutil.mavlink.MAV_STATE_UNINIT
            elif (msg.lat, msg.lon) != (0, 0):
                where = (msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
        if where is None or not ready:
            raise TimeoutError(f"no position from {url}, or its heartbeat still says UNINIT")
        return where
    finally:
        link.close()


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_sitl_answers_the_scripted_conversation_as_the_real_autopilot_does(tmp_path, autopilot):
    if autopilot == "ardupilot":
        with arduplane(INSTANCE, tmp_path) as vehicle:
            _where_it_stands(vehicle.connect_url)  # its estimator has settled, as PX4's below
            home = HOME[:3]
            real = converse(vehicle.connect_url, autopilot, home)
    else:
        with px4(INSTANCE, tmp_path) as vehicle:
            home = _where_it_stands(vehicle.connect_url)
            real = converse(vehicle.connect_url, autopilot, home)
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", autopilot=autopilot, home=home,
                         boot_no_space_s=0)) as sim:
        ours = converse(sim.connect_url, autopilot, home)

    found = {(step, key): (r, o) for step, key, r, o in differences(real, ours)}
    kept = {(step, key) for ap, step, key in KEPT if ap == autopilot}
    unexplained = {k: v for k, v in found.items() if k not in kept}
    assert unexplained == {}, f"sitl/ answers differently from real {autopilot} (real, sitl): {unexplained}"
    assert kept <= set(found), f"KEPT lists differences that are gone: {kept - set(found)}"
    # The script must have reached its end on the real vehicle, or there was little to compare.
    assert real["clear_all"]["ack"] == 0 and real["arm"]["armed_eventually"], real
