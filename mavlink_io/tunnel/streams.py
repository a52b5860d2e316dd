"""The receive side of the tunnel: one in-order, exactly-once stream per sender and session.

Pure bookkeeping, no I/O: :class:`InboundStreams` takes the DATA fragments of every
(sender, session) stream as they come (any order, duplicates, gaps), reassembles the
messages and hands them out in sequence order. :class:`mavlink_io.tunnel.endpoint.TunnelEndpoint`
calls it under its lock and acknowledges what it says to acknowledge.

    >>> from mavlink_io.tunnel.frames import fragment
    >>> streams = InboundStreams()
    >>> sender = Address(2, 191)
    >>> second = fragment(9, 2, 1, b"second")[0]
    >>> streams.take(sender, second).deliveries        # held: message 1 is missing
    []
    >>> taken = streams.take(sender, fragment(9, 1, 1, b"first")[0])
    >>> [d.data for d in taken.deliveries], streams.take(sender, second).verdict
    ([b'first', b'second'], 'duplicate')
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from mavlink_io.tunnel.frames import Reassembly, TunnelFrame
from mavlink_io.types import TunnelFormatError

#: A stream accepts sequences at most this far ahead of the next one it delivers; later
#: ones go unacknowledged (their sender retries) so a flood cannot grow our buffers.
RECEIVE_WINDOW = 1024


@dataclass(frozen=True, order=True)
class Address:
    """A MAVLink component: ``(system_id, component_id)``."""

    system_id: int
    component_id: int

    def __str__(self) -> str:
        return f"{self.system_id}/{self.component_id}"


@dataclass(frozen=True)
class Delivery:
    """One message received whole, in order: who sent it, in which session."""

    sender: Address
    session_id: int
    control: bool
    data: bytes


@dataclass(frozen=True)
class Taken:
    """What one fragment did: the messages it freed, whether to acknowledge it, and why.

    ``verdict``: ``"new"`` (stored), ``"duplicate"`` (already had it: acknowledge again),
    ``"out_of_window"`` or ``"malformed"`` (not acknowledged).
    """

    deliveries: list[Delivery]
    acknowledge: bool
    verdict: Literal["new", "duplicate", "out_of_window", "malformed"]
    problem: str = ""


@dataclass
class _Stream:
    next_sequence: int = 1
    partial: dict[int, Reassembly] = field(default_factory=dict)
    complete: dict[int, tuple[bool, bytes]] = field(default_factory=dict)


class InboundStreams:
    """Every (sender, session) stream of one endpoint (not thread-safe: lock around it)."""

    def __init__(self, window: int = RECEIVE_WINDOW) -> None:
        self.window = window
        self._streams: dict[tuple[Address, int], _Stream] = {}

    def take(self, sender: Address, frame: TunnelFrame) -> Taken:
        """Take one DATA fragment from ``sender``."""
        session = frame.session_id
        stream = self._streams.setdefault((sender, session), _Stream())
        deliveries: list[Delivery] = []
        if frame.base_sequence > stream.next_sequence:
            self._skip_to(sender, session, stream, frame.base_sequence, deliveries)
        sequence = frame.sequence
        if sequence >= stream.next_sequence + self.window:
            return Taken(deliveries, False, "out_of_window")
        if sequence < stream.next_sequence or sequence in stream.complete:
            return Taken(deliveries, True, "duplicate")
        try:
            whole = stream.partial.get(sequence)
            if whole is None:
                whole = stream.partial[sequence] = Reassembly(frame)
                done = whole.complete
            else:
                done = whole.add(frame)
        except TunnelFormatError as exc:
            return Taken(deliveries, False, "malformed", str(exc))
        if done:
            del stream.partial[sequence]
            stream.complete[sequence] = (whole.control, whole.message())
            self._deliver_in_order(sender, session, stream, deliveries)
        return Taken(deliveries, True, "new")

    def _skip_to(self, sender: Address, session: int, stream: _Stream, base: int,
                 deliveries: list[Delivery]) -> None:
        """The sender gave up what lies below ``base``: deliver what we hold, skip the rest."""
        for sequence in sorted(s for s in stream.complete if s < base):
            control, data = stream.complete.pop(sequence)
            deliveries.append(Delivery(sender, session, control, data))
        for sequence in [s for s in stream.partial if s < base]:
            del stream.partial[sequence]
        stream.next_sequence = base
        self._deliver_in_order(sender, session, stream, deliveries)

    @staticmethod
    def _deliver_in_order(sender: Address, session: int, stream: _Stream,
                          deliveries: list[Delivery]) -> None:
        while stream.next_sequence in stream.complete:
            control, data = stream.complete.pop(stream.next_sequence)
            deliveries.append(Delivery(sender, session, control, data))
            stream.next_sequence += 1
