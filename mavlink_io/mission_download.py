"""Mission download and clear, client side: we drive, so we re-request quickly.

A download asks for the list (MISSION_REQUEST_LIST until MISSION_COUNT comes), then
each item with MISSION_REQUEST_INT, re-requesting after a retry interval that follows
the measured round-trip time, and ends with our MISSION_ACK. Legacy MISSION_ITEM
answers are accepted; duplicates, late answers and other-type messages are ignored.

Example (``vehicle`` from a GroundStation)::

    items, home, stats = download_items(vehicle, MissionType.MISSION, vehicle.autopilot)
"""

from __future__ import annotations

import threading
import time

from mavlink_io.autopilots import Autopilot
from mavlink_io.mission_items import item_from_message
from mavlink_io.ports import MessagePort, RttEstimator
from mavlink_io.transfer_common import (
    DOWNLOAD_TYPES,
    RETRY_BACKOFF,
    ProgressCallback,
    TransferConfig,
    TransferProgress,
    TransferStats,
    ack_error,
    check_cancel,
    count_interval,
    from_vehicle,
)
from mavlink_io.types import MissionError, MissionItem, MissionResult, MissionType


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

    with port.subscribe(*DOWNLOAD_TYPES, accept=from_vehicle(port)) as sub:
        sent_at = request(None)
        progress_at = sent_at
        retries = 0
        pending_error: MissionError | None = None
        backoff = 0
        while True:
            check_cancel(cancel, port, mission_type, what)
            if count is None:
                retry_s = count_interval(rtt, cfg) * 2 ** backoff
            else:
                retry_s = rtt.retry_after_s * RETRY_BACKOFF ** backoff  # while one item is late
            retry_s = min(retry_s, cfg.item_timeout_s)
            msg = sub.get_until(min(sent_at + retry_s, time.monotonic() + 0.1))
            now = time.monotonic()
            if msg is None:
                if now < sent_at + retry_s:
                    continue
                if now - progress_at > cfg.item_timeout_s:
                    if pending_error is not None:
                        raise pending_error
                    retries += 1
                    progress_at = now
                    if retries > cfg.max_retries:
                        raise MissionError(MissionResult.TIMEOUT, f"{what} (no answer after "
                                           f"{cfg.max_retries} retries)")
                sent_at = request(None if count is None else len(items))
                backoff = min(backoff + 1, 10)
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
                # Possibly the answer to a stale message of an earlier transfer: it ends
                # the download only if nothing else comes (see the timeout branch).
                pending_error = ack_error(msg, what)
                continue
            if mtype == "MISSION_COUNT":
                if count is not None:
                    ignored += 1
                    continue
                rtt.sample(now - sent_at)  # after a re-send: from the last copy, a lower bound
                backoff = 0
                count = msg.count
                progress_at, retries, pending_error = now, 0, None
                if progress:
                    progress(TransferProgress(phase, 0, _user_count(autopilot, count,
                                                                     mission_type)))
                if count == 0:
                    break
                sent_at = request(0)
                continue
            if count is None or msg.seq != len(items):
                ignored += 1  # an item before the count, a duplicate, or a late answer
                continue
            rtt.sample(now - sent_at)
            backoff = 0
            items.append(item_from_message(msg))
            progress_at, retries, pending_error = now, 0, None
            if progress:
                done = _user_count(autopilot, len(items), mission_type)
                progress(TransferProgress(phase, done, _user_count(autopilot, count,
                                                                    mission_type)))
            if len(items) == count:
                break
            sent_at = request(len(items))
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
    with port.subscribe("MISSION_ACK", accept=from_vehicle(port)) as sub:
        for _attempt in range(cfg.max_retries + 1):
            port.send("MISSION_CLEAR_ALL", target_system=port.system_id,
                      target_component=port.component_id, mission_type=int(mission_type))
            deadline = time.monotonic() + cfg.count_timeout_s
            while (msg := sub.get_until(deadline)) is not None:
                if getattr(msg, "mission_type", 0) != int(mission_type):
                    continue
                if msg.type == MissionResult.ACCEPTED:
                    return
                raise ack_error(msg, what)
    raise MissionError(MissionResult.TIMEOUT, f"{what} (no answer after {cfg.max_retries} "
                       "retries)")
