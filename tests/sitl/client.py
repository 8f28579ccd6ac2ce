"""A plain pymavlink client for the simulator's system tests (nothing from gcs/)."""

from __future__ import annotations

from pymavlink import mavutil

from missions.items import RawItem

LAT, LON = 672800000, 144000000


def connect(url: str, sysid: int = 255, compid: int = 190, timeout: float = 5.0):
    conn = mavutil.mavlink_connection(
        url, source_system=sysid, source_component=compid, dialect="ardupilotmega", autoreconnect=False
    )
    if url.startswith("udpout"):
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # a udpin endpoint learns where we are from our first packet
    hb = conn.wait_heartbeat(timeout=timeout)
    assert hb is not None, f"no HEARTBEAT from {url} within {timeout} s"
    conn.target_system, conn.target_component = hb.get_srcSystem(), hb.get_srcComponent()
    return conn


def mission(n: int, z: float = 60.0) -> list[RawItem]:
    home = RawItem(seq=0, frame=0, command=16, x=LAT, y=LON, z=0.0)
    return [home] + [
        RawItem(seq=i, frame=6, command=16, x=LAT + 2000 * i, y=LON + 500 * (i % 2), z=z) for i in range(1, n)
    ]


def upload(conn, items: list[RawItem], mission_type: int = 0, timeout: float = 3.0) -> int:
    """Serve the vehicle's requests until its MISSION_ACK; returns the ack's result."""
    conn.mav.mission_count_send(conn.target_system, conn.target_component, len(items), mission_type)
    while True:
        msg = conn.recv_match(
            type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=timeout
        )
        assert msg is not None, "vehicle stopped asking for items"
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        send_item(conn, items[msg.seq], mission_type)


def download(conn, mission_type: int = 0, timeout: float = 3.0) -> list:
    conn.mav.mission_request_list_send(conn.target_system, conn.target_component, mission_type)
    count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=timeout)
    assert count is not None
    out = []
    for seq in range(count.count):
        conn.mav.mission_request_int_send(conn.target_system, conn.target_component, seq, mission_type)
        item = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=timeout)
        assert item is not None and item.seq == seq
        out.append(item)
    return out


def command(conn, cmd: int, *params: float, timeout: float = 3.0):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(conn.target_system, conn.target_component, cmd, 0, *p)
    ack = conn.recv_match(
        type="COMMAND_ACK", blocking=True, timeout=timeout, condition=f"COMMAND_ACK.command=={cmd}"
    )
    assert ack is not None, f"no COMMAND_ACK for {cmd}"
    return ack


def upload_retrying(conn, items: list[RawItem], resend_s: float = 0.15, timeout: float = 20.0) -> int:
    """Like upload(), but re-sends the count or last item when the vehicle goes quiet (a lossy link)."""
    import time

    deadline = time.monotonic() + timeout
    last = None
    conn.mav.mission_count_send(conn.target_system, conn.target_component, len(items), 0)
    while time.monotonic() < deadline:
        msg = conn.recv_match(
            type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=resend_s
        )
        if msg is None:
            if last is None:
                conn.mav.mission_count_send(conn.target_system, conn.target_component, len(items), 0)
            else:
                send_item(conn, last)
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == 13:  # INVALID_SEQUENCE: a duplicate arrived; the transfer goes on
                continue
            return msg.type
        last = items[msg.seq]
        send_item(conn, last)
    raise AssertionError("upload did not finish")


def send_item(conn, it: RawItem, mission_type: int | None = None) -> None:
    conn.mav.mission_item_int_send(
        conn.target_system,
        conn.target_component,
        it.seq,
        it.frame,
        it.command,
        0,
        1,
        it.param1,
        it.param2,
        it.param3,
        it.param4,
        it.x,
        it.y,
        it.z,
        it.mission_type if mission_type is None else mission_type,
    )
