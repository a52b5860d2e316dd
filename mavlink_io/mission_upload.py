"""Mission upload, client side: driven by the vehicle's requests, never idle on a loss.

We send MISSION_COUNT (again, at the measured round-trip pace, until the first request
comes), then answer every MISSION_REQUEST_INT and legacy MISSION_REQUEST with the
MISSION_ITEM_INT asked for, until the final MISSION_ACK. Losses are not waited out:

- when the next request is late by the RTT-derived retry interval (growing on each
  repeat), the item last asked for is re-sent together with the one after it: a lost
  item or a lost request is recovered without waiting for the vehicle's own timer.
  Autopilots ignore a duplicate of the item just received (ArduPilot answers it with
  MAV_MISSION_INVALID_SEQUENCE and carries on, which we tolerate) and take the next
  item unasked. The *last* item is repeated only to autopilots that take a late repeat
  (PX4); otherwise a missing final ACK is settled by the read-back.
- a re-request is answered, except when it crosses our answer to the same request
  (it comes within half a retry interval of it), and a frame the link duplicated (same
  MAVLink header sequence number) is answered once: otherwise one duplicate would make
  every later item go twice.
- other-type and stale messages are ignored. Mid-transfer, a MISSION_ACK with
  MAV_MISSION_DENIED, INVALID_SEQUENCE or ERROR is most often the vehicle's answer to a
  stale message (a late request of our previous download, a duplicate item): it fails
  the upload only if no request follows within the phase's timeout.

Example (``vehicle`` from a GroundStation)::

    stats = upload_items(vehicle, items, MissionType.MISSION, vehicle.autopilot)
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence

from mavlink_io.autopilots import Autopilot
from mavlink_io.boot_watch import BootWatch
from mavlink_io.mission_items import check_items, item_to_fields
from mavlink_io.ports import MessagePort, RttEstimator
from mavlink_io.transfer_common import (
    RETRY_BACKOFF,
    UPLOAD_TYPES,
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
    boot: BootWatch | None = None,
) -> TransferStats:
    """Upload ``items`` (user items, numbered from 0) as the vehicle's ``mission_type`` list.

    The autopilot module adds ArduPilot's home slot. Raises :class:`MissionError` with
    the vehicle's MISSION_ACK code, TIMEOUT, OPERATION_CANCELLED, or VEHICLE_REBOOTED
    when ``boot`` (the vehicle's :class:`BootWatch`) sees it restart mid-transfer.
    """
    cfg = config or TransferConfig()
    check_items(items, mission_type)
    wire_items = autopilot.to_vehicle_list(list(items), mission_type, home)
    upload = _Upload(port, wire_items, len(items), mission_type, autopilot, cfg, progress,
                     cancel, rtt or RttEstimator(cfg.count_timeout_s, cfg.min_retry_s,
                                                 cfg.item_timeout_s))
    if boot is None:
        return upload.run()
    remove = boot.on_reboot(upload.on_reboot)
    try:
        return upload.run()
    finally:
        remove()


class _Upload:
    def __init__(self, port: MessagePort, wire_items: list[MissionItem], user_count: int,
                 mission_type: MissionType, autopilot: Autopilot, cfg: TransferConfig,
                 progress: ProgressCallback | None, cancel: threading.Event | None,
                 rtt: RttEstimator) -> None:
        self.port, self.items, self.user_count = port, wire_items, user_count
        self.mission_type, self.autopilot, self.cfg = mission_type, autopilot, cfg
        self.progress, self.cancel, self.rtt = progress, cancel, rtt
        self.total = len(wire_items)
        self.what = (f"uploading {user_count} {mission_type.name.lower()} items to vehicle "
                     f"{port.system_id}")
        self.highest_sent = -1  # the highest item sent (possibly ahead of any request)
        self.highest_requested = -1  # the highest item the vehicle has asked for
        self.requested = False
        self.sent_at: dict[int, float] = {}
        self.newest_resent = False
        self.last_request_key: tuple[int, int] | None = None
        self.pending_error: MissionError | None = None
        self.retries = 0
        self.resends = self.items_resent = self.ignored = 0
        self.done_items = 0  # user items sent at least once (progress)
        self.cond = threading.Condition()
        self.outcome: TransferStats | MissionError | None = None
        self.start = self.count_sent_at = self.progress_at = 0.0
        self.count_resent = False
        self.rto = 0.0
        self.next_resend_at: float | None = None
        self.waiter_wake_at = math.inf  # when the timer thread means to wake

    # --- sending ------------------------------------------------------------------------

    def _send_count(self) -> None:
        self.port.send("MISSION_COUNT", target_system=self.port.system_id,
                       target_component=self.port.component_id, count=self.total,
                       mission_type=int(self.mission_type))

    def _send_item(self, seq: int, now: float) -> None:
        self.port.send("MISSION_ITEM_INT", **item_to_fields(
            self.items[seq], self.port.system_id, self.port.component_id))
        self.sent_at[seq] = now

    def _early_resend_allowed(self) -> bool:
        if not self.cfg.early_resend or self.highest_requested < 0:
            return False
        return self.highest_requested < self.total - 1 or self.autopilot.final_item_resend_ok

    def _early_resend(self, now: float) -> None:
        """The next request is late: re-send the item last asked for, and the one after it.

        Either the item was lost (the copy recovers it) or the vehicle's next request was
        (the item after it is exactly what the vehicle waits for). Every autopilot takes
        an item it has not asked for yet when it is the next one (and ignores or NACKs
        one further ahead, which never goes out). The last item goes ahead at most once
        to autopilots that must not see it repeated.
        """
        k = self.highest_requested
        self._send_item(k, now)
        self.newest_resent = True
        ahead = k + 1
        if ahead < self.total and (ahead < self.total - 1 or ahead not in self.sent_at
                                   or self.autopilot.final_item_resend_ok):
            self._send_item(ahead, now)
            self.highest_sent = max(self.highest_sent, ahead)

    def on_reboot(self) -> None:
        """The vehicle restarted (receiver thread): it forgot this transfer, so stop now."""
        with self.cond:
            if self.outcome is None:
                self.outcome = MissionError(MissionResult.VEHICLE_REBOOTED, self.what)
                self.cond.notify_all()

    def _report(self, done: int) -> None:
        if self.progress:
            self.progress(TransferProgress("upload", min(max(done, 0), self.user_count),
                                           self.user_count))

    def _stats(self, ack_missing: bool = False) -> TransferStats:
        return TransferStats(self.user_count, time.monotonic() - self.start, self.resends,
                             self.items_resent, self.ignored, ack_missing)

    # --- the loop -----------------------------------------------------------------------
    #
    # Requests are answered on the receiver thread (``_feed``), with no thread switch in
    # the way; this thread only keeps time: count re-sends, early item re-sends, the
    # phase timeouts, cancellation and progress reports.

    def run(self) -> TransferStats:
        cfg, port = self.cfg, self.port
        self.start = start = time.monotonic()
        self._report(0)
        reported = 0
        with port.subscribe(*UPLOAD_TYPES, accept=from_vehicle(port), handler=self._feed):
            with self.cond:
                self._send_count()
                self.count_sent_at = start
                self.rto = count_interval(self.rtt, cfg)
                self.progress_at = start
                self.next_resend_at = start + self.rto
            while True:
                if self.done_items != reported:
                    reported = self.done_items
                    self._report(reported)
                check_cancel(self.cancel, port, self.mission_type, self.what)
                with self.cond:
                    if self.outcome is not None:
                        break
                    now = time.monotonic()
                    wake = min(self._phase_deadline(), self.next_resend_at or math.inf)
                    if now >= wake:
                        self._on_timer(now)
                        continue
                    self.waiter_wake_at = min(wake, now + 0.05)
                    self.cond.wait(self.waiter_wake_at - now)
                    self.waiter_wake_at = math.inf
        if isinstance(self.outcome, MissionError):
            raise self.outcome
        assert self.outcome is not None
        if not self.outcome.ack_missing:
            self._report(self.user_count)
        return self.outcome

    def _phase_deadline(self) -> float:
        cfg = self.cfg
        if not self.requested:
            return self.progress_at + cfg.count_timeout_s
        if self.highest_sent == self.total - 1:
            return self.progress_at + cfg.ack_timeout_s
        return self.progress_at + cfg.item_timeout_s

    def _on_timer(self, now: float) -> None:
        """A deadline passed (called with ``cond`` held)."""
        cfg = self.cfg
        if now >= self._phase_deadline():
            if self.pending_error is not None:
                self.outcome = self.pending_error  # the vehicle meant it: it stopped
            elif self.requested and self.highest_sent == self.total - 1:
                # The last item went out and no ACK came (it, or the item, was lost):
                # the read-back decides whether the upload took.
                self.outcome = self._stats(ack_missing=True)
            else:
                self.retries += 1
                if self.retries > cfg.max_retries:
                    self.outcome = MissionError(MissionResult.TIMEOUT, f"{self.what} (no "
                                                f"answer after {cfg.max_retries} retries)")
                    return
                self.progress_at = now
                if not self.requested:
                    self._send_count()
                    self.count_resent = True
                    self.resends += 1
                    self.next_resend_at = now + self.rto
            return
        if self.next_resend_at is not None and now >= self.next_resend_at:
            if not self.requested:
                self._send_count()
                self.count_resent = True
            else:
                self._early_resend(now)
            self.resends += 1
            self.rto = min(RETRY_BACKOFF * self.rto, cfg.item_timeout_s)
            self.next_resend_at = now + self.rto
            if self.requested and not self._early_resend_allowed():
                self.next_resend_at = None

    def _feed(self, msg: Message) -> None:
        """One message from the vehicle, on the receiver thread."""
        with self.cond:
            if self.outcome is not None:
                return
            now = time.monotonic()
            if not self.requested and not self.count_resent and msg.get_type() != "MISSION_ACK":
                self.rtt.sample(now - self.count_sent_at)  # a clean sample: one count, one answer
            try:
                outcome = self._on_message(msg, now)
            except MissionError as exc:
                self.outcome = exc
                self.cond.notify_all()
                return
            if outcome == "done":
                self.outcome = self._stats()
                self.cond.notify_all()
            elif outcome == "new":
                self.progress_at = now
                self.rto = self.rtt.retry_after_s
                self.next_resend_at = now + self.rto if self._early_resend_allowed() else None
                if self.next_resend_at is not None and self.next_resend_at < self.waiter_wake_at:
                    self.cond.notify_all()  # the timer thread sleeps past the new deadline

    def _on_message(self, msg: Message, now: float) -> str:
        """Handle one vehicle message: "done", "new" (a new item went out) or ""."""
        if getattr(msg, "mission_type", 0) != int(self.mission_type):
            self.ignored += 1
            return ""
        if msg.get_type() == "MISSION_ACK":
            return self._on_ack(msg)
        seq = msg.seq
        key = (msg.get_seq(), seq)
        if key == self.last_request_key or seq >= self.total or seq > self.highest_sent + 1:
            self.ignored += 1  # a link duplicate, or a request outside the list
            return ""
        self.last_request_key = key
        self.requested = True
        recently_sent = now - self.sent_at.get(seq, -math.inf) < 0.5 * self.rtt.retry_after_s
        if seq <= self.highest_requested:
            if recently_sent:
                self.ignored += 1  # crossed our answer (or early re-send) on the way
                return ""
            self.items_resent += 1
            self._send_item(seq, now)
            if seq == self.highest_requested:
                self.newest_resent = True
            return ""
        if self.highest_requested >= 0:
            # After a re-send the answer may be to either copy; time it from the last one,
            # a lower bound, so that losses never inflate the estimate (the count exchange,
            # never re-sent quickly, corrects an estimate that is too low).
            self.rtt.sample(now - self.sent_at[self.highest_requested])
        self.highest_requested = seq
        self.newest_resent = False
        self.retries = 0
        self.pending_error = None
        if seq > self.highest_sent or not recently_sent:
            self._send_item(seq, now)  # (not when it just went out ahead of this request)
        self.highest_sent = max(self.highest_sent, seq)
        self.done_items = min(max(self.autopilot.user_seq(seq, self.mission_type) + 1, 0),
                              self.user_count)
        return "new"

    def _on_ack(self, ack: Message) -> str:
        if ack.type == MissionResult.ACCEPTED:
            if self.highest_sent == self.total - 1:
                return "done"
            self.ignored += 1  # a stale ACK from an earlier transaction
            return ""
        if ack.type in _SUSPECT_MID_TRANSFER:
            # ArduPilot answers a duplicate item with INVALID_SEQUENCE and a late request
            # of our previous download with DENIED, PX4 a stray message with ERROR; all
            # while carrying on with this upload. Believe it only if no request follows
            # (within the count timeout before the first request, an item timeout after).
            self.pending_error = ack_error(ack, self.what)
            return ""
        raise ack_error(ack, self.what)


_SUSPECT_MID_TRANSFER = frozenset({MissionResult.DENIED, MissionResult.INVALID_SEQUENCE,
                                   MissionResult.ERROR})
