"""Cross-check with pymavlink's own mavwp loader: a QGC WPL 110 file uploaded with legacy MISSION_ITEMs."""

from __future__ import annotations

import pytest
from pymavlink import mavutil, mavwp

from sitl import Sitl, SitlConfig
from tests.sitl.client import connect, download

M = mavutil.mavlink
WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t67.280000\t14.400000\t12.000000\t1
1\t0\t3\t22\t15\t0\t0\t0\t0\t0\t40.000000\t1
2\t0\t3\t16\t0\t25.6\t0\t0\t67.285000\t14.401000\t60.000000\t1
3\t0\t3\t178\t0\t18\t-1\t0\t0\t0\t0\t1
4\t0\t3\t19\t30\t0\t80\t0\t67.286000\t14.405000\t60.000000\t1
5\t0\t3\t21\t0\t0\t0\t0\t67.280100\t14.400100\t0.000000\t1
"""


def test_mavwp_file_upload_reads_back_as_ardupilot_stores_it(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text(WPL)
    loader = mavwp.MAVWPLoader(target_system=1, target_component=1)
    assert loader.load(str(path)) == 6
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", boot_no_space_s=0.0, home=(67.28, 14.40, 12.0))) as sim:
        conn = connect(sim.connect_url)
        conn.mav.mission_count_send(1, 1, loader.count(), 0)
        while True:
            msg = conn.recv_match(type=["MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=3)
            assert msg is not None
            if msg.get_type() == "MISSION_ACK":
                assert msg.type == M.MAV_MISSION_ACCEPTED
                break
            conn.mav.send(loader.wp(msg.seq))
        got = download(conn)
    assert [g.command for g in got] == [16, 22, 16, 178, 19, 21]
    assert got[2].frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT and got[2].param2 == 25.0  # whole metres
    assert abs(got[2].x - 672850000) <= 64 and abs(got[2].y - 144010000) <= 64  # float32 degrees * 1e7
    assert (got[3].param1, got[3].param2, got[3].param3, got[3].frame) == (0.0, 18.0, -1.0, 0)
    assert (got[4].param1, got[4].param3) == (30.0, 1.0)  # loiter time kept, radius dropped (direction only)
    assert got[1].param1 == 15.0 and got[1].z == pytest.approx(40.0)
