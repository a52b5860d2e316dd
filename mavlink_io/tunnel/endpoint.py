"""Reliable, ordered messages between MAVLink components, carried in TUNNEL frames.

A :class:`TunnelEndpoint` sits on one or more :class:`mavlink_io.links.Link` objects (an
agent has one link to its vehicle; the ground station one per vehicle) and offers
``send(to, session_id, data)`` / ``receive(timeout_s)``. Under it (frame layout in
:mod:`mavlink_io.tunnel.frames` and ``docs/onboard-wire-format.md``):

* **Addressing.** Every message goes to one component, ``TUNNEL.target_system`` /
  ``target_component``; whatever routes MAVLink on the way (an autopilot, the ground
  station's :class:`mavlink_io.router.Router`) forwards it by target. Frames that are not
  for us, not of our payload type, or from ourselves are ignored.
* **Fragmentation.** Messages longer than one payload are cut into up to 255 fragments
  and reassembled in any order.
* **Acknowledgement and retransmission.** The receiver acknowledges every DATA fragment,
  duplicates included (the first ACK may have been lost). The sender resends an
  unacknowledged fragment after the retry interval of that peer (RFC 6298 smoothed RTT,
  sampled only from fragments sent once: Karn's rule), doubling it at each resend up
  to ``max_timeout_s``. After ``max_sends`` sends of one fragment the message is given up
  (the resend budget): counted, reported by :meth:`TunnelEndpoint.abandoned`, and the
  peer is told through ``base_sequence`` not to wait for it.
* **Order and duplicates.** Each (sender, receiver, session) is one stream numbered from
  1; messages are delivered exactly once, in sequence order (a negotiation needs a
  ``Withdraw`` before the move that follows it).
* **Sessions.** Every frame carries the session id; :meth:`TunnelEndpoint.accept_sessions`
  limits which are answered, so frames of an old negotiation still bouncing around are
  ignored (neither acknowledged nor delivered).
* **Signing.** Signing is the links' (MAVLink 2 signing with the fleet key): a signed
  link drops unsigned and wrongly signed frames before we see them. With
  ``require_signed`` the endpoint also refuses any TUNNEL frame that arrives without a
  signature, whatever the link's set-up.

Example (two components on loopback)::

    >>> from mavlink_io.links import open_link
    >>> with open_link("udpin:127.0.0.1:0", system_id=255, component_id=190) as ground, \\
    ...      open_link(f"udpout:127.0.0.1:{ground.local_port}", system_id=1,
    ...                component_id=191) as board:
    ...     with TunnelEndpoint([ground]) as g, TunnelEndpoint([board]) as b:
    ...         sequence = b.send(Address(255, 190), session_id=9, data=b"hello" * 40)
    ...         got = g.receive(timeout_s=2.0)
    ...         (sequence, got.sender, got.session_id, len(got.data), b.flush(2.0))
    (1, Address(system_id=1, component_id=191), 9, 200, True)
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, fields

from mavlink_io.links import Link
from mavlink_io.ports import RttEstimator
from mavlink_io.tunnel.frames import (
    TUNNEL_PAYLOAD_BYTES,
    TUNNEL_PAYLOAD_TYPE,
    TunnelFrame,
    fragment,
)
from mavlink_io.tunnel.retransmit import RetransmitPolicy
from mavlink_io.tunnel.streams import Address, Delivery, InboundStreams
from mavlink_io.types import TunnelFormatError, TunnelSetupError
from mavlink_io.wire import Message, frame_signed

_log = logging.getLogger(__name__)

#: MAV_COMP_ID_ONBOARD_COMPUTER: the component id of an on-board agent.
ONBOARD_COMPONENT_ID = 191

__all__ = ["ONBOARD_COMPONENT_ID", "Address", "Delivery", "RetransmitPolicy", "TunnelEndpoint",
           "TunnelStats"]
@dataclass
class TunnelStats:
    """Counts of one endpoint (a snapshot from :attr:`TunnelEndpoint.stats`)."""

    messages_sent: int = 0
    fragments_sent: int = 0
    retransmissions: int = 0
    acks_sent: int = 0
    acks_received: int = 0
    messages_delivered: int = 0
    duplicates: int = 0
    messages_abandoned: int = 0
    stale_session_frames: int = 0
    unsigned_rejected: int = 0
    malformed_frames: int = 0
    out_of_window: int = 0
    send_failures: int = 0
    payload_bytes_sent: int = 0


@dataclass
class _Outgoing:
    """One message in flight to one peer."""

    to: Address
    session_id: int
    sequence: int
    frames: list[TunnelFrame]
    sends: list[int]
    due_s: list[float]
    first_sent_s: list[float]
    unacked: set[int] = field(default_factory=set)


class TunnelEndpoint:
    """Reliable ordered messages over ``links`` (see the module docstring).

    Our address is the links' identity (all links must share it). ``require_signed``
    refuses unsigned TUNNEL frames. Use as a context manager; closing stops the resend
    thread and detaches from the links (which stay open: they belong to the caller).
    """

    def __init__(
        self,
        links: Sequence[Link],
        *,
        policy: RetransmitPolicy | None = None,
        require_signed: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        links = list(links)
        if not links:
            raise TunnelSetupError("a tunnel endpoint needs at least one link")
        identities = {(link.codec.system_id, link.codec.component_id) for link in links}
        if len(identities) != 1:
            raise TunnelSetupError(
                f"the links speak as different components {sorted(identities)}; open them "
                "all with the same system_id and component_id")
        ((system_id, component_id),) = identities
        self.address = Address(system_id, component_id)
        self.policy = policy or RetransmitPolicy()
        self.require_signed = require_signed
        self._clock = clock
        self._links = links
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._routes: dict[int, Link] = {}
        self._rtt: dict[Address, RttEstimator] = {}
        self._next_sequence: dict[tuple[Address, int], int] = {}
        self._outgoing: dict[tuple[Address, int, int], _Outgoing] = {}
        self._inbound = InboundStreams()
        self._accepted: frozenset[int] | None = None
        self._abandoned: list[tuple[Address, int, int]] = []
        self._stats = TunnelStats()
        self._inbox: queue.Queue[Delivery] = queue.Queue()
        self._closed = False
        self._removers = [link.add_listener(self._on_message) for link in links]
        self._thread = threading.Thread(target=self._resend_loop, daemon=True,
                                        name=f"tunnel {self.address} resend")
        self._thread.start()

    # --- public ---------------------------------------------------------------------

    def accept_sessions(self, session_ids: Iterable[int] | None) -> None:
        """Answer only these sessions from now on (``None``: any session)."""
        with self._lock:
            self._accepted = None if session_ids is None else frozenset(session_ids)

    def send(self, to: Address, session_id: int, data: bytes, *, control: bool = False) -> int:
        """Queue one message for ``to``; returns its sequence number in that stream.

        The first fragments go out at once; resends follow from the endpoint's thread.
        Raises TunnelFormatError for an empty or too long message.
        """
        now = self._clock()
        with self._lock:
            if self._closed:
                raise TunnelSetupError("the tunnel endpoint is closed; open a new one")
            key = (to, session_id)
            sequence = self._next_sequence.get(key, 1)
            frames = fragment(session_id, sequence, sequence, data, control)
            self._next_sequence[key] = sequence + 1
            count = len(frames)
            timeout = self._timeout_s(to, 1)
            out = _Outgoing(to, session_id, sequence, frames, [1] * count,
                            [now + timeout] * count, [now] * count, set(range(count)))
            self._outgoing[(to, session_id, sequence)] = out
            base = self._base_sequence(to, session_id)
            batch = [self._with_base(f, base) for f in frames]
            self._stats.messages_sent += 1
            self._changed.notify_all()
        for frame in batch:
            self._transmit(to, frame)
        return sequence

    def receive(self, timeout_s: float) -> Delivery | None:
        """The next message delivered, waiting up to ``timeout_s``; None if none came."""
        try:
            return self._inbox.get(timeout=max(0.0, timeout_s))
        except queue.Empty:
            return None

    def pending(self, to: Address | None = None) -> int:
        """Messages not yet acknowledged (to ``to``, or to anyone)."""
        with self._lock:
            return sum(1 for out in self._outgoing.values() if to is None or out.to == to)

    def flush(self, timeout_s: float) -> bool:
        """Wait until every message sent is acknowledged or given up; False on timeout."""
        deadline = self._clock() + timeout_s
        with self._changed:
            while self._outgoing:
                left = deadline - self._clock()
                if left <= 0:
                    return False
                self._changed.wait(min(left, 0.05))
        return True

    def cancel(self, to: Address) -> int:
        """Stop resending to ``to`` (a peer given up on); returns the messages dropped.

        They count as abandoned; a later message to ``to`` tells it not to wait for them.
        """
        with self._changed:
            keys = [key for key in self._outgoing if key[0] == to]
            for key in keys:
                del self._outgoing[key]
                self._abandoned.append(key)
            self._stats.messages_abandoned += len(keys)
            self._changed.notify_all()
        return len(keys)

    def abandoned(self) -> list[tuple[Address, int, int]]:
        """``(peer, session, sequence)`` of every message given up after the resend budget."""
        with self._lock:
            return list(self._abandoned)

    def route_of(self, system_id: int) -> Link | None:
        """The link a system was last heard on (None if not heard yet)."""
        with self._lock:
            return self._routes.get(system_id)

    @property
    def stats(self) -> TunnelStats:
        with self._lock:
            return TunnelStats(**{f.name: getattr(self._stats, f.name)
                                  for f in fields(TunnelStats)})

    def close(self) -> None:
        """Stop resending and detach from the links. Idempotent."""
        with self._changed:
            if self._closed:
                return
            self._closed = True
            self._changed.notify_all()
        for remove in self._removers:
            remove()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)

    def __enter__(self) -> TunnelEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- sending --------------------------------------------------------------------

    def _timeout_s(self, to: Address, sends: int) -> float:
        policy = self.policy
        rtt = self._rtt.get(to)
        base = rtt.retry_after_s if rtt is not None else policy.first_timeout_s
        return min(policy.max_timeout_s, base * policy.backoff ** (sends - 1))

    def _base_sequence(self, to: Address, session_id: int) -> int:
        waiting = [seq for (peer, session, seq) in self._outgoing
                   if peer == to and session == session_id]
        if waiting:
            return min(waiting)
        return self._next_sequence.get((to, session_id), 1)

    @staticmethod
    def _with_base(frame: TunnelFrame, base: int) -> TunnelFrame:
        return TunnelFrame(frame.flags, frame.session_id, frame.sequence, frame.fragment_index,
                           frame.fragment_count, min(base, frame.sequence), frame.data)

    def _transmit(self, to: Address, frame: TunnelFrame, via: Link | None = None) -> None:
        payload = frame.encode()
        with self._lock:
            route = via or self._routes.get(to.system_id)
            if frame.is_ack:
                self._stats.acks_sent += 1
            else:
                self._stats.fragments_sent += 1
            self._stats.payload_bytes_sent += len(payload)
        links = [route] if route is not None else self._links
        ok = False
        for link in links:
            if link.closed:
                continue
            msg = link.codec.build(
                "TUNNEL", target_system=to.system_id, target_component=to.component_id,
                payload_type=TUNNEL_PAYLOAD_TYPE, payload_length=len(payload),
                payload=list(payload.ljust(TUNNEL_PAYLOAD_BYTES, b"\0")))
            ok = link.send(msg, target_system=to.system_id) or ok
        if not ok:
            with self._lock:
                self._stats.send_failures += 1

    def _resend_loop(self) -> None:
        while True:
            batch: list[tuple[Address, TunnelFrame]] = []
            with self._changed:
                if self._closed:
                    return
                now = self._clock()
                next_due = now + 1.0
                for key, out in list(self._outgoing.items()):
                    due = [i for i in out.unacked if out.due_s[i] <= now]
                    if any(out.sends[i] >= self.policy.max_sends for i in due):
                        self._abandon(key, out)
                        continue
                    base = self._base_sequence(out.to, out.session_id) if due else 0
                    for i in due:
                        out.sends[i] += 1
                        out.due_s[i] = now + self._timeout_s(out.to, out.sends[i])
                        batch.append((out.to, self._with_base(out.frames[i], base)))
                        self._stats.retransmissions += 1
                    if out.unacked:
                        next_due = min(next_due, min(out.due_s[i] for i in out.unacked))
                if not batch:
                    self._changed.wait(max(0.002, next_due - now))
            for to, frame in batch:
                self._transmit(to, frame)

    def _abandon(self, key: tuple[Address, int, int], out: _Outgoing) -> None:
        del self._outgoing[key]
        self._abandoned.append(key)
        self._stats.messages_abandoned += 1
        self._changed.notify_all()
        _log.info("tunnel %s gave up message %d of session %d to %s after %d sends",
                  self.address, out.sequence, out.session_id, out.to, self.policy.max_sends)

    # --- receiving ------------------------------------------------------------------

    def _on_message(self, msg: Message, link: Link) -> None:
        src = Address(msg.get_srcSystem(), msg.get_srcComponent())
        if src == self.address:
            return  # our own frame echoed back by a router or a shared medium
        with self._lock:
            self._routes[src.system_id] = link
        if msg.get_type() != "TUNNEL" or msg.payload_type != TUNNEL_PAYLOAD_TYPE:
            return
        if msg.target_system != self.address.system_id or \
                msg.target_component not in (self.address.component_id, 0):
            return  # for another component: a router forwards it, not us
        if self.require_signed and not frame_signed(bytes(msg.get_msgbuf())):
            with self._lock:
                self._stats.unsigned_rejected += 1
            return
        length = min(int(msg.payload_length), TUNNEL_PAYLOAD_BYTES)
        try:
            frame = TunnelFrame.decode(bytes(msg.payload[:length]))
        except TunnelFormatError as exc:
            with self._lock:
                self._stats.malformed_frames += 1
            _log.debug("tunnel %s: bad frame from %s: %s", self.address, src, exc)
            return
        if frame.is_ack:
            self._on_ack(src, frame)
        else:
            self._on_data(src, frame, link)

    def _on_ack(self, src: Address, frame: TunnelFrame) -> None:
        with self._changed:
            self._stats.acks_received += 1
            key = (src, frame.session_id, frame.sequence)
            out = self._outgoing.get(key)
            if out is None or frame.fragment_index not in out.unacked or \
                    frame.fragment_count != len(out.frames):
                return
            index = frame.fragment_index
            out.unacked.discard(index)
            if out.sends[index] == 1:  # Karn: a resent fragment's ACK is ambiguous
                rtt = self._rtt.setdefault(src, RttEstimator(
                    initial_retry_s=self.policy.first_timeout_s,
                    min_retry_s=self.policy.min_timeout_s,
                    max_retry_s=self.policy.max_timeout_s))
                rtt.sample(self._clock() - out.first_sent_s[index])
            if not out.unacked:
                del self._outgoing[key]
                self._changed.notify_all()

    def _on_data(self, src: Address, frame: TunnelFrame, link: Link) -> None:
        with self._lock:
            if self._accepted is not None and frame.session_id not in self._accepted:
                self._stats.stale_session_frames += 1
                return
            taken = self._inbound.take(src, frame)
            stats = self._stats
            if taken.verdict == "duplicate":
                stats.duplicates += 1
            elif taken.verdict == "out_of_window":
                stats.out_of_window += 1
            elif taken.verdict == "malformed":
                stats.malformed_frames += 1
                _log.debug("tunnel %s: %s", self.address, taken.problem)
            stats.messages_delivered += len(taken.deliveries)
            # Under the lock: with several links (several receiver threads) the order of
            # one stream's deliveries must still be its sequence order.
            for delivery in taken.deliveries:
                self._inbox.put(delivery)
        if taken.acknowledge:
            self._transmit(src, frame.ack(), via=link)
