"""Mission download and clear, client side: we drive, so we re-request quickly.

A download asks for the list (MISSION_REQUEST_LIST until MISSION_COUNT comes), then
each item with MISSION_REQUEST_INT, re-requesting after a retry interval that follows
the measured round-trip time, and ends with our MISSION_ACK. Legacy MISSION_ITEM
answers are accepted; duplicates, late answers and other-type messages are ignored.

Example (``vehicle`` from a GroundStation)::

    items, home, stats = download_items(vehicle, MissionType.MISSION, vehicle.autopilot)
"""

from __future__ import annotations

import math
import threading
import time

from mavlink_io.autopilots import Autopilot
from mavlink_io.boot_watch import BootWatch
from mavlink_io.mission_items import item_from_message
from mavlink_io.ports import MessagePort, RttEstimator
from mavlink_io.transfer_common import (
    DOWNLOAD_COUNT_FLOOR_S,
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
from mavlink_io.wire import Message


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
    boot: BootWatch | None = None,
) -> tuple[list[MissionItem], MissionItem | None, TransferStats]:
    """Read the vehicle's ``mission_type`` list: ``(user items, home item or None, stats)``.

    Raises :class:`MissionError`: the vehicle's error, TIMEOUT, OPERATION_CANCELLED, or
    VEHICLE_REBOOTED when ``boot`` (the vehicle's :class:`BootWatch`) sees it restart.
    """
    cfg = config or TransferConfig()
    rtt = rtt or RttEstimator(cfg.count_timeout_s, cfg.min_retry_s, cfg.item_timeout_s)
    download = _Download(port, mission_type, autopilot, cfg, progress, cancel, rtt, phase)
    remove = boot.on_reboot(download.on_reboot) if boot is not None else (lambda: None)
    try:
        items, stats = download.run()
    finally:
        remove()
    user_items, home = autopilot.from_vehicle_list(items, mission_type)
    return user_items, home, stats


