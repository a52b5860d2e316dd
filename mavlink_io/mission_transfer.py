"""The MAVLink mission protocol, client side: upload, download and clear a vehicle's
mission, fence or rally list, with the retries of the best ground stations.

Upload is driven by the vehicle: we send MISSION_COUNT (again until the first request
comes), then answer every MISSION_REQUEST_INT and legacy MISSION_REQUEST with the
MISSION_ITEM_INT asked for, re-sending re-requested items, until the final MISSION_ACK.
We never send an item nobody asked for: ArduPilot answers an unexpected item with
MAV_MISSION_INVALID_SEQUENCE and MAVSDK's server would store it twice. Download is
driven by us, so there we re-request quickly, after a retry interval that follows the
measured round-trip time. A frame the link duplicated (same MAVLink header sequence
number) is answered once; other-type and stale messages are ignored.

Defaults follow MAVSDK (0.5 s to resend the count) and QGroundControl (1.5 s per item,
5 retries); all are in :class:`TransferConfig`.

Example (see :class:`~mavlink_io.vehicle.MissionList` for the usual entry point)::

    report = upload_items(vehicle, items, MissionType.MISSION, vehicle.autopilot)
    items_back, home = download_items(vehicle, MissionType.MISSION, vehicle.autopilot)
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from mavlink_io.autopilots import Autopilot
from mavlink_io.mission_items import check_items, item_from_message, item_to_fields
from mavlink_io.ports import MessagePort, RttEstimator
from mavlink_io.types import MissionError, MissionItem, MissionResult, MissionType
from mavlink_io.wire import Message


@dataclass(frozen=True)
class TransferConfig:
    """Timeouts and retries for mission transfers (seconds; counts)."""

    count_timeout_s: float = 0.5  # resend MISSION_COUNT / REQUEST_LIST / CLEAR_ALL after this
    item_timeout_s: float = 1.5  # no progress for this long is one retry used up
    ack_timeout_s: float = 1.5  # after the last item, wait this long for the MISSION_ACK
    max_retries: int = 5
    min_retry_s: float = 0.005  # floor of the RTT-derived re-request interval (downloads)

    def __post_init__(self) -> None:
        for name in ("count_timeout_s", "item_timeout_s", "ack_timeout_s", "min_retry_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TransferConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.max_retries < 0:
            raise ValueError(f"TransferConfig.max_retries must be >= 0, got {self.max_retries}")


@dataclass(frozen=True)
class TransferProgress:
    """Where a transfer is: ``phase`` is "upload", "download" or "verify"."""

    phase: str
    items_done: int
    items_total: int


ProgressCallback = Callable[[TransferProgress], None]


@dataclass(frozen=True)
class TransferStats:
    """What a finished transfer took: time, and the messages re-sent or ignored."""

    items: int
    duration_s: float
    resends: int  # count / request-list / item re-requests sent by us
    items_resent: int  # items the vehicle asked for again
    ignored_messages: int  # stale, duplicate or other-type messages
    ack_missing: bool = False  # final ACK never came (upload then verified by read-back)


_UPLOAD_TYPES = ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK")
_DOWNLOAD_TYPES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK")


def _from_vehicle(port: MessagePort) -> Callable[[Message], bool]:
    """Only the vehicle's autopilot component, and only messages meant for us (or anyone)."""
    sysid, compid = port.system_id, port.component_id

    def accept(msg: Message) -> bool:
        if msg.get_srcSystem() != sysid or msg.get_srcComponent() != compid:
            return False
        target = getattr(msg, "target_system", 0)
        return target in (0, getattr(port, "own_system_id", target))

    return accept


def _check_cancel(cancel: threading.Event | None, port: MessagePort, mission_type: MissionType,
                  what: str) -> None:
    if cancel is not None and cancel.is_set():
        port.send("MISSION_ACK", target_system=port.system_id, target_component=port.component_id,
                  type=int(MissionResult.OPERATION_CANCELLED), mission_type=int(mission_type))
        raise MissionError(MissionResult.OPERATION_CANCELLED, what)


def _ack_error(ack: Message, what: str) -> MissionError:
    try:
        result = MissionResult(ack.type)
    except ValueError:
        result = MissionResult.ERROR
    return MissionError(result, what)


