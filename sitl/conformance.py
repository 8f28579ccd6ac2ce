"""One scripted MAVLink conversation, run against this simulator and against a real autopilot.

`converse(url, autopilot, home)` talks to a freshly booted vehicle with pymavlink alone (nothing
from gcs/, so neither side's bugs are shared) and returns the answers as {step: {key: value}}:
ACK codes, read-backs, what home looks like, MISSION_CURRENT, COMMAND_ACK, mode numbers, arming
refusals, what CLEAR_ALL leaves. `differences(real, ours)` lists where the two disagree.

Every difference between sitl/ and the real autopilot is either fixed here or listed in `KEPT`
with the reason; tests/real/test_conformance.py runs the script on both and checks that the
differences are exactly the listed ones, so the table cannot go stale in either direction.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil

mav = mavutil.mavlink
Answers = dict[str, dict[str, Any]]

ACCEPTED = 0
ARDUPLANE_AUTO, PX4_AUTO_MISSION = 10, (4 << 16) | (4 << 24)
AUTO_MODE = {"ardupilot": ARDUPLANE_AUTO, "px4": PX4_AUTO_MISSION}
UNSUPPORTED_COMMAND = {"ardupilot": 176, "px4": 18}  # DO_SET_MODE / NAV_LOITER_TURNS in a mission
MISSION_TYPES = (0, 1, 2)
HOME_SETTLE_S = 1.5  # ArduPlane writes home back about 1 s after CLEAR_ALL

# (autopilot, step, key) -> why sitl/ answers differently and that is kept. Empty since every
# difference found was fixed; PX4's heartbeat is UNINIT (0) until its estimator settles, so the
# conversation starts once the vehicle reports a position (tests/real/test_conformance.py).
KEPT: dict[tuple[str, str, str], str] = {}


def _recv(link: Any, types: list[str], timeout_s: float = 3.0,
          accept: Callable[[Any], bool] = lambda _m: True) -> Any | None:
    end = time.monotonic() + timeout_s
    while (left := end - time.monotonic()) > 0:
        msg = link.recv_match(type=types, blocking=True, timeout=left)
        if msg is not None and msg.get_srcSystem() == link.target_system and accept(msg):
            return msg
    return None


def _items(autopilot: str, home: tuple[float, float, float]) -> list[tuple]:
    """(frame, command, p1, p2, p3, p4, lat7, lon7, z) of a small mission in the autopilot's layout."""
    lat7, lon7 = round(home[0] * 1e7), round(home[1] * 1e7)
    body = [
        (3, 22, 15.0, 0.0, 0.0, 0.0, lat7, lon7, 40.0),
        (3, 16, 0.0, 5.0, 0.0, 0.0, lat7 + 9000, lon7, 80.25),
        (2, 178, 0.0, 18.0, -1.0, 0.0, 0, 0, 0.0),
        (3, 16, 0.0, 5.0, 0.0, 0.0, lat7 + 9000, lon7 + 12000, 100.0),
        # PX4 rejects a fixed-wing mission without a landing (MISSION_CURRENT says NO_MISSION)
        (2, 189, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0),
        (3, 16, 0.0, 0.0, 0.0, 0.0, lat7 - 60000, lon7, 30.0),
        (3, 21, 0.0, 0.0, 0.0, 0.0, lat7 - 6000, lon7, 0.0),
    ]
    if autopilot == "ardupilot":
        body.insert(0, (0, 16, 0.0, 0.0, 0.0, 0.0, lat7, lon7, 0.0))
    return body


