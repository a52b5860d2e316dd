"""The narrow waist between protocol code and a vehicle: send by name, subscribe by type.

Mission transfer and commands talk to a :class:`MessagePort` (a
:class:`~mavlink_io.vehicle.Vehicle` is one), so they know nothing of links, threads
or discovery. A :class:`Subscription` is a queue the receiver thread fills.

Example:
    >>> from mavlink_io.wire import build_message
    >>> subs = SubscriptionTable()
    >>> with subs.subscribe("MISSION_ACK") as acks:
    ...     subs.dispatch(build_message("MISSION_ACK", target_system=255,
    ...                                 target_component=190, type=0))
    ...     acks.get(timeout_s=0.1).type
    0
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from mavlink_io.wire import Message

MessageFilter = Callable[[Message], bool]


class Subscription:
    """Messages of some types, queued in arrival order until taken with :meth:`get`, or
    handed to ``handler`` at once on the receiver thread (protocol code that must answer
    without a thread switch; it must be quick and must not block)."""

    def __init__(self, types: frozenset[str], accept: MessageFilter | None,
                 on_close: Callable[[Subscription], None],
                 handler: Callable[[Message], None] | None = None) -> None:
        self.types = types
        self._accept = accept
        self._handler = handler
        self._queue: queue.SimpleQueue[Message] = queue.SimpleQueue()
        self._on_close = on_close
        self._closed = False

    def offer(self, msg: Message) -> None:
        """Take ``msg`` if this subscription wants it (called by the receiver thread)."""
        if self._closed or not (self._accept is None or self._accept(msg)):
            return
        if self._handler is not None:
            self._handler(msg)
        else:
            self._queue.put(msg)

    def get(self, timeout_s: float) -> Message | None:
        """The next message, or None after ``timeout_s`` (0 polls)."""
        try:
            if timeout_s <= 0:
                return self._queue.get_nowait()
            return self._queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def get_until(self, deadline_s: float) -> Message | None:
        """The next message before the ``time.monotonic()`` deadline, else None."""
        return self.get(max(0.0, deadline_s - time.monotonic()))

    def drain(self) -> list[Message]:
        out = []
        while (m := self.get(0)) is not None:
            out.append(m)
        return out

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._on_close(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SubscriptionTable:
    """Subscriptions by message type; ``dispatch`` runs on the receiver thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._by_type: dict[str, tuple[Subscription, ...]] = {}

    def subscribe(self, *types: str, accept: MessageFilter | None = None,
                  handler: Callable[[Message], None] | None = None) -> Subscription:
        sub = Subscription(frozenset(types), accept, self._remove, handler)
        with self._lock:
            for t in sub.types:
                self._by_type[t] = (*self._by_type.get(t, ()), sub)
        return sub

    def _remove(self, sub: Subscription) -> None:
        with self._lock:
            for t in sub.types:
                rest = tuple(s for s in self._by_type.get(t, ()) if s is not sub)
                if rest:
                    self._by_type[t] = rest
                else:
                    self._by_type.pop(t, None)

    def dispatch(self, msg: Message) -> None:
        for sub in self._by_type.get(msg.get_type(), ()):
            sub.offer(msg)


class MessagePort(Protocol):
    """What protocol code needs from a vehicle."""

    @property
    def system_id(self) -> int: ...

    @property
    def component_id(self) -> int: ...

    def send(self, name: str, **fields: Any) -> bool: ...

    def subscribe(self, *types: str, accept: MessageFilter | None = None,
                  handler: Callable[[Message], None] | None = None) -> Subscription: ...


@dataclass
class RttEstimator:
    """Round-trip time estimate (RFC 6298 style) and the retry interval it implies.

    Example:
        >>> rtt = RttEstimator(initial_retry_s=0.5, min_retry_s=0.005, max_retry_s=1.5)
        >>> for _ in range(20):
        ...     rtt.sample(0.002)
        >>> round(rtt.retry_after_s, 4)
        0.005
    """

    initial_retry_s: float = 0.5
    min_retry_s: float = 0.005
    max_retry_s: float = 1.5
    smoothed_s: float | None = None
    variation_s: float = 0.0
    samples: int = field(default=0)

    def sample(self, rtt_s: float) -> None:
        if rtt_s < 0:
            return
        self.samples += 1
        if self.smoothed_s is None:
            self.smoothed_s, self.variation_s = rtt_s, rtt_s / 2
            return
        self.variation_s = 0.75 * self.variation_s + 0.25 * abs(self.smoothed_s - rtt_s)
        self.smoothed_s = 0.875 * self.smoothed_s + 0.125 * rtt_s

    @property
    def retry_after_s(self) -> float:
        if self.smoothed_s is None:
            return self.initial_retry_s
        rto = 2.0 * self.smoothed_s + 4.0 * self.variation_s
        return min(self.max_retry_s, max(self.min_retry_s, rto))