def upload_items(
    port: MessagePort,
    items: Sequence[MissionItem],
    mission_type: MissionType,
    autopilot: Autopilot,
    *,
    config: TransferConfig | None = None,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    home: MissionItem | None = None,
    rtt: RttEstimator | None = None,
) -> TransferStats:
    """Upload ``items`` (user items, numbered from 0) as the vehicle's ``mission_type`` list.

    The autopilot module adds ArduPilot's home slot. Raises :class:`MissionError` with
    the vehicle's MISSION_ACK code, TIMEOUT, or OPERATION_CANCELLED.
    """
    cfg = config or TransferConfig()
    check_items(items, mission_type)
    wire_items = autopilot.to_vehicle_list(list(items), mission_type, home)
    total = len(wire_items)
    what = f"uploading {len(items)} {mission_type.name.lower()} items to vehicle {port.system_id}"
    start = time.monotonic()
    resends = items_resent = ignored = 0
    if progress:
        progress(TransferProgress("upload", 0, len(items)))
    with port.subscribe(*_UPLOAD_TYPES, accept=_from_vehicle(port)) as sub:
        def send_count() -> None:
            port.send("MISSION_COUNT", target_system=port.system_id,
                      target_component=port.component_id, count=total,
                      mission_type=int(mission_type))

        send_count()
        requested = False
        highest_sent = -1
        retries = 0
        last_request: tuple[int, int] | None = None
        invalid_sequence_seen = False
        item_sent_at: float | None = None  # when the newest item went out (RTT sample)
        deadline = time.monotonic() + cfg.count_timeout_s
        while True:
            _check_cancel(cancel, port, mission_type, what)
            msg = sub.get_until(min(deadline, time.monotonic() + 0.1) if cancel else deadline)
            if msg is None:
                if time.monotonic() < deadline:
                    continue  # woke up to look at the cancel flag
                if highest_sent == total - 1 and total > 0:
                    # The last item went out; the ACK (or the item) was lost. The read-back
                    # decides whether the upload took.
                    return TransferStats(len(items), time.monotonic() - start, resends,
                                         items_resent, ignored, ack_missing=True)
                retries += 1
                if retries > cfg.max_retries:
                    if invalid_sequence_seen:
                        raise MissionError(MissionResult.INVALID_SEQUENCE, what)
                    raise MissionError(MissionResult.TIMEOUT, f"{what} (no answer after "
                                       f"{cfg.max_retries} retries)")
                if not requested:
                    send_count()
                    resends += 1
                    deadline = time.monotonic() + cfg.count_timeout_s
                else:
                    deadline = time.monotonic() + cfg.item_timeout_s
                continue
            if getattr(msg, "mission_type", 0) != int(mission_type):
                ignored += 1
                continue
            mtype = msg.get_type()
            if mtype == "MISSION_ACK":
                if msg.type == MissionResult.ACCEPTED:
                    if highest_sent == total - 1:
                        if progress:
                            progress(TransferProgress("upload", len(items), len(items)))
                        return TransferStats(len(items), time.monotonic() - start, resends,
                                             items_resent, ignored)
                    if not requested and total == 0:
                        return TransferStats(0, time.monotonic() - start, resends, 0, ignored)
                    ignored += 1  # a stale ACK from an earlier transaction
                    continue
                if msg.type == MissionResult.INVALID_SEQUENCE and requested:
                    # ArduPilot's answer to an item it already had (a duplicated request
                    # answered twice); it keeps requesting, so go on.
                    invalid_sequence_seen = True
                    continue
                raise _ack_error(msg, what)
            seq = msg.seq
            key = (msg.get_seq(), seq)
            if key == last_request or seq >= total or seq > highest_sent + 1:
                ignored += 1  # a link duplicate, or a request outside the list
                continue
            last_request = key
            requested = True
            if seq <= highest_sent:
                items_resent += 1
                item_sent_at = None  # an answer to a re-sent item would be a false sample
            else:
                if rtt is not None and item_sent_at is not None:
                    rtt.sample(time.monotonic() - item_sent_at)
                highest_sent = seq
                retries = 0
                item_sent_at = time.monotonic()
            port.send("MISSION_ITEM_INT", **item_to_fields(wire_items[seq], port.system_id,
                                                          port.component_id))
            if progress and seq == highest_sent:
                done = max(0, autopilot.user_seq(seq, mission_type) + 1)
                progress(TransferProgress("upload", min(done, len(items)), len(items)))
            wait = cfg.ack_timeout_s if highest_sent == total - 1 else cfg.item_timeout_s
            deadline = time.monotonic() + wait


