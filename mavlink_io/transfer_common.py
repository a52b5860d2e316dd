"""What mission uploads and downloads share: configuration, progress, results, filters.

Defaults follow MAVSDK (0.5 s to resend the count) and QGroundControl (1.5 s per item,
5 retries); all are in :class:`TransferConfig`.

Example:
    >>> TransferConfig(item_timeout_s=3.0).max_retries
    5
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from mavlink_io.ports import MessagePort, RttEstimator
from mavlink_io.types import MissionError, MissionResult, MissionType
from mavlink_io.wire import Message

# Growth of the re-send interval while one item stays unanswered. Gentler than TCP's 2:
# on a lossy link most repeats are for a single loss, not for congestion.
RETRY_BACKOFF = 1.5


@dataclass(frozen=True)
class TransferConfig:
    """Timeouts and retries for mission transfers (seconds; counts)."""

    count_timeout_s: float = 0.5  # resend MISSION_COUNT / REQUEST_LIST / CLEAR_ALL after this
    item_timeout_s: float = 1.5  # no progress for this long is one retry used up
    ack_timeout_s: float = 1.5  # after the last item, wait this long for the MISSION_ACK
    max_retries: int = 5
    # Floor of the RTT-derived early resend / re-request interval. Only loopback gets
    # near it (round trip ~0.2 ms); a repeat too early costs one duplicate message.
    min_retry_s: float = 0.0005
    early_resend: bool = True  # re-send an unanswered item after the RTT-derived interval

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
    resends: int  # what we re-sent unasked: counts, request-lists, re-requests, early items
    items_resent: int  # items the vehicle asked for again
    ignored_messages: int  # stale, duplicate or other-type messages
    ack_missing: bool = False  # final ACK never came (upload then verified by read-back)


UPLOAD_TYPES = ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK")
DOWNLOAD_TYPES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK")


def from_vehicle(port: MessagePort) -> Callable[[Message], bool]:
    """Only the vehicle's autopilot component, and only messages meant for us (or anyone)."""
    sysid, compid = port.system_id, port.component_id

    def accept(msg: Message) -> bool:
        if msg.get_srcSystem() != sysid or msg.get_srcComponent() != compid:
            return False
        target = getattr(msg, "target_system", 0)
        return target in (0, getattr(port, "own_system_id", target))

    return accept


def check_cancel(cancel: threading.Event | None, port: MessagePort, mission_type: MissionType,
                  what: str) -> None:
    if cancel is not None and cancel.is_set():
        port.send("MISSION_ACK", target_system=port.system_id, target_component=port.component_id,
                  type=int(MissionResult.OPERATION_CANCELLED), mission_type=int(mission_type))
        raise MissionError(MissionResult.OPERATION_CANCELLED, what)


def ack_error(ack: Message, what: str) -> MissionError:
    try:
        result = MissionResult(ack.type)
    except ValueError:
        result = MissionResult.ERROR
    return MissionError(result, what)


UPLOAD_COUNT_FLOOR_S = 0.05
DOWNLOAD_COUNT_FLOOR_S = 0.005


def count_interval(rtt: RttEstimator, cfg: TransferConfig,
                   floor_s: float = UPLOAD_COUNT_FLOOR_S) -> float:
    """How soon to re-send MISSION_COUNT or MISSION_REQUEST_LIST unanswered.

    Slower than item re-sends (4x the retry interval, at least ``floor_s``), so that the
    opening exchange is answered before any repeat. An upload's count exchange (50 ms
    floor) also times the round trip cleanly when the estimate from earlier transfers
    is too low. A download's (5 ms floor) need not: a repeated MISSION_REQUEST_LIST
    only makes the vehicle send its count again, and after a lossy upload the verify
    read-back otherwise waits 50 ms, 100 ms, ... for every lost list request.
    """
    if rtt.samples == 0:
        return cfg.count_timeout_s
    return min(cfg.count_timeout_s, max(4 * rtt.retry_after_s, floor_s))
