"""The vehicle side of the MAVLink mission protocol, as a sans-IO state machine.

`handle(msg, peer)` and `tick()` return the messages to send; time comes from an injected clock
(wall-clock seconds: transfer timeouts are about the radio link, not simulated flight time).

Behaviour follows ArduPilot's MissionItemProtocol (libraries/GCS_MAVLink/MissionItemProtocol*.cpp):
items are requested with the legacy MISSION_REQUEST, MISSION_ITEM_INT and MISSION_ITEM are both
accepted, an item out of sequence gets INVALID_SEQUENCE without ending the transfer, an item from
another GCS gets DENIED, a second GCS starting an upload gets DENIED, a stalled upload is re-requested
every second and cancelled after 8 s with OPERATION_CANCELLED. Mission seq 0 always reads back as
home. In `in-place` write mode (ArduPilot's) MISSION_COUNT truncates the stored mission and each item
overwrites its slot as it arrives, so a broken upload leaves a mix of old and new; in `atomic` mode
(PX4's) the new list replaces the old only when the last item arrived. ArduPilot's fence is always
atomic (AC_PolyFence_loader writes on completion). A MISSION_COUNT of 0 ends any upload in progress.

For `px4` (src/modules/mavlink/mavlink_mission.cpp) the requests are MISSION_REQUEST_INT, seq 0 is an
ordinary item, re-requests come 250 ms after the last one and the transfer gives up silently after
5 s without an item. Out-of-sequence items are ignored without an answer (but keep the transfer
alive); a repeat of the last item after the upload completed is ACKed ACCEPTED again, any other item
outside an upload gets ERROR. A second MISSION_COUNT from the uploading GCS re-requests item 0 if
none has arrived yet and is refused with ERROR after that; the GCS's MISSION_ACK
OPERATION_CANCELLED ends the upload. While receiving, downloads and CLEAR_ALL are ignored with a
STATUSTEXT only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MISSION_TYPE_RALLY, RawItem
from sitl.config import STORE_MAX_ITEMS
from sitl.mission_store import ACCEPTED, ERROR, ArduPilotStore, Px4Store, f32, px4_reply_frame

MISSION_TYPES = (MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)
_TYPE_NAMES = {MISSION_TYPE_MISSION: "Mission", MISSION_TYPE_FENCE: "Fence", MISSION_TYPE_RALLY: "Rally"}
_COMPLETE_TEXT = {
    MISSION_TYPE_MISSION: "Flight plan received",
    MISSION_TYPE_FENCE: "Fence received",
    MISSION_TYPE_RALLY: "Rally points received",
}


@dataclass(frozen=True)
class Peer:
    """Who sent a message: the connection it came in on and its MAVLink address."""

    link: int
    sysid: int
    compid: int


@dataclass(frozen=True)
class Send:
    """A message to go out on one connection."""

    link: int
    msg: Any


@dataclass(frozen=True)
class ProtocolTiming:
    request_resend_s: float
    upload_timeout_s: float
    max_items: int


# A MISSION_COUNT above max_items gets NO_SPACE; the real limit depends on the board's storage.
ARDUPILOT_TIMING = ProtocolTiming(request_resend_s=1.0, upload_timeout_s=8.0, max_items=STORE_MAX_ITEMS)
PX4_TIMING = ProtocolTiming(request_resend_s=0.25, upload_timeout_s=5.0, max_items=STORE_MAX_ITEMS)
HOME_REWRITE_S = 1.0  # ArduPilot: CLEAR_ALL to home written back as item 0


@dataclass
class _Upload:
    peer: Peer
    count: int
    next_seq: int
    staged: list[RawItem] | None  # None: writing in place
    last_receive: float
    last_request: float


def _same(a: Peer, b: Peer) -> bool:
    """The same GCS (system and component), whichever connection it used."""
    return (a.sysid, a.compid) == (b.sysid, b.compid)


def item_from_msg(msg: Any) -> tuple[int, RawItem]:
    """MISSION_ITEM_INT or MISSION_ITEM -> (result, RawItem); MISSION_ITEM's float degrees are
    scaled the way ArduPilot does (float32 multiply, truncated to int32)."""
    if msg.get_type() == "MISSION_ITEM":
        if abs(msg.x) > 90.0:
            return mav.MAV_MISSION_INVALID_PARAM5_X, RawItem(
                seq=msg.seq, frame=msg.frame, command=msg.command
            )
        if abs(msg.y) > 180.0:
            return mav.MAV_MISSION_INVALID_PARAM6_Y, RawItem(
                seq=msg.seq, frame=msg.frame, command=msg.command
            )
        x, y = int(f32(msg.x * 1e7)), int(f32(msg.y * 1e7))
    else:
        x, y = msg.x, msg.y
    return ACCEPTED, RawItem(
        seq=msg.seq,
        frame=msg.frame,
        command=msg.command,
        current=msg.current,
        autocontinue=msg.autocontinue,
        param1=msg.param1,
        param2=msg.param2,
        param3=msg.param3,
        param4=msg.param4,
        x=x,
        y=y,
        z=msg.z,
        mission_type=msg.mission_type,
    )


class MissionServer:
    """Mission, fence and rally storage plus the upload/download protocol for one vehicle."""

    def __init__(
        self,
        *,
        autopilot: str,
        write_mode: str,
        home: Callable[[], RawItem],
        clock: Callable[[], float],
        boot_no_space_s: float = 1.0,
        current_seq: Callable[[], int] = lambda: -1,
        on_change: Callable[[int], None] = lambda mission_type: None,
        mission_running: Callable[[], bool] = lambda: False,
        timing: ProtocolTiming | None = None,
        legacy_requests: bool | None = None,
    ) -> None:
        if autopilot not in ("ardupilot", "px4"):
            raise ValueError(f"autopilot must be 'ardupilot' or 'px4', not {autopilot!r}")
        if write_mode not in ("in-place", "atomic"):
            raise ValueError(f"write_mode must be 'in-place' or 'atomic', not {write_mode!r}")
        self.ardupilot = autopilot == "ardupilot"
        # Which request an upload is driven by; None: the autopilot's own (legacy for ArduPilot).
        self.legacy_requests = self.ardupilot if legacy_requests is None else legacy_requests
        self.write_mode = write_mode
        self.timing = timing or (ARDUPILOT_TIMING if self.ardupilot else PX4_TIMING)
        self._store = ArduPilotStore() if self.ardupilot else Px4Store()
        self._home = home
        self._clock = clock
        self._no_space_s = boot_no_space_s
        self._current_seq = current_seq
        self._on_change = on_change
        self._mission_running = mission_running
        # ArduPilot's mission always holds home at 0; a placeholder keeps the count right.
        first = [home()] if self.ardupilot else []
        self._stored: dict[int, list[RawItem]] = {
            MISSION_TYPE_MISSION: first,
            MISSION_TYPE_FENCE: [],
            MISSION_TYPE_RALLY: [],
        }
        self._uploads: dict[int, _Upload | None] = dict.fromkeys(MISSION_TYPES)
        # PX4: who completed the last upload of each type and its count, to re-ACK a repeated last item.
        self._completed: dict[int, tuple[int, int, int]] = {}
        self._boot_time = clock()
        self._home_due: float | None = None  # ArduPilot: when home is written back after CLEAR_ALL

    # ----- queries -----
    def items(self, mission_type: int = MISSION_TYPE_MISSION, flag_current: bool = True) -> list[RawItem]:
        """The stored list as a download would return it (seq 0 of an ArduPilot mission is home)."""
        return [self._read(mission_type, seq, flag_current) for seq in range(len(self._stored[mission_type]))]

    def stored(self, mission_type: int = MISSION_TYPE_MISSION) -> list[RawItem]:
        """The live stored list, not a copy, for the vehicle to fly from (ArduPilot's slot 0 is not home
        here: the vehicle never flies it). Read-only by contract; `items()` is the download view."""
        return self._stored[mission_type]

    def count(self, mission_type: int = MISSION_TYPE_MISSION) -> int:
        return len(self._stored[mission_type])

    def receiving(self, mission_type: int = MISSION_TYPE_MISSION) -> bool:
        return self._uploads[mission_type] is not None

    def preload(self, items: list[RawItem] | tuple[RawItem, ...]) -> None:
        """Store `items` as if uploaded before boot (kept the way this autopilot keeps them)."""
        stored = []
        for item in items:
            result, kept = self._store.convert(replace(item, mission_type=MISSION_TYPE_MISSION))
            if result != ACCEPTED or kept is None:
                raise ValueError(f"item {item.seq} cannot be stored: MAV_MISSION_RESULT {result}")
            stored.append(kept)
        self._stored[MISSION_TYPE_MISSION] = stored

    def reboot(self) -> None:
        """Stored lists survive; transfers are forgotten and the NO_SPACE window starts again."""
        self._uploads = dict.fromkeys(MISSION_TYPES)
        self._boot_time = self._clock()

    def _read(self, mission_type: int, seq: int, flag_current: bool = True) -> RawItem:
        if self.ardupilot and mission_type == MISSION_TYPE_MISSION and seq == 0:
            item = replace(self._home(), seq=0)
        else:
            item = self._stored[mission_type][seq]
        current = int(flag_current and mission_type == MISSION_TYPE_MISSION and seq == self._current_seq())
        # ArduPilot stores no autocontinue (reads back 1); PX4 copies the stored one into the reply.
        autocontinue = 1 if self.ardupilot else item.autocontinue
        return replace(item, seq=seq, current=current, autocontinue=autocontinue, mission_type=mission_type)

    # ----- protocol -----
    def handle(self, msg: Any, peer: Peer) -> list[Send]:
        kind = msg.get_type()
        handler = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial_list,
            "MISSION_ACK": self._on_gcs_ack,
        }.get(kind)
        if handler is None:
            return []
        mission_type = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        if mission_type not in MISSION_TYPES:
            return [self._ack(peer, mission_type, mav.MAV_MISSION_UNSUPPORTED)]
        return handler(msg, peer, mission_type)

    def tick(self) -> list[Send]:
        now = self._clock()
        out: list[Send] = []
        if self._home_due is not None and now >= self._home_due:
            self._home_due = None
            if not self._stored[MISSION_TYPE_MISSION]:
                self._stored[MISSION_TYPE_MISSION] = [self._home()]
                self._on_change(MISSION_TYPE_MISSION)
        for mission_type, upload in self._uploads.items():
            if upload is None:
                continue
            if now - upload.last_receive > self.timing.upload_timeout_s:
                self._uploads[mission_type] = None
                out.append(self._text(upload.peer, f"{_TYPE_NAMES[mission_type]} upload timeout"))
                if self.ardupilot:
                    out.append(self._ack(upload.peer, mission_type, mav.MAV_MISSION_OPERATION_CANCELLED))
            elif now - upload.last_request > self.timing.request_resend_s:
                out.append(self._request(upload, mission_type, now))
        return out

    def next_deadline(self) -> float | None:
        """Clock time at which tick() next has something to do (None: nothing pending)."""
        times = [
            min(u.last_receive + self.timing.upload_timeout_s, u.last_request + self.timing.request_resend_s)
            for u in self._uploads.values()
            if u is not None
        ]
        if self._home_due is not None:
            times.append(self._home_due)
        return min(times) if times else None

    def _on_count(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        now = self._clock()
        upload = self._uploads[mission_type]
        if upload is not None and not _same(upload.peer, peer):
            return [self._ack(peer, mission_type, mav.MAV_MISSION_DENIED if self.ardupilot else ERROR)]
        if upload is not None and not self.ardupilot:
            upload.last_receive = now
            if upload.next_seq == 0:  # PX4: "looks like our MISSION_REQUEST was lost, try again"
                return [self._request(upload, mission_type, now)]
            return [self._text(peer, "WPM: REJ. CMD: Busy"), self._ack(peer, mission_type, ERROR)]
        self._uploads[mission_type] = None  # ArduPilot lets the uploading GCS start again
        self._completed.pop(mission_type, None)
        if now - self._boot_time < self._no_space_s or msg.count > self.timing.max_items:
            # ArduPilot answers NO_SPACE until its mission storage is ready after boot.
            return [self._ack(peer, mission_type, mav.MAV_MISSION_NO_SPACE)]
        atomic = self.write_mode == "atomic" or (self.ardupilot and mission_type == MISSION_TYPE_FENCE)
        staged: list[RawItem] | None = None
        if atomic:
            staged = list(self._stored[mission_type][: msg.count])
        else:
            del self._stored[mission_type][msg.count :]
        upload = _Upload(
            peer=peer, count=msg.count, next_seq=0, staged=staged, last_receive=now, last_request=now
        )
        if msg.count == 0:
            return self._complete(upload, mission_type)
        self._uploads[mission_type] = upload
        if staged is None:
            self._on_change(mission_type)  # the truncation is already on the vehicle
        return [self._request(upload, mission_type, now)]

    def _on_partial_list(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        """Rewrite items start..end of the stored list in place (MissionItemProtocol's partial update)."""
        stored = self._stored[mission_type]
        start, end = msg.start_index, msg.end_index
        if start < 0 or start > len(stored) or end > len(stored) or end < start:
            return [self._ack(peer, mission_type, mav.MAV_MISSION_ERROR)]
        upload = self._uploads[mission_type]
        if upload is not None and not _same(upload.peer, peer):
            return [self._ack(peer, mission_type, mav.MAV_MISSION_DENIED)]
        now = self._clock()
        atomic = self.write_mode == "atomic" or (self.ardupilot and mission_type == MISSION_TYPE_FENCE)
        upload = _Upload(
            peer=peer,
            count=end + 1,
            next_seq=start,
            staged=list(stored) if atomic else None,
            last_receive=now,
            last_request=now,
        )
        self._uploads[mission_type] = upload
        return [self._request(upload, mission_type, now)]

    def _on_item(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        result, item = item_from_msg(msg)
        if result != ACCEPTED:
            return [self._ack(peer, mission_type, result)]
        upload = self._uploads[mission_type]
        if upload is None:
            if self._completed.get(mission_type) == (peer.sysid, peer.compid, item.seq + 1):
                # PX4: the GCS missed our final ACK and sent the last item again
                return [self._ack(peer, mission_type, mav.MAV_MISSION_ACCEPTED)]
            return [self._ack(peer, mission_type, mav.MAV_MISSION_ERROR)]
        if item.seq != upload.next_seq:
            if not self.ardupilot:
                upload.last_receive = self._clock()  # PX4 ignores it and re-requests on its timer
                return []
            return [self._ack(peer, mission_type, mav.MAV_MISSION_INVALID_SEQUENCE)]
        if not _same(peer, upload.peer):
            return [self._ack(peer, mission_type, mav.MAV_MISSION_DENIED)]
        result, stored = self._store.convert(replace(item, mission_type=mission_type))
        target = upload.staged if upload.staged is not None else self._stored[mission_type]
        if result == ACCEPTED and item.seq > len(target):
            result = ERROR
        if result != ACCEPTED:
            self._uploads[mission_type] = None
            return [self._ack(upload.peer, mission_type, result)]
        assert stored is not None
        if item.seq < len(target):
            target[item.seq] = stored
        else:
            target.append(stored)
        if upload.staged is None:
            self._on_change(mission_type)
        now = self._clock()
        upload.last_receive = now
        upload.next_seq += 1
        if upload.next_seq >= upload.count:
            self._uploads[mission_type] = None
            return self._complete(upload, mission_type)
        return [self._request(upload, mission_type, now)]

    def _complete(self, upload: _Upload, mission_type: int) -> list[Send]:
        if upload.staged is not None:
            self._stored[mission_type] = upload.staged
        if not self.ardupilot and upload.count > 0:
            self._completed[mission_type] = (upload.peer.sysid, upload.peer.compid, upload.count)
        self._on_change(mission_type)
        return [
            self._text(upload.peer, _COMPLETE_TEXT[mission_type]),
            self._ack(upload.peer, mission_type, mav.MAV_MISSION_ACCEPTED),
        ]

    def _on_gcs_ack(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        """PX4 ends an upload on the uploading GCS's OPERATION_CANCELLED; ArduPilot ignores GCS ACKs."""
        upload = self._uploads[mission_type]
        cancelled = msg.type == mav.MAV_MISSION_OPERATION_CANCELLED
        if not self.ardupilot and upload is not None and cancelled and _same(upload.peer, peer):
            self._uploads[mission_type] = None
            if upload.staged is None:
                self._on_change(mission_type)
        return []

    def _busy(self, peer: Peer, mission_type: int, px4_text: str) -> list[Send]:
        """While receiving, ArduPilot refuses with DENIED; PX4 only says so in a STATUSTEXT."""
        if self.ardupilot:
            return [self._ack(peer, mission_type, mav.MAV_MISSION_DENIED)]
        return [self._text(peer, px4_text)]

    def _on_request_list(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        if self._uploads[mission_type] is not None:
            return self._busy(peer, mission_type, "Mission download request ignored, already active")
        count = mav.MAVLink_mission_count_message(
            peer.sysid, peer.compid, self.count(mission_type), mission_type
        )
        return [Send(peer.link, count)]

    def _on_request(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        if self._uploads[mission_type] is not None:
            return self._busy(peer, mission_type, "WPM: REJ. CMD: Busy")
        seq = msg.seq
        readable = seq < self.count(mission_type) or (
            self.ardupilot and mission_type == MISSION_TYPE_MISSION and seq == 0
        )
        if not readable:
            out = []
            if mission_type == MISSION_TYPE_MISSION:  # ArduPilot "educates the GCS" on the real size
                out.append(
                    Send(
                        peer.link,
                        mav.MAVLink_mission_count_message(
                            peer.sysid, peer.compid, self.count(mission_type), mission_type
                        ),
                    )
                )
            code = (
                mav.MAV_MISSION_ERROR
                if mission_type == MISSION_TYPE_MISSION
                else mav.MAV_MISSION_INVALID_SEQUENCE
            )
            return out + [self._ack(peer, mission_type, code)]
        item = self._read(mission_type, seq)
        # A legacy MISSION_REQUEST is answered with the float MISSION_ITEM, as ArduPilot does.
        legacy = msg.get_type() == "MISSION_REQUEST"
        message = mav.MAVLink_mission_item_message if legacy else mav.MAVLink_mission_item_int_message
        scale = 1e-7 if legacy else 1
        frame = item.frame if self.ardupilot else px4_reply_frame(item.frame, not legacy)
        reply = message(
            peer.sysid, peer.compid, seq, frame, item.command, item.current, item.autocontinue,
            item.param1, item.param2, item.param3, item.param4,
            item.x * scale, item.y * scale, item.z, mission_type,
        )
        return [Send(peer.link, reply)]

    def _on_clear_all(self, msg: Any, peer: Peer, mission_type: int) -> list[Send]:
        busy = self._uploads[mission_type] is not None
        if busy and not self.ardupilot:
            return [self._text(peer, "WPM: IGN CLEAR CMD: Busy")]
        # AP_Mission::clear() refuses while the mission is being flown.
        flying = self.ardupilot and mission_type == MISSION_TYPE_MISSION and self._mission_running()
        if busy or flying:
            return [self._ack(peer, mission_type, mav.MAV_MISSION_ERROR)]
        self._stored[mission_type] = []
        if self.ardupilot and mission_type == MISSION_TYPE_MISSION:
            # ArduPlane truncates to 0 items and its next home update writes home back as item 0
            # (about a second later on 4.7 SITL): a download in between sees an empty mission.
            self._home_due = self._clock() + HOME_REWRITE_S
        self._on_change(mission_type)
        return [self._ack(peer, mission_type, mav.MAV_MISSION_ACCEPTED)]

    # ----- messages -----
    def _request(self, upload: _Upload, mission_type: int, now: float) -> Send:
        upload.last_request = now
        legacy, modern = mav.MAVLink_mission_request_message, mav.MAVLink_mission_request_int_message
        cls = legacy if self.legacy_requests else modern
        return Send(
            upload.peer.link, cls(upload.peer.sysid, upload.peer.compid, upload.next_seq, mission_type)
        )

    @staticmethod
    def _ack(peer: Peer, mission_type: int, result: int) -> Send:
        return Send(peer.link, mav.MAVLink_mission_ack_message(peer.sysid, peer.compid, result, mission_type))

    @staticmethod
    def _text(peer: Peer, text: str) -> Send:
        return Send(peer.link, mav.MAVLink_statustext_message(mav.MAV_SEVERITY_INFO, text.encode()))