def download_items(
    port: MessagePort,
    mission_type: MissionType,
    autopilot: Autopilot,
    *,
    config: TransferConfig | None = None,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    rtt: RttEstimator | None = None,
    phase: str = "download",
) -> tuple[list[MissionItem], MissionItem | None, TransferStats]:
    """Read the vehicle's ``mission_type`` list: ``(user items, home item or None, stats)``."""
    cfg = config or TransferConfig()
    rtt = rtt or RttEstimator(cfg.count_timeout_s, cfg.min_retry_s, cfg.item_timeout_s)
    what = f"downloading the {mission_type.name.lower()} list of vehicle {port.system_id}"
    start = time.monotonic()
    resends = ignored = 0
    items: list[MissionItem] = []
    count: int | None = None

    def request(seq: int | None) -> float:
        if seq is None:
            port.send("MISSION_REQUEST_LIST", target_system=port.system_id,
                      target_component=port.component_id, mission_type=int(mission_type))
        else:
            port.send("MISSION_REQUEST_INT", target_system=port.system_id,
                      target_component=port.component_id, seq=seq, mission_type=int(mission_type))
        return time.monotonic()

    with port.subscribe(*_DOWNLOAD_TYPES, accept=_from_vehicle(port)) as sub:
        sent_at = request(None)
        first_try = True  # RTT samples only from requests answered without a resend
        progress_at = sent_at
        retries = 0
        while True:
            _check_cancel(cancel, port, mission_type, what)
            retry_s = cfg.count_timeout_s if count is None and rtt.samples == 0 \
                else rtt.retry_after_s
            msg = sub.get_until(min(sent_at + retry_s, time.monotonic() + 0.1))
            now = time.monotonic()
            if msg is None:
                if now < sent_at + retry_s:
                    continue
                if now - progress_at > cfg.item_timeout_s:
                    retries += 1
                    progress_at = now
                    if retries > cfg.max_retries:
                        raise MissionError(MissionResult.TIMEOUT, f"{what} (no answer after "
                                           f"{cfg.max_retries} retries)")
                sent_at = request(None if count is None else len(items))
                first_try = False
                resends += 1
                continue
            if getattr(msg, "mission_type", 0) != int(mission_type):
                ignored += 1
                continue
            mtype = msg.get_type()
            if mtype == "MISSION_ACK":
                if msg.type == MissionResult.ACCEPTED:
                    ignored += 1  # stale: downloads end with *our* ACK
                    continue
                raise _ack_error(msg, what)
            if mtype == "MISSION_COUNT":
                if count is not None:
                    ignored += 1
                    continue
                if first_try:
                    rtt.sample(now - sent_at)
                count = msg.count
                progress_at, retries = now, 0
                if progress:
                    progress(TransferProgress(phase, 0, _user_count(autopilot, count,
                                                                     mission_type)))
                if count == 0:
                    break
                sent_at, first_try = request(0), True
                continue
            if count is None or msg.seq != len(items):
                ignored += 1  # an item before the count, a duplicate, or a late answer
                continue
            if first_try:
                rtt.sample(now - sent_at)
            items.append(item_from_message(msg))
            progress_at, retries = now, 0
            if progress:
                done = _user_count(autopilot, len(items), mission_type)
                progress(TransferProgress(phase, done, _user_count(autopilot, count,
                                                                    mission_type)))
            if len(items) == count:
                break
            sent_at, first_try = request(len(items)), True
        port.send("MISSION_ACK", target_system=port.system_id, target_component=port.component_id,
                  type=int(MissionResult.ACCEPTED), mission_type=int(mission_type))
    user_items, home = autopilot.from_vehicle_list(items, mission_type)
    stats = TransferStats(len(user_items), time.monotonic() - start, resends, 0, ignored)
    return user_items, home, stats


def _user_count(autopilot: Autopilot, count: int, mission_type: MissionType) -> int:
    return max(0, count - (1 if autopilot.has_home_slot(mission_type) else 0))


def clear_items(
    port: MessagePort,
    mission_type: MissionType,
    *,
    config: TransferConfig | None = None,
) -> None:
    """Clear the vehicle's ``mission_type`` list (MISSION_CLEAR_ALL until acknowledged)."""
    cfg = config or TransferConfig()
    what = f"clearing the {mission_type.name.lower()} list of vehicle {port.system_id}"
    with port.subscribe("MISSION_ACK", accept=_from_vehicle(port)) as sub:
        for _attempt in range(cfg.max_retries + 1):
            port.send("MISSION_CLEAR_ALL", target_system=port.system_id,
                      target_component=port.component_id, mission_type=int(mission_type))
            deadline = time.monotonic() + cfg.count_timeout_s
            while (msg := sub.get_until(deadline)) is not None:
                if getattr(msg, "mission_type", 0) != int(mission_type):
                    continue
                if msg.type == MissionResult.ACCEPTED:
                    return
                raise _ack_error(msg, what)
    raise MissionError(MissionResult.TIMEOUT, f"{what} (no answer after {cfg.max_retries} "
                       "retries)")