class _Download:
    """Answers arrive on the receiver thread (``_feed``), which asks for the next item at
    once; the calling thread keeps time (re-requests, timeouts, cancel, progress)."""

    def __init__(self, port: MessagePort, mission_type: MissionType, autopilot: Autopilot,
                 cfg: TransferConfig, progress: ProgressCallback | None,
                 cancel: threading.Event | None, rtt: RttEstimator, phase: str) -> None:
        self.port, self.mission_type, self.autopilot, self.cfg = port, mission_type, autopilot, cfg
        self.progress, self.cancel, self.rtt, self.phase = progress, cancel, rtt, phase
        self.what = (f"downloading the {mission_type.name.lower()} list of vehicle "
                     f"{port.system_id}")
        self.items: list[MissionItem] = []
        self.count: int | None = None
        self.cond = threading.Condition()
        self.finished = False
        self.pending_error: MissionError | None = None
        self.rebooted = False
        self.sent_at = self.progress_at = self.start = 0.0
        self.backoff = 0
        self.retries = self.resends = self.ignored = 0
        self.waiter_wake_at = math.inf  # when the timer thread means to wake

    def on_reboot(self) -> None:
        """The vehicle restarted (receiver thread): what it was sending may be gone."""
        with self.cond:
            self.rebooted = True
            self.cond.notify_all()

    def _request(self, seq: int | None) -> None:
        port = self.port
        if seq is None:
            port.send("MISSION_REQUEST_LIST", target_system=port.system_id,
                      target_component=port.component_id, mission_type=int(self.mission_type))
        else:
            port.send("MISSION_REQUEST_INT", target_system=port.system_id,
                      target_component=port.component_id, seq=seq,
                      mission_type=int(self.mission_type))
        self.sent_at = time.monotonic()

    def _retry_s(self) -> float:
        if self.count is None:
            retry = count_interval(self.rtt, self.cfg, DOWNLOAD_COUNT_FLOOR_S) * 2 ** self.backoff
        else:
            retry = self.rtt.retry_after_s * RETRY_BACKOFF ** self.backoff  # one item late
        return min(retry, self.cfg.item_timeout_s)

    def _report(self) -> None:
        if self.progress and self.count is not None:
            total = _user_count(self.autopilot, self.count, self.mission_type)
            done = _user_count(self.autopilot, len(self.items), self.mission_type)
            self.progress(TransferProgress(self.phase, done, total))

    def run(self) -> tuple[list[MissionItem], TransferStats]:
        cfg, port = self.cfg, self.port
        reported: tuple[int | None, int] = (None, 0)
        with port.subscribe(*DOWNLOAD_TYPES, accept=from_vehicle(port), handler=self._feed):
            with self.cond:
                self.start = time.monotonic()
                self._request(None)
                self.progress_at = self.start
            while True:
                if (self.count, len(self.items)) != reported:
                    reported = (self.count, len(self.items))
                    self._report()
                check_cancel(self.cancel, port, self.mission_type, self.what)
                with self.cond:
                    if self.finished:
                        break
                    if self.rebooted:
                        raise MissionError(MissionResult.VEHICLE_REBOOTED, self.what)
                    now = time.monotonic()
                    wake = self.sent_at + self._retry_s()
                    if now < wake:
                        self.waiter_wake_at = min(wake, now + 0.05)
                        self.cond.wait(self.waiter_wake_at - now)
                        self.waiter_wake_at = math.inf
                        continue
                    if now - self.progress_at > cfg.item_timeout_s:
                        if self.pending_error is not None:
                            raise self.pending_error
                        self.retries += 1
                        self.progress_at = now
                        if self.retries > cfg.max_retries:
                            raise MissionError(MissionResult.TIMEOUT, f"{self.what} (no "
                                               f"answer after {cfg.max_retries} retries)")
                    self._request(None if self.count is None else len(self.items))
                    self.backoff = min(self.backoff + 1, 10)
                    self.resends += 1
        port.send("MISSION_ACK", target_system=port.system_id, target_component=port.component_id,
                  type=int(MissionResult.ACCEPTED), mission_type=int(self.mission_type))
        self._report()
        stats = TransferStats(_user_count(self.autopilot, len(self.items), self.mission_type),
                              time.monotonic() - self.start, self.resends, 0, self.ignored)
        return self.items, stats

    def _feed(self, msg: Message) -> None:
        """One message from the vehicle, on the receiver thread."""
        with self.cond:
            if self.finished:
                return
            if getattr(msg, "mission_type", 0) != int(self.mission_type):
                self.ignored += 1
                return
            now = time.monotonic()
            mtype = msg.get_type()
            if mtype == "MISSION_ACK":
                if msg.type == MissionResult.ACCEPTED:
                    self.ignored += 1  # stale: downloads end with *our* ACK
                else:
                    # Possibly the answer to a stale message of an earlier transfer: it ends
                    # the download only if nothing else comes (see the timeout in run()).
                    self.pending_error = ack_error(msg, self.what)
                return
            if mtype == "MISSION_COUNT":
                if self.count is not None:
                    self.ignored += 1
                    return
                self.count = msg.count
            elif self.count is None or msg.seq != len(self.items):
                self.ignored += 1  # an item before the count, a duplicate, or a late answer
                return
            else:
                self.items.append(item_from_message(msg))
            # After a re-send the answer may be to either copy: timing it from the last
            # one gives a lower bound, so losses never inflate the estimate.
            self.rtt.sample(now - self.sent_at)
            self.backoff = self.retries = 0
            self.pending_error = None
            self.progress_at = now
            if len(self.items) == self.count:
                self.finished = True
                self.cond.notify_all()
                return
            self._request(len(self.items))
            if self.sent_at + self._retry_s() < self.waiter_wake_at:
                self.cond.notify_all()  # the timer thread sleeps past the new deadline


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