class Conversation:
    def __init__(self, url: str, autopilot: str, home: tuple[float, float, float]) -> None:
        self.link = mavutil.mavlink_connection(url, source_system=247, source_component=190)
        self.autopilot, self.home = autopilot, home
        self.requests: set[str] = set()

    def pause(self, seconds: float) -> None:
        """Wait while reading: a socket left unread overflows on PX4's stream and drops the reply
        to whatever is asked next."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.link.recv_match(blocking=True, timeout=left)

    def close(self) -> None:
        self.link.close()

    @property
    def target(self) -> tuple[int, int]:
        return self.link.target_system, self.link.target_component

    # -- mission protocol ------------------------------------------------------------------------
    def upload(self, items: list[tuple], mission_type: int = 0) -> int | None:
        """Send `items`; the final MISSION_ACK type (None: no ACK)."""
        self.link.mav.mission_count_send(*self.target, len(items), mission_type)
        while True:
            msg = _recv(self.link, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                        accept=lambda m: getattr(m, "mission_type", 0) == mission_type)
            if msg is None:
                return None
            if msg.get_type() == "MISSION_ACK":
                return msg.type
            self.requests.add(msg.get_type())
            if msg.seq >= len(items):
                continue
            frame, command, p1, p2, p3, p4, x, y, z = items[msg.seq]
            self.link.mav.mission_item_int_send(*self.target, msg.seq, frame, command, 0, 1,
                                                p1, p2, p3, p4, x, y, z, mission_type)

    def download(self, mission_type: int = 0) -> list[Any] | None:
        self.link.mav.mission_request_list_send(*self.target, mission_type)
        count = _recv(self.link, ["MISSION_COUNT"], accept=lambda m: m.mission_type == mission_type)
        if count is None:
            return None
        out = []
        for seq in range(count.count):
            self.link.mav.mission_request_int_send(*self.target, seq, mission_type)
            item = _recv(self.link, ["MISSION_ITEM_INT"], accept=lambda m, s=seq: m.seq == s)
            if item is None:
                return None
            out.append(item)
        self.link.mav.mission_ack_send(*self.target, ACCEPTED, mission_type)
        return out

    def settled_download(self, mission_type: int, want: int) -> list[Any] | None:
        """A download that reads again for a moment while the count is not yet `want` (PX4 answers
        with its previous list for a few ms after an upload; its CRC would tell, pymavlink hides it)."""
        for _ in range(10):
            got = self.download(mission_type)
            if got is not None and len(got) == want:
                return got
        return got

    # -- commands ------------------------------------------------------------------------------
    def command(self, command: int, *params: float) -> int | None:
        p = (list(params) + [0.0] * 7)[:7]
        self.link.mav.command_long_send(*self.target, command, 0, *p)
        ack = _recv(self.link, ["COMMAND_ACK"], accept=lambda m: m.command == command)
        return None if ack is None else ack.result

    def mode_after(self, wanted: int, heartbeats: int = 4) -> int | None:
        """The custom_mode the vehicle reports: `wanted` as soon as seen, else its last report."""
        last = None
        for _ in range(heartbeats):
            hb = self.heartbeat()
            if hb is not None:
                last = hb.custom_mode
                if last == wanted:
                    break
        return last

    def heartbeat(self) -> Any | None:
        return _recv(self.link, ["HEARTBEAT"], accept=lambda m: m.autopilot != mav.MAV_AUTOPILOT_INVALID)


def _item_answer(item: Any) -> dict[str, Any]:
    return {"frame": item.frame, "command": item.command, "x": item.x, "y": item.y,
            "z": round(item.z, 4), "params": [round(p, 4) for p in (item.param1, item.param2,
                                                                     item.param3, item.param4)]}


def converse(url: str, autopilot: str, home: tuple[float, float, float]) -> Answers:
    """Run the script; the vehicle should be freshly booted with an empty store, on the ground."""
    c = Conversation(url, autopilot, home)
    out: Answers = {}
    try:
        hb = c.link.wait_heartbeat(timeout=10)
        if hb is None:
            raise TimeoutError(f"no heartbeat on {url}")
        hb = c.heartbeat()
        out["heartbeat"] = {
            "autopilot": hb.autopilot, "type": hb.type, "custom_mode_enabled": bool(hb.base_mode & 1),
            "armed": bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED), "system_status": hb.system_status,
            "mavlink_version": hb.mavlink_version,
        }
        c.pause(HOME_SETTLE_S)  # the boot probe's CLEAR_ALL: let ArduPlane write its home back
        empty = {t: c.download(t) for t in MISSION_TYPES}
        out["empty_store"] = {f"count_{t}": None if v is None else len(v) for t, v in empty.items()}
        if empty[0]:
            home_item = empty[0][0]
            out["home_item"] = {"frame": home_item.frame, "command": home_item.command,
                                "near_home": abs(home_item.x - home[0] * 1e7) < 100
                                and abs(home_item.y - home[1] * 1e7) < 100}

        items = _items(autopilot, home)
        out["upload"] = {"ack": c.upload(items), "requests": sorted(c.requests)}
        back = c.settled_download(0, len(items)) or []
        first = 1 if autopilot == "ardupilot" else 0  # ArduPilot's seq 0 is its own home
        out["readback"] = {"count": len(back), **{f"item_{i.seq}": _item_answer(i) for i in back[first:]}}

        # PX4 can drop a MISSION_SET_CURRENT sent while it is still loading the mission just
        # uploaded (it then reports item 0 again), so ask up to three times, as gcs does.
        for _ in range(3):
            c.link.mav.mission_set_current_send(*c.target, 2)
            current = _recv(c.link, ["MISSION_CURRENT"], timeout_s=1.0, accept=lambda m: m.seq == 2)
            if current is not None:
                break
        lat7, lon7 = round(home[0] * 1e7), round(home[1] * 1e7)
        out["set_current"] = {"mission_current_seq": None if current is None else current.seq,
                              "do_set_mission_current": c.command(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 1)}
        mc = _recv(c.link, ["MISSION_CURRENT"])
        out["mission_current"] = {} if mc is None else {
            "total": mc.total, "mission_state": mc.mission_state, "mission_mode": mc.mission_mode}

        auto = AUTO_MODE[autopilot]
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        main, sub = (auto >> 16) & 0xFF, (auto >> 24) & 0xFF
        mode_params = (base, auto) if autopilot == "ardupilot" else (base, main, sub)
        out["mode"] = {"do_set_mode_auto": c.command(mav.MAV_CMD_DO_SET_MODE, *mode_params)}
        out["mode"]["heartbeat_after_auto"] = c.mode_after(auto)
        out["mode"]["unknown_mode"] = c.command(mav.MAV_CMD_DO_SET_MODE, base, 9999)
        out["mode"]["heartbeat_after_unknown"] = c.mode_after(auto)
        # back to a mode where arming on the ground is allowed
        if autopilot == "ardupilot":
            c.command(mav.MAV_CMD_DO_SET_MODE, base, 0)  # MANUAL
        else:
            c.command(mav.MAV_CMD_DO_SET_MODE, base, 4, 3)  # AUTO LOITER, what PX4 boots into

        out["commands"] = {"unknown_command": c.command(31999)}
        # Whether the first try is refused depends on how far the real vehicle's pre-arm checks
        # have come, so only what is deterministic is compared: a bad arm action, and arming at all.
        out["arm"] = {"bad_action": c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 2)}
        armable = items
        if autopilot == "ardupilot":
            # ArduPlane refuses to arm with a DO_LAND_START in the mission unless RTL_AUTOLAND is set
            out["arm"]["with_land_start"] = c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            armable = [i for i in items if i[1] != 189]
            out["arm"]["upload_without_land_start"] = c.upload(armable)
        results = [c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)]
        deadline = time.monotonic() + 30.0
        while results[-1] != ACCEPTED and time.monotonic() < deadline:
            c.pause(0.5)  # pre-arm checks settling on the real vehicle
            results.append(c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
        out["arm"]["armed_eventually"] = results[-1] == ACCEPTED
        out["arm"]["disarm"] = c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)  # forced: on the ground
        if armable is not items:
            c.upload(items)

        unsupported = [*items[:first], (2, UNSUPPORTED_COMMAND[autopilot], 1, 60, 0, 0, lat7, lon7, 50.0)]
        local = [*items[:first], (1, 16, 0, 0, 0, 0, 100, 200, 50.0)]
        out["refusals"] = {"unsupported_command": c.upload(unsupported), "local_frame": c.upload(local)}
        still = c.settled_download(0, len(items)) or []
        out["refusals"]["mission_kept"] = len(still) == len(items)

        fence = [(5, 5001, 4.0, 0, 0, 0, lat7 + dx, lon7 + dy, 0.0)
                 for dx, dy in ((-5000, -9000), (-5000, 9000), (5000, 9000), (5000, -9000))]
        rally = [(3, 5100, 0, 0, 0, 0, lat7 + 1000, lon7, 90.0)]
        out["fence_rally"] = {"fence_ack": c.upload(fence, 1), "rally_ack": c.upload(rally, 2)}
        for kind, n in ((1, len(fence)), (2, len(rally))):
            got = c.settled_download(kind, n) or []
            out["fence_rally"][f"readback_{kind}"] = [_item_answer(i) for i in got]

        c.link.mav.mission_clear_all_send(*c.target, 0)
        ack = _recv(c.link, ["MISSION_ACK"], accept=lambda m: m.mission_type == 0)
        just_after = c.download(0)
        c.pause(HOME_SETTLE_S)
        later = c.download(0)
        out["clear_all"] = {"ack": None if ack is None else ack.type,
                            "count_just_after": None if just_after is None else len(just_after),
                            "count_later": None if later is None else len(later)}
    finally:
        c.close()
    return out


def differences(real: Answers, ours: Answers) -> list[tuple[str, str, Any, Any]]:
    """(step, key, real answer, sitl answer) wherever they differ."""
    out = []
    for step in sorted(set(real) | set(ours)):
        a, b = real.get(step, {}), ours.get(step, {})
        for key in sorted(set(a) | set(b)):
            if not _same(a.get(key), b.get(key)):
                out.append((step, key, a.get(key), b.get(key)))
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, abs_tol=1e-4)
    return a == b
