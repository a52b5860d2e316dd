"""The link base class: a receiver thread, listeners, counts; and the socket selector loop.

Concrete links live in :mod:`~mavlink_io.links_udp`, :mod:`~mavlink_io.links_tcp` and
:mod:`~mavlink_io.links_serial`; open them with :func:`mavlink_io.links.open_link`.

Example:
    >>> LinkStats(bad_frames=2, unsigned_rejected=1).rejected_frames
    3
"""

from __future__ import annotations

import contextlib
import logging
import selectors
import socket
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, fields

from mavlink_io.connection_strings import LinkAddress
from mavlink_io.wire import CodecStats, MavCodec, Message, SigningConfig

_log = logging.getLogger(__name__)

Listener = Callable[[Message, "Link"], None]


def wait_until(predicate: Callable[[], object], timeout_s: float, poll_s: float = 0.005) -> bool:
    """Poll ``predicate`` until it is truthy or ``timeout_s`` passes; its last truth value."""
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll_s)


@dataclass(frozen=True)
class LinkStats:
    """Counts for one link: traffic, and frames refused (garbage, signing)."""

    frames_in: int = 0
    frames_out: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    bad_frames: int = 0
    unknown_frames: int = 0
    unsigned_rejected: int = 0
    bad_signature_rejected: int = 0
    replay_rejected: int = 0
    send_failures: int = 0
    listener_errors: int = 0

    @property
    def signing_rejected(self) -> int:
        """Frames refused by signing: unsigned, wrongly signed, or replayed."""
        return self.unsigned_rejected + self.bad_signature_rejected + self.replay_rejected

    @property
    def rejected_frames(self) -> int:
        """Every frame dropped on receipt: garbage, unknown ids, and signing refusals."""
        return self.bad_frames + self.unknown_frames + self.signing_rejected


def _sum_codec_stats(stats: list[CodecStats]) -> dict[str, int]:
    total = {f.name: 0 for f in fields(CodecStats)}
    for s in stats:
        for name in total:
            total[name] += getattr(s, name)
    return total


class Link(ABC):
    """One MAVLink 2 link. Open with :func:`open_link`; close with ``close()`` or ``with``."""

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        self.address = address
        self.codec = codec
        self._listeners: tuple[Listener, ...] = ()
        self._listeners_lock = threading.Lock()
        self._tx_lock = threading.Lock()
        self._closed = threading.Event()
        self._send_failures = 0
        self._listener_errors = 0
        self._thread = threading.Thread(target=self._run_guarded, daemon=True,
                                        name=f"mavlink-rx {address}")

    # --- public ---------------------------------------------------------------------

    @property
    def name(self) -> str:
        return str(self.address)

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def add_listener(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener(msg, link)`` for every message received; returns a remover."""
        with self._listeners_lock:
            self._listeners = (*self._listeners, listener)

        def remove() -> None:
            with self._listeners_lock:
                self._listeners = tuple(x for x in self._listeners if x is not listener)

        return remove

    def send(self, msg: Message, target_system: int = 0) -> bool:
        """Encode ``msg`` with this link's identity and send it; False if it could not go.

        ``target_system`` picks the peer on links with several (udpin, tcpin); 0 sends
        to all of them.
        """
        with self._tx_lock:
            frame = self.codec.encode(msg)
            return self._write_counted(frame, target_system)

    def send_frame(self, frame: bytes, target_system: int = 0) -> bool:
        """Send an already encoded frame unchanged (a router forwarding someone's frame)."""
        with self._tx_lock:
            return self._write_counted(frame, target_system)

    def set_signing(self, signing: SigningConfig | None) -> None:
        """Turn signing on or off for this link (both directions)."""
        with self._tx_lock:
            for codec in self._codecs():
                codec.set_signing(signing)

    @property
    def stats(self) -> LinkStats:
        total = _sum_codec_stats(self._codec_stats())
        # Outgoing counts come from the encoding codec only (decoders never encode).
        total["frames_out"] = self.codec.stats.frames_out
        total["bytes_out"] = self.codec.stats.bytes_out
        return LinkStats(**total, send_failures=self._send_failures,
                         listener_errors=self._listener_errors)

    def signing_rejects_by_system(self) -> dict[int, tuple[int, int]]:
        """Frames refused by signing on this link, per sender system id:
        ``(unsigned, badly signed or replayed)``."""
        total: dict[int, tuple[int, int]] = {}
        for codec in self._codecs():
            for sysid, (unsigned, bad) in list(codec.signing_rejects_by_system.items()):
                u, b = total.get(sysid, (0, 0))
                total[sysid] = (u + unsigned, b + bad)
        return total

    def close(self) -> None:
        """Stop the receiver thread and release the socket or port. Idempotent."""
        if self._closed.is_set():
            return
        self._closed.set()
        self._wake()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)
        self._release()

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"<{type(self).__name__} {self.name} {state}>"

    # --- for subclasses -------------------------------------------------------------

    def _start(self) -> None:
        self._thread.start()

    def _codecs(self) -> list[MavCodec]:
        return [self.codec]

    def _codec_stats(self) -> list[CodecStats]:
        return [c.stats for c in self._codecs()]

    def _deliver(self, messages: list[Message]) -> None:
        listeners = self._listeners
        for msg in messages:
            for listener in listeners:
                try:
                    listener(msg, self)
                except Exception:  # noqa: BLE001 - one bad listener must not kill the link
                    self._listener_errors += 1
                    _log.exception("listener failed on %s from %s", msg.get_type(), self.name)

    def _write_counted(self, frame: bytes, target_system: int) -> bool:
        try:
            ok = self._write(frame, target_system)
        except OSError as exc:
            _log.debug("send on %s failed: %s", self.name, exc)
            ok = False
        if not ok:
            self._send_failures += 1
        return ok

    def _run_guarded(self) -> None:
        try:
            self._run()
        except Exception:  # noqa: BLE001 - logged; the link then reports itself closed
            if not self._closed.is_set():
                _log.exception("receiver thread of %s stopped", self.name)
                self._closed.set()

    @abstractmethod
    def _run(self) -> None: ...

    @abstractmethod
    def _write(self, frame: bytes, target_system: int) -> bool: ...

    @abstractmethod
    def _wake(self) -> None: ...

    @abstractmethod
    def _release(self) -> None: ...


class _SocketLink(Link):
    """Shared selector loop for the socket links, woken by a socketpair on close."""

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        super().__init__(address, codec)
        self._selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._selector.register(self._wake_r, selectors.EVENT_READ, None)

    def _wake(self) -> None:
        with contextlib.suppress(OSError):
            self._wake_w.send(b"x")

    def _release(self) -> None:
        with contextlib.suppress(Exception):
            self._selector.close()
        for s in (self._wake_r, self._wake_w):
            s.close()

    def _select(self, timeout_s: float | None) -> list[selectors.SelectorKey]:
        ready = []
        for key, _ in self._selector.select(timeout_s):
            if key.fileobj is self._wake_r:
                with contextlib.suppress(OSError):
                    self._wake_r.recv(64)
                continue
            ready.append(key)
        return ready
