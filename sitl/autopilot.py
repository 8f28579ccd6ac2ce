"""The autopilot's MAVLink side: commands, telemetry and mission protocol around one Vehicle.

Sans-IO like its parts: `handle(msg, peer)` returns the messages to send back, `telemetry(sim_s)`
returns what is due for every connection. Telemetry rates are in simulated seconds, so a sped-up
simulation reports at sped-up rates, as ArduPilot's SITL does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from missions.items import MISSION_TYPE_MISSION, RawItem
from sitl.mission_server import MissionServer, Peer, Send
from sitl.vehicle import MISSION_ACTIVE, MISSION_NO_MISSION, MODES, Vehicle

BROADCAST = -1  # Send.link for "every connection"
DO_LAND_START = 189
# Reported as ArduPlane's; sitl's own guidance is a look-ahead law, not L1 (see sitl/README.md)
NAVL1_PERIOD = 15.0

# PX4 encodes its modes as main_mode << 16 | sub_mode << 24 (px4_custom_mode.h).
PX4_MODES = {
    "MANUAL": 1 << 16,
    "AUTO": (4 << 16) | (4 << 24),
    "LOITER": (4 << 16) | (3 << 24),
    "RTL": (4 << 16) | (5 << 24),
    "GUIDED": 6 << 16,
}
ARDUPILOT_VERSION = (4 << 24) | (5 << 16) | (7 << 8) | 255  # 4.5.7 official
PX4_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255

CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)

# Default telemetry periods in simulated seconds, keyed by message id.
DEFAULT_PERIODS = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.25,
    mav.MAVLINK_MSG_ID_ATTITUDE: 0.25,
    mav.MAVLINK_MSG_ID_VFR_HUD: 0.5,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 5.0,
}


@dataclass(frozen=True)
class Identity:
    sysid: int = 1
    compid: int = mav.MAV_COMP_ID_AUTOPILOT1
    autopilot: str = "ardupilot"


class Autopilot:
    """Routes messages to the mission server and the vehicle and produces telemetry."""

    def __init__(
        self,
        identity: Identity,
        vehicle: Vehicle,
        missions: MissionServer,
        log: Callable[[dict], None] = lambda record: None,
        reboot: Callable[[], None] = lambda: None,
    ) -> None:
        self.identity = identity
        self.vehicle = vehicle
        self.missions = missions
        self._log = log
        self._reboot = reboot
        self._periods = dict(DEFAULT_PERIODS)
        self._next_due: dict[int, float] = {}
        self._last_current: tuple[int, int, int] | None = None
        self._px4 = identity.autopilot == "px4"

    # ----- input -----
    def handle(self, msg: Any, peer: Peer) -> list[Send]:
        target = getattr(msg, "target_system", None)
        if target not in (None, 0, self.identity.sysid):
            return []
        component = getattr(msg, "target_component", None)
        if component not in (None, 0, self.identity.compid):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_ITEM", "MISSION_ITEM_INT") and msg.current == 2 and not self._px4:
            return self._guided_waypoint(msg, peer)
        out = self.missions.handle(msg, peer)
        if out or kind.startswith("MISSION_") and kind not in ("MISSION_SET_CURRENT",):
            return out
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return self._command(msg, peer)
        if kind == "SET_MODE":
            result = self._set_mode_custom(msg.custom_mode)
            return [Send(peer.link, self._ack(mav.MAVLINK_MSG_ID_SET_MODE, result, peer))]
        if kind == "MISSION_SET_CURRENT":
            self.vehicle.set_current(msg.seq)
            return [Send(peer.link, self._mission_current())]
        if kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self.vehicle.set_guided_target(
                msg.lat_int / 1e7, msg.lon_int / 1e7, self._alt_amsl(msg.alt, msg.coordinate_frame)
            )
            return []
        if kind == "PARAM_REQUEST_READ":
            return self._param(msg, peer)
        if kind == "TIMESYNC" and msg.tc1 == 0:
            return [
                Send(
                    peer.link, mav.MAVLink_timesync_message(int(self.vehicle.state.time_s * 1e9) + 1, msg.ts1)
                )
            ]
        return []

    def _params(self) -> dict[str, float]:
        """The airframe's limits under the autopilot's own names (gcs/flight/vehicle_limits.py reads
        them); only these few: a name it does not know gets no answer, as on both autopilots."""
        af = self.vehicle.airframe
        if self._px4:
            return {"FW_AIRSPD_TRIM": af.cruise_airspeed, "FW_AIRSPD_MIN": af.min_airspeed,
                    "FW_AIRSPD_MAX": af.max_airspeed, "FW_R_LIM": af.max_bank_deg}
        return {"AIRSPEED_CRUISE": af.cruise_airspeed, "AIRSPEED_MIN": af.min_airspeed,
                "AIRSPEED_MAX": af.max_airspeed, "ROLL_LIMIT_DEG": af.max_bank_deg,
                "NAVL1_PERIOD": NAVL1_PERIOD}

    def _param(self, msg: Any, peer: Peer) -> list[Send]:
        params = self._params()
        names = list(params)
        index = msg.param_index if msg.param_index >= 0 else (
            names.index(msg.param_id) if msg.param_id in params else len(names))
        if index >= len(names):
            return []
        name = names[index]
        return [Send(peer.link, mav.MAVLink_param_value_message(
            name.encode(), float(params[name]), mav.MAV_PARAM_TYPE_REAL32, len(params), index))]

    def _alt_amsl(self, alt: float, frame: int) -> float:
        relative = frame in (
            mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mav.MAV_FRAME_GLOBAL_TERRAIN_ALT,
            mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        )
        return alt + self.vehicle.home[2] if relative else alt

    def _guided_waypoint(self, msg: Any, peer: Peer) -> list[Send]:
        lat, lon = (msg.x / 1e7, msg.y / 1e7) if msg.get_type() == "MISSION_ITEM_INT" else (msg.x, msg.y)
        self.vehicle.set_guided_target(lat, lon, self._alt_amsl(msg.z, msg.frame))
        self.vehicle.set_mode("GUIDED")
        return [
            Send(
                peer.link,
                mav.MAVLink_mission_ack_message(
                    peer.sysid, peer.compid, mav.MAV_MISSION_ACCEPTED, MISSION_TYPE_MISSION
                ),
            )
        ]

    def _command(self, msg: Any, peer: Peer) -> list[Send]:
        c = msg.command
        p = (msg.param1, msg.param2, msg.param3, msg.param4)
        extra: list[Any] = []
        if c == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            action = round(p[0]) if math.isfinite(p[0]) else -1
            if action not in (0, 1):
                # ArduPlane answers UNSUPPORTED; PX4 logs "Unsupported ARM_DISARM param" and does
                # not answer at all (both seen on SITL).
                if self._px4:
                    return []
                return [Send(peer.link, self._ack(c, mav.MAV_RESULT_UNSUPPORTED, peer))]
            forced = int(p[1]) == 21196  # MAV_CMD_COMPONENT_ARM_DISARM's magic "force" value
            if action == 1 and not self._px4 and self._land_start_without_autoland():
                return [Send(peer.link, self._ack(c, mav.MAV_RESULT_FAILED, peer)),
                        Send(peer.link, self._text("Arm: DO_LAND_START set and RTL_AUTOLAND disabled",
                                                   mav.MAV_SEVERITY_CRITICAL))]
            ok = self.vehicle.arm() if action == 1 else self.vehicle.disarm(force=forced)
            result = mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_FAILED
        elif c == mav.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                result = mav.MAV_RESULT_UNSUPPORTED
            else:
                custom = (int(p[1]) << 16) | (int(p[2]) << 24) if self._px4 else int(p[1])
                result = self._set_mode_custom(custom)
        elif c == mav.MAV_CMD_DO_SET_MISSION_CURRENT and self._px4:
            result = mav.MAV_RESULT_UNSUPPORTED  # PX4 main takes MISSION_SET_CURRENT only (seen on SITL)
        elif c == mav.MAV_CMD_DO_SET_MISSION_CURRENT:
            result = mav.MAV_RESULT_ACCEPTED if self.vehicle.set_current(int(p[0])) else mav.MAV_RESULT_FAILED
        elif c == mav.MAV_CMD_MISSION_START:
            if self.vehicle.set_mode("AUTO"):
                if p[0] > 0:
                    self.vehicle.set_current(int(p[0]))
                result = mav.MAV_RESULT_ACCEPTED
            else:
                result = mav.MAV_RESULT_FAILED
        elif c == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = mav.MAV_RESULT_ACCEPTED if self.vehicle.set_mode("RTL") else mav.MAV_RESULT_FAILED
        elif c == mav.MAV_CMD_DO_REPOSITION and msg.get_type() == "COMMAND_INT":
            self.vehicle.set_guided_target(msg.x / 1e7, msg.y / 1e7, self._alt_amsl(msg.z, msg.frame))
            self.vehicle.set_mode("GUIDED")
            result = mav.MAV_RESULT_ACCEPTED
        elif c == mav.MAV_CMD_REQUEST_MESSAGE:
            reply = self._message_by_id(int(p[0]))
            result = mav.MAV_RESULT_ACCEPTED if reply is not None else mav.MAV_RESULT_FAILED
            extra = [reply] if reply is not None else []
        elif c == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result, extra = mav.MAV_RESULT_ACCEPTED, [self._autopilot_version()]
        elif c == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(int(p[0]), p[1])
        elif c == mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and int(p[0]) == 1:
            if self.vehicle.state.armed:
                result = mav.MAV_RESULT_FAILED
            else:
                self._reboot()
                result = mav.MAV_RESULT_ACCEPTED
        else:
            result = mav.MAV_RESULT_UNSUPPORTED
        # The ACK goes first: clients wait for it before expecting the requested message.
        return [Send(peer.link, self._ack(c, result, peer))] + [Send(peer.link, m) for m in extra]

    def _land_start_without_autoland(self) -> bool:
        """ArduPlane 4.7's arming check: a mission with DO_LAND_START needs RTL_AUTOLAND set, which
        is 0 by default and not settable here (seen on SITL: "Arm: DO_LAND_START set and
        RTL_AUTOLAND disabled")."""
        return any(item.command == DO_LAND_START for item in self.missions.stored(MISSION_TYPE_MISSION))

    def _set_mode_custom(self, custom_mode: int) -> int:
        table = PX4_MODES if self._px4 else MODES
        if not self._px4:
            # ArduPlane keeps its mode number in a uint8: 9999 arrives as 15, GUIDED (seen on 4.7 SITL).
            custom_mode &= 0xFF
        names = [name for name, value in table.items() if value == custom_mode]
        known_main = {v >> 16 & 0xFF for v in table.values()}
        if not names and self._px4 and (custom_mode >> 16) & 0xFF not in known_main:
            # PX4's commander leaves the mode alone and ACCEPTs a main mode it does not know.
            return mav.MAV_RESULT_ACCEPTED
        if not names:
            return mav.MAV_RESULT_FAILED
        return mav.MAV_RESULT_ACCEPTED if self.vehicle.set_mode(names[0]) else mav.MAV_RESULT_FAILED

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in DEFAULT_PERIODS:
            return mav.MAV_RESULT_FAILED
        if interval_us < 0:
            self._periods.pop(msg_id, None)
        elif interval_us == 0:
            self._periods[msg_id] = DEFAULT_PERIODS[msg_id]
        else:
            self._periods[msg_id] = interval_us / 1e6
        self._next_due.pop(msg_id, None)
        return mav.MAV_RESULT_ACCEPTED

    def _ack(self, command: int, result: int, peer: Peer) -> Any:
        return mav.MAVLink_command_ack_message(command, result, 0, 0, peer.sysid, peer.compid)

    # ----- output -----
    def telemetry(self, sim_s: float) -> list[Any]:
        """Messages due at simulated time sim_s (at most one of each per call)."""
        out = []
        for msg_id, period in self._periods.items():
            due = self._next_due.get(msg_id, sim_s)
            if sim_s >= due:
                self._next_due[msg_id] = max(due + period, sim_s)
                message = self._message_by_id(msg_id)
                if message is not None:
                    out.append(message)
        return out

    def events_to_messages(self, events: list[dict]) -> list[Any]:
        """MISSION_ITEM_REACHED, STATUSTEXT and prompt MISSION_CURRENT for what the vehicle just did."""
        out: list[Any] = []
        for event in events:
            name = event["event"]
            if name == "item_reached":
                out.append(mav.MAVLink_mission_item_reached_message(event["seq"]))
                out.append(self._text(f"Reached waypoint #{event['seq']}"))
            elif name == "mode":
                out.append(self._message_by_id(mav.MAVLINK_MSG_ID_HEARTBEAT))
            elif name == "mission_complete":
                out.append(self._text("Mission complete"))
            elif name == "landed":
                out.append(self._text("Landed"))
        current = self._current_tuple()
        if current != self._last_current:
            self._last_current = current
            out.append(self._mission_current())
        return out

    @staticmethod
    def _text(text: str, severity: int = mav.MAV_SEVERITY_INFO) -> Any:
        return mav.MAVLink_statustext_message(severity, text.encode()[:50])

    def _message_by_id(self, msg_id: int) -> Any | None:
        builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position,
            mav.MAVLINK_MSG_ID_ATTITUDE: self._attitude,
            mav.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            mav.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            mav.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._autopilot_version,
        }
        builder = builders.get(msg_id)
        return builder() if builder else None

    def heartbeat(self) -> Any:
        s = self.vehicle.state
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if s.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        if s.mode == "MANUAL":
            base |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        else:
            base |= mav.MAV_MODE_FLAG_STABILIZE_ENABLED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
            if s.mode == "AUTO":
                base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        custom = (PX4_MODES if self._px4 else MODES)[s.mode]
        autopilot = mav.MAV_AUTOPILOT_PX4 if self._px4 else mav.MAV_AUTOPILOT_ARDUPILOTMEGA
        status = mav.MAV_STATE_ACTIVE if s.armed else mav.MAV_STATE_STANDBY
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_FIXED_WING, autopilot, base, custom, status, 3)

    def _sys_status(self) -> Any:
        sensors = (
            mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
            | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mav.MAV_SYS_STATUS_SENSOR_GPS
        )
        return mav.MAVLink_sys_status_message(
            sensors, sensors, sensors, 200, 12600, 1000, 100, 0, 0, 0, 0, 0, 0
        )

    def _time_boot_ms(self) -> int:
        return int(self.vehicle.state.time_s * 1000) & 0xFFFFFFFF

    def _global_position(self) -> Any:
        s, home = self.vehicle.state, self.vehicle.home
        lat, lon, alt = self.vehicle.position()
        ground = math.sqrt(max(s.airspeed**2 - s.climb**2, 0.0))
        vn, ve = ground * math.cos(s.heading), ground * math.sin(s.heading)
        hdg = int(math.degrees(s.heading) % 360 * 100)
        return mav.MAVLink_global_position_int_message(
            self._time_boot_ms(),
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000),
            round((alt - home[2]) * 1000),
            round(vn * 100),
            round(ve * 100),
            round(-s.climb * 100),
            hdg,
        )

    def _attitude(self) -> Any:
        s = self.vehicle.state
        pitch = math.atan2(s.climb, s.airspeed) if s.airspeed > 0 else 0.0
        return mav.MAVLink_attitude_message(self._time_boot_ms(), s.bank, pitch, s.heading, 0.0, 0.0, 0.0)

    def _vfr_hud(self) -> Any:
        s = self.vehicle.state
        ground = math.sqrt(max(s.airspeed**2 - s.climb**2, 0.0))
        throttle = 0 if s.on_ground else min(100, int(40 + 30 * s.climb / 5.0))
        return mav.MAVLink_vfr_hud_message(
            s.airspeed, ground, int(math.degrees(s.heading) % 360), throttle, s.alt, s.climb
        )

    def _current_tuple(self) -> tuple[int, int, int]:
        s = self.vehicle.state
        count = self.missions.count(MISSION_TYPE_MISSION)
        if s.mission_state == MISSION_NO_MISSION:
            total = 0xFFFF
        else:
            total = count - 1 if not self._px4 else count  # ArduPilot keeps home out of the total
        return s.current_seq, total, s.mission_state

    def _mission_current(self) -> Any:
        seq, total, state = self._current_tuple()
        in_auto = self.vehicle.state.mode == "AUTO"
        if self._px4:  # PX4 says SUSPENDED (2) whenever it is not in mission mode (seen on SITL)
            mode = 1 if in_auto else 2
        else:
            mode = 1 if in_auto else (2 if state == MISSION_ACTIVE else 0)
        return mav.MAVLink_mission_current_message(seq, total, state, mode)

    def _home_position(self) -> Any:
        lat, lon, alt = self.vehicle.home
        return mav.MAVLink_home_position_message(
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        )

    def _autopilot_version(self) -> Any:
        version = PX4_VERSION if self._px4 else ARDUPILOT_VERSION
        return mav.MAVLink_autopilot_version_message(
            CAPABILITIES,
            version,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x5157_0000_0000_0000 | self.identity.sysid,
        )


def home_item(home: tuple[float, float, float]) -> RawItem:
    """Mission seq 0 as ArduPilot reports it: a WAYPOINT at home, absolute altitude in whole cm."""
    lat, lon, alt = home
    return RawItem(
        seq=0,
        frame=mav.MAV_FRAME_GLOBAL,
        command=mav.MAV_CMD_NAV_WAYPOINT,
        x=round(lat * 1e7),
        y=round(lon * 1e7),
        z=int(alt * 100) / 100.0,
        mission_type=MISSION_TYPE_MISSION,
    )
