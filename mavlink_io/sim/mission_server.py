"""The vehicle's side of the MAVLink mission protocol, for mission, fence and rally lists.

Upload (ground -> vehicle): MISSION_COUNT starts it; the vehicle asks for each item
with MISSION_REQUEST_INT (or the legacy MISSION_REQUEST, see
:class:`~mavlink_io.sim.config.MissionServerSettings`), re-asks when an item does not
come within the item timeout, gives up with MAV_MISSION_OPERATION_CANCELLED after the
transfer timeout, and ends with MISSION_ACK. The new list replaces the old one only
when complete (PX4's way: a failed upload leaves the old mission flying). A repeat of the
last item after the final ACK gets the ACK again (PX4 does this: that ACK may have been
lost; ArduPilot answers any item outside an upload with MAV_MISSION_ERROR, GCS_Common.cpp:
handle_mission_item). Errors are answered with the specific MAV_MISSION_RESULT: NO_SPACE over capacity,
DENIED for a second uploader or while flying (if so configured), UNSUPPORTED for a
command the list does not take, UNSUPPORTED_FRAME, INVALID_PARAM5_X/6_Y for positions
off the globe, INVALID_SEQUENCE for an item ahead of the one asked for. ArduPilot says
"Only N items are supported" with its NO_SPACE; it has no refusal of MISSION_COUNT for a
time after boot (GCS_MAVLink/MissionItemProtocol.cpp: handle_mission_count checks only
the link's MAVLink 2, a transfer in progress, the capacity and its buffer).

Download (vehicle -> ground): MISSION_REQUEST_LIST -> MISSION_COUNT, then each
MISSION_REQUEST_INT is answered with MISSION_ITEM_INT (a legacy MISSION_REQUEST with a
MISSION_ITEM, as ArduPilot does). With a home slot (ArduPilot), seq 0 reads back as the
vehicle's current home, whatever was uploaded there.

Example (no sockets: ``send`` just collects the replies):
    >>> from mavlink_io.sim.config import MissionServerSettings
    >>> from mavlink_io.sim.vehicle_model import VehicleModel, VehicleParams
    >>> from mavlink_io.wire import build_message
    >>> replies = []
    >>> server = MissionServer(MissionServerSettings(), VehicleModel(VehicleParams(),
    ...     (47.0, 8.0, 400.0)), send=lambda peer, msg: replies.append(msg.get_type()),
    ...     broadcast=lambda msg: None)
    >>> server.handle("gcs", build_message("MISSION_COUNT", target_system=1,
    ...     target_component=1, count=1000, mission_type=0), src=(255, 190), now_s=0.0)
    True
    >>> replies
    ['MISSION_ACK']
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mavlink_io.sim.config import MissionServerSettings
from mavlink_io.sim.storage import ardupilot_param_error, stored_fence_item, stored_item
from mavlink_io.sim.telemetry import status_text
from mavlink_io.sim.vehicle_model import VehicleModel, VehicleRefused
from mavlink_io.types import MissionItem, MissionResult, MissionType
from mavlink_io.wire import Message, build_message, const

_FENCE_COMMANDS = frozenset(range(const("MAV_CMD_NAV_FENCE_RETURN_POINT"),
                                  const("MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION") + 1))
_FENCE_VERTEX_COMMANDS = frozenset({const("MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION"),
                                    const("MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION")})
_RALLY_COMMANDS = frozenset({const("MAV_CMD_NAV_RALLY_POINT")})
# Commands that carry a position in x/y/z, so their frame must be a global one.
# RTL (20) carries no position: ground stations send it in MAV_FRAME_MISSION.
_POSITIONED = frozenset({16, 17, 18, 19, 21, 22, 31}) | _FENCE_COMMANDS | _RALLY_COMMANDS
_GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
_MISSION_TYPES = {0: MissionType.MISSION, 1: MissionType.FENCE, 2: MissionType.RALLY}

Send = Callable[[Any, Message], None]
_HANDLERS = {
    "MISSION_COUNT": "_on_count", "MISSION_ITEM_INT": "_on_item_msg",
    "MISSION_ITEM": "_on_item_msg", "MISSION_REQUEST_LIST": "_on_request_list",
    "MISSION_REQUEST_INT": "_on_request", "MISSION_REQUEST": "_on_request",
    "MISSION_CLEAR_ALL": "_on_clear", "MISSION_SET_CURRENT": "_on_set_current",
    "MISSION_ACK": "",
}
_RETRY_GUARD_S = 0.01  # before the client's answer time is known
_MIN_RETRY_GUARD_S = 0.0005  # a link duplicate comes at once; a client retry later


@dataclass
class _Upload:
    mission_type: MissionType
    partner: tuple[int, int]
    peer: Any
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    last_receive_s: float = 0.0
    # The fastest the client has answered a request (its own processing plus the round
    # trip). A minimum, not an average: an item that answers a request after a loss
    # (the client's timer, then its re-send) is a slow sample that says nothing about the
    # link, and an average inflated by them made us ignore the client's early re-sends.
    fastest_answer_s: float | None = None

    @property
    def next_seq(self) -> int:
        return len(self.items)

    def note_answer(self, now_s: float) -> None:
        sample = now_s - self.last_request_s
        if self.fastest_answer_s is None or sample < self.fastest_answer_s:
            self.fastest_answer_s = sample
        self.last_receive_s = now_s

    def retry_guard_s(self, settings: MissionServerSettings) -> float:
        """How long after a request a repeated item counts as the client's retry.

        A copy of the previous item sooner than twice the fastest answer is the link's
        duplicate (or crossed our request on the way); later, the client is re-sending
        because our request was lost.
        """
        typical = (_RETRY_GUARD_S if self.fastest_answer_s is None
                   else 2.0 * self.fastest_answer_s)
        return min(max(typical, _MIN_RETRY_GUARD_S), 0.5 * settings.item_request_timeout_s)


@dataclass(frozen=True)
class _Completed:
    partner: tuple[int, int]
    count: int


class MissionServer:
    """Mission/fence/rally storage and the server half of the transfer protocol.

    ``send(peer, msg)`` replies to one peer, ``broadcast(msg)`` to all.
    ``on_current_changed()`` is called when the mission or its current item changed (the
    vehicle then sends MISSION_CURRENT). ``on_item(mission_type, seq)`` is called for
    every upload item accepted (the fault injector reboots the vehicle mid-upload there).
    """

    def __init__(self, settings: MissionServerSettings, model: VehicleModel, send: Send,
                 broadcast: Callable[[Message], None],
                 on_current_changed: Callable[[], None] = lambda: None,
                 on_item: Callable[[MissionType, int], None] | None = None,
                 autopilot: str = "", vehicle_type: int = 2) -> None:
        self.settings = settings
        self._autopilot = autopilot
        self._vehicle_type = vehicle_type
        self._model = model
        self._send = send
        self._broadcast = broadcast
        self._on_current_changed = on_current_changed
        self._on_item = on_item
        self._lists: dict[MissionType, list[MissionItem]] = {MissionType.FENCE: [],
                                                             MissionType.RALLY: []}
        self._uploads: dict[MissionType, _Upload] = {}
        self._completed: dict[MissionType, _Completed] = {}
        self.uploads_completed = 0
        self.uploads_failed = 0
        self.rerequests_on_timeout = 0  # item requests repeated by our timer
        self.rerequests_on_retry = 0  # ... and because the client repeated an item

    # --- storage ----------------------------------------------------------------------

    def items(self, mission_type: MissionType) -> list[MissionItem]:
        """The list as a download would return it (with the home slot filled in)."""
        if mission_type is MissionType.MISSION:
            items = self._model.mission
            if self._model.params.home_slot and items:
                items[0] = self._home_item()
            return items
        return list(self._lists[mission_type])

    def count(self, mission_type: MissionType) -> int:
        if mission_type is MissionType.MISSION:
            if self._model.params.home_slot:
                # AP_Mission::write_home_to_storage: a download finds home at seq 0 even
                # when no mission was uploaded.
                return max(1, self._model.mission_count)
            return self._model.mission_count
        return len(self._lists[mission_type])

    def item(self, mission_type: MissionType, seq: int) -> MissionItem:
        """Item ``seq`` as a download returns it (``0 <= seq < count``)."""
        if mission_type is MissionType.MISSION:
            if seq == 0 and self._model.params.home_slot:
                return self._home_item()
            return self._model.mission_item(seq)
        return self._lists[mission_type][seq]

    def set_items(self, mission_type: MissionType, items: list[MissionItem]) -> None:
        """Replace a list directly (what a completed upload does)."""
        if mission_type is MissionType.MISSION:
            self._model.load_mission(items)
        else:
            self._lists[mission_type] = list(items)

    def reset(self, keep_lists: bool) -> None:
        """A reboot: transfers in progress are forgotten; fence and rally kept or lost."""
        self._uploads.clear()
        self._completed.clear()
        if not keep_lists:
            self._lists = {MissionType.FENCE: [], MissionType.RALLY: []}

    def busy(self) -> bool:
        return bool(self._uploads)

    def _capacity(self, mission_type: MissionType) -> int:
        s = self.settings
        return {MissionType.MISSION: s.mission_capacity, MissionType.FENCE: s.fence_capacity,
                MissionType.RALLY: s.rally_capacity}[mission_type]

    def _home_item(self) -> MissionItem:
        lat, lon, alt = self._model.home
        return MissionItem(seq=0, command=16, frame=0, latitude_e7=round(lat * 1e7),
                           longitude_e7=round(lon * 1e7), altitude_m=alt)

    # --- protocol ---------------------------------------------------------------------

    def handle(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> bool:
        """Handle a mission-protocol message addressed to this vehicle; False if it is
        not one."""
        name = _HANDLERS.get(msg.get_type())
        if name is None:
            return False
        if name:  # MISSION_ACK (the end of a download) needs nothing
            getattr(self, name)(peer, msg, src, now_s)
        return True

    def update(self, now_s: float) -> None:
        """Re-request overdue items; abandon uploads that went silent."""
        for mtype, up in list(self._uploads.items()):
            if now_s - up.last_receive_s > self.settings.transfer_timeout_s:
                del self._uploads[mtype]
                self.uploads_failed += 1
                self._ack(up.peer, up.partner, MissionResult.OPERATION_CANCELLED, mtype)
            elif now_s - up.last_request_s > self.settings.item_request_timeout_s:
                self.rerequests_on_timeout += 1
                self._request(up, now_s)

    def next_deadline_s(self) -> float | None:
        times = [min(up.last_request_s + self.settings.item_request_timeout_s,
                     up.last_receive_s + self.settings.transfer_timeout_s)
                 for up in self._uploads.values()]
        return min(times, default=None)

    def _on_count(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        mtype = _MISSION_TYPES.get(msg.mission_type)
        if mtype is None:
            self._ack(peer, src, MissionResult.UNSUPPORTED, msg.mission_type)
            return
        current = self._uploads.get(mtype)
        if current is not None:
            if current.partner != src:
                self._ack(peer, src, MissionResult.DENIED, mtype)  # someone else is uploading
                return
            if current.count == msg.count:
                # A repeated COUNT: the client missed our request. Ask again, keep the items.
                current.last_receive_s = now_s
                self._request(current, now_s)
                return
            del self._uploads[mtype]  # the same client starts over with another list
        if (self.settings.deny_upload_while_flying and mtype is MissionType.MISSION
                and self._model.armed and self._model.airborne):
            self._ack(peer, src, MissionResult.DENIED, mtype)
            return
        if msg.count > self._capacity(mtype):
            self._ack(peer, src, MissionResult.NO_SPACE, mtype)
            if self._autopilot == "ardupilot":
                # GCS_MAVLink/MissionItemProtocol.cpp: handle_mission_count says why.
                self._broadcast(status_text(const("MAV_SEVERITY_WARNING"),
                                            f"Only {self._capacity(mtype)} items are supported"))
            return
        self._completed.pop(mtype, None)
        if msg.count == 0:
            self.set_items(mtype, [])
            self.uploads_completed += 1
            self._ack(peer, src, MissionResult.ACCEPTED, mtype)
            return
        up = _Upload(mtype, src, peer, msg.count, last_receive_s=now_s)
        self._uploads[mtype] = up
        self._request(up, now_s)

    def _on_item_msg(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        mtype = _MISSION_TYPES.get(msg.mission_type)
        if mtype is None:
            self._ack(peer, src, MissionResult.UNSUPPORTED, msg.mission_type)
            return
        up = self._uploads.get(mtype)
        if up is None:
            if self._autopilot == "ardupilot":
                # GCS_Common.cpp: handle_mission_item answers an item that belongs to no
                # upload with MAV_MISSION_ERROR, a repeat of the last one included.
                self._ack(peer, src, MissionResult.ERROR, mtype)
                return
            done = self._completed.get(mtype)
            if done is not None and done.partner == src and msg.seq == done.count - 1:
                self._ack(peer, src, MissionResult.ACCEPTED, mtype)  # our final ACK was lost
            return
        if src != up.partner:
            self._ack(peer, src, MissionResult.DENIED, mtype)
            return
        if msg.seq < up.next_seq:
            # A duplicate. If it is the item just before the one we asked for and comes
            # well after our request (later than the client usually answers, so not a
            # copy made by the link), the client is retrying: our request was lost.
            if (self.settings.rerequest_on_retry and msg.seq == up.next_seq - 1
                    and now_s - up.last_request_s > up.retry_guard_s(self.settings)):
                self.rerequests_on_retry += 1
                self._request(up, now_s)
            return
        if msg.seq > up.next_seq:
            if self.settings.nack_out_of_sequence:
                self._ack(peer, src, MissionResult.INVALID_SEQUENCE, mtype)
            return
        item = _item_from_message(msg, mtype)
        result = self._check(item, mtype) if item is not None else MissionResult.INVALID_PARAM5_X
        if item is None or result is not MissionResult.ACCEPTED:
            del self._uploads[mtype]
            self.uploads_failed += 1
            self._ack(peer, src, result, mtype)
            return
        up.items.append(self._stored(item, mtype))
        up.note_answer(now_s)
        if self._on_item is not None:
            self._on_item(mtype, item.seq)
            if self._uploads.get(mtype) is not up:
                return  # the hook rebooted the vehicle: this transfer is gone
        if up.next_seq < up.count:
            self._request(up, now_s)
            return
        del self._uploads[mtype]
        self.set_items(mtype, up.items)
        self._completed[mtype] = _Completed(up.partner, up.count)
        self.uploads_completed += 1
        self._ack(peer, src, MissionResult.ACCEPTED, mtype)
        if mtype is MissionType.MISSION:
            self._on_current_changed()

    def _stored(self, item: MissionItem, mtype: MissionType) -> MissionItem:
        """What the autopilot keeps of an accepted item (see :mod:`mavlink_io.sim.storage`)."""
        if not self.settings.store_as_autopilot:
            return item
        if mtype is MissionType.FENCE:
            return stored_fence_item(self._autopilot, item)
        if mtype is not MissionType.MISSION:
            return item
        return stored_item(self._autopilot, self._vehicle_type, item)

    def _check(self, item: MissionItem, mtype: MissionType) -> MissionResult:
        if mtype is MissionType.MISSION and item.seq == 0 and self._model.params.home_slot:
            return MissionResult.ACCEPTED  # the home slot: its contents are ignored
        if (mtype is MissionType.MISSION and self._autopilot == "ardupilot"
                and self.settings.store_as_autopilot):
            bad_param = ardupilot_param_error(item)
            if bad_param is not None:
                return MissionResult(int(MissionResult.INVALID_PARAM1) + bad_param - 1)
        cmd = item.command
        if mtype is MissionType.MISSION:
            if cmd in _FENCE_COMMANDS or cmd in _RALLY_COMMANDS:
                return MissionResult.UNSUPPORTED
            allowed = self.settings.supported_commands
            if allowed is not None and cmd not in allowed:
                return MissionResult.UNSUPPORTED
        elif mtype is MissionType.FENCE:
            if cmd not in _FENCE_COMMANDS:
                return MissionResult.UNSUPPORTED
            if cmd in _FENCE_VERTEX_COMMANDS and item.param1 < 3:
                return MissionResult.INVALID_PARAM1  # a polygon needs 3 vertices at least
        elif cmd not in _RALLY_COMMANDS:
            return MissionResult.UNSUPPORTED
        if cmd in _POSITIONED:
            if item.frame not in _GLOBAL_FRAMES:
                return MissionResult.UNSUPPORTED_FRAME
            if not math.isfinite(item.altitude_m) and mtype is not MissionType.FENCE:
                return MissionResult.INVALID_PARAM7
            if abs(item.latitude_e7) > 900_000_000:
                return MissionResult.INVALID_PARAM5_X
            if abs(item.longitude_e7) > 1_800_000_000:
                return MissionResult.INVALID_PARAM6_Y
        return MissionResult.ACCEPTED

    def _on_request_list(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        mtype = _MISSION_TYPES.get(msg.mission_type)
        if mtype is None:
            self._ack(peer, src, MissionResult.UNSUPPORTED, msg.mission_type)
            return
        if mtype in self._uploads:
            self._ack(peer, src, MissionResult.DENIED, mtype)  # mid-upload: nothing to read yet
            return
        self._send(peer, build_message("MISSION_COUNT", target_system=src[0],
                                       target_component=src[1], count=self.count(mtype),
                                       mission_type=int(mtype)))

    def _on_request(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        mtype = _MISSION_TYPES.get(msg.mission_type)
        if mtype is None:
            self._ack(peer, src, MissionResult.UNSUPPORTED, msg.mission_type)
            return
        if mtype in self._uploads:
            self._ack(peer, src, MissionResult.DENIED, mtype)
            return
        if not 0 <= msg.seq < self.count(mtype):
            self._ack(peer, src, MissionResult.INVALID_SEQUENCE, mtype)
            return
        item = self.item(mtype, msg.seq)
        current = mtype is MissionType.MISSION and msg.seq == self._model.mission_seq
        legacy = msg.get_type() == "MISSION_REQUEST"
        self._send(peer, _item_message(item, src, current, legacy))

    def _on_clear(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        if msg.mission_type == int(MissionType.ALL):
            targets = [MissionType.MISSION, MissionType.FENCE, MissionType.RALLY]
        elif msg.mission_type in _MISSION_TYPES:
            targets = [_MISSION_TYPES[msg.mission_type]]
        else:
            self._ack(peer, src, MissionResult.UNSUPPORTED, msg.mission_type)
            return
        if any(t in self._uploads for t in targets):
            self._ack(peer, src, MissionResult.ERROR, msg.mission_type)  # ArduPilot's answer
            return
        for t in targets:
            self.set_items(t, [])
            self._completed.pop(t, None)
        self._ack(peer, src, MissionResult.ACCEPTED, msg.mission_type)

    def _on_set_current(self, peer: Any, msg: Message, src: tuple[int, int], now_s: float) -> None:
        try:
            self._model.set_current(msg.seq)
        except VehicleRefused as exc:
            self._broadcast(status_text(const("MAV_SEVERITY_WARNING"),
                                        f"Set current rejected: {exc}"))
        self._on_current_changed()

    def _request(self, up: _Upload, now_s: float) -> None:
        seq = up.next_seq
        style = self.settings.request_style
        legacy = style == "legacy" or (style == "mixed" and seq % 2 == 1)
        self._send(up.peer, build_message(
            "MISSION_REQUEST" if legacy else "MISSION_REQUEST_INT", target_system=up.partner[0],
            target_component=up.partner[1], seq=seq, mission_type=int(up.mission_type)))
        up.last_request_s = now_s

    def _ack(self, peer: Any, dest: tuple[int, int], result: MissionResult,
             mission_type: int) -> None:
        self._send(peer, build_message("MISSION_ACK", target_system=dest[0],
                                       target_component=dest[1], type=int(result),
                                       mission_type=int(mission_type)))


def _item_from_message(msg: Message, mtype: MissionType) -> MissionItem | None:
    """The item a MISSION_ITEM(_INT) carries; None when its position is not a number."""
    if msg.get_type() == "MISSION_ITEM":
        if not (math.isfinite(msg.x) and math.isfinite(msg.y)):
            return None
        lat_e7, lon_e7 = round(msg.x * 1e7), round(msg.y * 1e7)  # legacy: degrees as floats
    else:
        lat_e7, lon_e7 = msg.x, msg.y
    return MissionItem(seq=msg.seq, command=msg.command, frame=msg.frame, param1=msg.param1,
                       param2=msg.param2, param3=msg.param3, param4=msg.param4,
                       latitude_e7=lat_e7, longitude_e7=lon_e7, altitude_m=msg.z,
                       autocontinue=bool(msg.autocontinue), current=bool(msg.current),
                       mission_type=mtype)


def _item_message(item: MissionItem, dest: tuple[int, int], current: bool, legacy: bool) -> Message:
    fields = dict(target_system=dest[0], target_component=dest[1], seq=item.seq,
                  frame=item.frame, command=item.command, current=int(current),
                  autocontinue=int(item.autocontinue), param1=item.param1, param2=item.param2,
                  param3=item.param3, param4=item.param4, z=item.altitude_m,
                  mission_type=int(item.mission_type))
    if legacy:
        return build_message("MISSION_ITEM", x=item.latitude_e7 * 1e-7,
                             y=item.longitude_e7 * 1e-7, **fields)
    return build_message("MISSION_ITEM_INT", x=item.latitude_e7, y=item.longitude_e7, **fields)
