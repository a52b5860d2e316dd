"""Noticing that a vehicle rebooted: its time since boot went backwards.

Autopilots stamp most telemetry with ``time_boot_ms`` (SYSTEM_TIME, ATTITUDE,
GLOBAL_POSITION_INT, ...). It only grows while the autopilot runs, so a stamp well
below the last one means the autopilot started again. A small step back is tolerated:
a link may reorder frames sent close together, unless the boot instant it implies
(arrival time minus stamp) also moved later by more than the tolerance: a frame is not
overtaken by one sent half a second after it, but a vehicle that was up for only a
moment before rebooting looks just like that. Latency alone never looks like a reboot:
the stamp must go back as well.
A transfer in progress when the vehicle reboots is gone on the vehicle's side; the
transfer code listens here to fail with MissionResult.VEHICLE_REBOOTED instead of
waiting out its retries and reporting a plain timeout.

Example:
    >>> from mavlink_io.wire import build_message
    >>> watch = BootWatch()
    >>> seen = []
    >>> remove = watch.on_reboot(lambda: seen.append("rebooted"))
    >>> def attitude(ms):
    ...     return build_message("ATTITUDE", time_boot_ms=ms, roll=0.0, pitch=0.0,
    ...                          yaw=0.0, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0)
    >>> watch.observe(attitude(5_000)), watch.observe(attitude(4_900))  # reordered
    (False, False)
    >>> watch.observe(attitude(120), now_s=10.0), watch.reboots, seen
    (True, 1, ['rebooted'])
    >>> watch.observe(attitude(400), now_s=11.0)  # up 0.4 s when it rebooted again:
    False
    >>> watch.observe(attitude(30), now_s=12.0)  # boot instant 1.4 s later than the last
    True
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from mavlink_io.wire import Message

# A step back smaller than this is a reordered frame, not a reboot.
REORDER_TOLERANCE_MS = 500
# time_boot_ms is a uint32: it wraps after 49.7 days. A drop from the top of the range
# to the bottom is the wrap, not a reboot.
_UINT32_WRAP_MS = 1 << 32
_WRAP_MARGIN_MS = 60_000


class BootWatch:
    """Follows one vehicle's ``time_boot_ms``; counts reboots and tells listeners.

    ``observe`` runs on the receiver thread; listeners must be quick and not block.
    """

    def __init__(self, reorder_tolerance_ms: int = REORDER_TOLERANCE_MS) -> None:
        if reorder_tolerance_ms < 0:
            raise ValueError(f"reorder_tolerance_ms must be >= 0, got {reorder_tolerance_ms}")
        self.reorder_tolerance_ms = reorder_tolerance_ms
        self.reboots = 0
        self.time_boot_ms: int | None = None  # the highest stamp since the last boot
        self._received_s = 0.0  # when that stamp came (time.monotonic())
        self._listeners: tuple[Callable[[], None], ...] = ()
        self._lock = threading.Lock()

    def observe(self, msg: Message, now_s: float | None = None) -> bool:
        """Take one message from the vehicle's autopilot; True if it shows a reboot.
        ``now_s``: its arrival (``time.monotonic()`` if not given)."""
        stamp = getattr(msg, "time_boot_ms", None)
        if not isinstance(stamp, int):
            return False
        now_s = time.monotonic() if now_s is None else now_s
        with self._lock:
            last = self.time_boot_ms
            if last is None or stamp >= last:
                self.time_boot_ms, self._received_s = stamp, now_s
                return False
            wrapped = last > _UINT32_WRAP_MS - _WRAP_MARGIN_MS and stamp < _WRAP_MARGIN_MS
            if wrapped:
                self.time_boot_ms, self._received_s = stamp, now_s
                return False
            boot_moved_ms = 1000 * (now_s - self._received_s) + (last - stamp)
            if (last - stamp <= self.reorder_tolerance_ms
                    and boot_moved_ms <= self.reorder_tolerance_ms):
                return False  # an older frame overtaken on the way
            self.time_boot_ms, self._received_s = stamp, now_s
            self.reboots += 1
            listeners = self._listeners
        for listener in listeners:
            listener()
        return True

    def on_reboot(self, listener: Callable[[], None]) -> Callable[[], None]:
        """Call ``listener()`` on every reboot noticed from now on; returns a remover."""
        with self._lock:
            self._listeners = (*self._listeners, listener)

        def remove() -> None:
            with self._lock:
                self._listeners = tuple(x for x in self._listeners if x is not listener)

        return remove
