"""Links: a socket or serial port carrying MAVLink 2 frames, with a receiver thread.

Each link owns a :class:`~mavlink_io.wire.MavCodec` (our identity on that link, its
signing set-up and its rejection counts) and calls its listeners from its receiver
thread with every message that decodes. ``send`` may be called from any thread.

Example:
    >>> with open_link("udpin:127.0.0.1:0") as ground, \\
    ...      open_link(f"udpout:127.0.0.1:{ground.local_port}", system_id=1,
    ...                component_id=1) as vehicle:
    ...     got = []
    ...     _ = ground.add_listener(lambda msg, link: got.append(msg.get_type()))
    ...     sent = vehicle.send(vehicle.codec.build("HEARTBEAT", type=2, autopilot=3,
    ...                         base_mode=0, custom_mode=0, system_status=4, mavlink_version=3))
    ...     wait_until(lambda: got, timeout_s=2.0)
    ...     got
    True
    ['HEARTBEAT']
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

from mavlink_io.connection_strings import (
    ConnectionStringError,
    LinkAddress,
    LinkError,
    parse_connection_string,
)
from mavlink_io.wire import CodecStats, MavCodec, Message, SigningConfig

_log = logging.getLogger(__name__)

Listener = Callable[[Message, "Link"], None]

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER, what QGroundControl uses

__all__ = ["ConnectionStringError", "Link", "LinkAddress", "LinkError", "LinkStats",
           "open_link", "parse_connection_string", "wait_until"]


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


class UdpLink(_SocketLink):
    """udpin (listen; peers learnt from who speaks) and udpout (send to a fixed address)."""

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        super().__init__(address, codec)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self._peers_lock = threading.Lock()
        self._peers: dict[tuple[str, int], float] = {}
        self._system_peer: dict[int, tuple[str, int]] = {}
        try:
            if address.kind == "udpin":
                self._sock.bind((address.host, address.port))
            else:
                self._sock.bind(("0.0.0.0", 0))
                self._fixed_peer = (socket.gethostbyname(address.host), address.port)
        except OSError as exc:
            self._sock.close()
            super()._release()
            raise LinkError(f"cannot open {address}: {exc.strerror or exc}; check the address "
                            "and that no other program holds the port") from None
        self._sock.setblocking(False)
        self._selector.register(self._sock, selectors.EVENT_READ, None)
        self._start()

    @property
    def local_port(self) -> int:
        """The UDP port this link is bound to (the one chosen for port 0)."""
        return self._sock.getsockname()[1]

    @property
    def peers(self) -> list[tuple[str, int]]:
        """Remote addresses heard from (udpin) or the fixed one (udpout)."""
        if self.address.kind == "udpout":
            return [self._fixed_peer]
        with self._peers_lock:
            return list(self._peers)

    def _run(self) -> None:
        while not self._closed.is_set():
            for _key in self._select(None):
                while True:
                    try:
                        data, addr = self._sock.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        if self._closed.is_set():
                            return
                        break  # ICMP errors surface here on some systems; keep going
                    messages = self.codec.decode_datagram(data)
                    if self.address.kind == "udpin" and messages:
                        self._learn(addr, messages)
                    self._deliver(messages)

    def _learn(self, addr: tuple[str, int], messages: list[Message]) -> None:
        with self._peers_lock:
            self._peers[addr] = time.monotonic()
            for m in messages:
                self._system_peer[m.get_srcSystem()] = addr

    def _write(self, frame: bytes, target_system: int) -> bool:
        if self.address.kind == "udpout":
            return self._sock.sendto(frame, self._fixed_peer) == len(frame)
        with self._peers_lock:
            addr = self._system_peer.get(target_system) if target_system else None
            targets = [addr] if addr else list(self._peers)
        if not targets:
            return False  # nobody has spoken to this udpin link yet
        ok = True
        for t in targets:
            ok = self._sock.sendto(frame, t) == len(frame) and ok
        return ok

    def _release(self) -> None:
        self._sock.close()
        super()._release()


class TcpClientLink(_SocketLink):
    """tcp: connect out; reconnect in the background when the peer goes away."""

    def __init__(self, address: LinkAddress, codec: MavCodec,
                 connect_timeout_s: float = 5.0, reconnect_interval_s: float = 1.0) -> None:
        super().__init__(address, codec)
        self._reconnect_interval_s = reconnect_interval_s
        self._sock: socket.socket | None = None
        self.reconnects = 0
        try:
            self._sock = socket.create_connection((address.host, address.port),
                                                  timeout=connect_timeout_s)
        except OSError as exc:
            super()._release()
            raise LinkError(f"cannot connect to {address}: {exc.strerror or exc}; is the "
                            "vehicle (or SITL) running and listening there?") from None
        self._adopt(self._sock)
        self._start()

    @property
    def connected(self) -> bool:
        return self._sock is not None

    def _adopt(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        self._selector.register(sock, selectors.EVENT_READ, None)

    def _drop(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            with contextlib.suppress(Exception):
                self._selector.unregister(sock)
            sock.close()

    def _run(self) -> None:
        while not self._closed.is_set():
            if self._sock is None:
                if self._select(self._reconnect_interval_s) or self._closed.is_set():
                    continue
                try:
                    sock = socket.create_connection((self.address.host, self.address.port),
                                                    timeout=self._reconnect_interval_s)
                except OSError:
                    continue
                self.codec.decode_datagram(b"")  # a new stream: forget any partial frame
                self._adopt(sock)
                self._sock = sock
                self.reconnects += 1
                continue
            for _key in self._select(None):
                try:
                    data = self._sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    data = b""
                if not data:
                    self._drop()
                    break
                self._deliver(self.codec.decode(data))

    def _write(self, frame: bytes, target_system: int) -> bool:
        sock = self._sock
        if sock is None:
            return False
        try:
            sock.setblocking(True)
            sock.sendall(frame)
        finally:
            with contextlib.suppress(OSError):
                sock.setblocking(False)
        return True

    def _release(self) -> None:
        self._drop()
        super()._release()


class TcpServerLink(_SocketLink):
    """tcpin: listen and serve any number of clients, each with its own stream parser."""

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        super().__init__(address, codec)
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._server.bind((address.host, address.port))
            self._server.listen(8)
        except OSError as exc:
            self._server.close()
            super()._release()
            raise LinkError(f"cannot listen on {address}: {exc.strerror or exc}; check the "
                            "address and that no other program holds the port") from None
        self._server.setblocking(False)
        self._selector.register(self._server, selectors.EVENT_READ, "accept")
        self._clients_lock = threading.Lock()
        self._clients: dict[socket.socket, MavCodec] = {}
        self._system_client: dict[int, socket.socket] = {}
        self._retired_stats: list[CodecStats] = []  # from clients gone, so counts persist
        self._start()

    @property
    def local_port(self) -> int:
        return self._server.getsockname()[1]

    @property
    def client_count(self) -> int:
        with self._clients_lock:
            return len(self._clients)

    def _codecs(self) -> list[MavCodec]:
        with self._clients_lock:
            return [self.codec, *self._clients.values()]

    def _codec_stats(self) -> list[CodecStats]:
        with self._clients_lock:
            retired = list(self._retired_stats)
        return [*super()._codec_stats(), *retired]

    def _run(self) -> None:
        while not self._closed.is_set():
            for key in self._select(None):
                if key.data == "accept":
                    self._accept()
                    continue
                sock = key.fileobj
                assert isinstance(sock, socket.socket)
                try:
                    data = sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    data = b""
                if not data:
                    self._forget(sock)
                    continue
                with self._clients_lock:
                    decoder = self._clients.get(sock)
                if decoder is None:
                    continue
                messages = decoder.decode(data)
                if messages:
                    with self._clients_lock:
                        for m in messages:
                            self._system_client[m.get_srcSystem()] = sock
                self._deliver(messages)

    def _accept(self) -> None:
        try:
            sock, _ = self._server.accept()
        except OSError:
            return
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        # Decoding needs per-stream parser state; the identity and signing are the link's.
        decoder = MavCodec(self.codec.system_id, self.codec.component_id, self.codec.signing)
        with self._clients_lock:
            self._clients[sock] = decoder
        self._selector.register(sock, selectors.EVENT_READ, "client")

    def _forget(self, sock: socket.socket) -> None:
        with self._clients_lock:
            decoder = self._clients.pop(sock, None)
            if decoder is not None:
                self._retired_stats.append(decoder.stats)
            for sysid in [s for s, c in self._system_client.items() if c is sock]:
                del self._system_client[sysid]
        with contextlib.suppress(Exception):
            self._selector.unregister(sock)
        sock.close()

    def _write(self, frame: bytes, target_system: int) -> bool:
        with self._clients_lock:
            sock = self._system_client.get(target_system) if target_system else None
            targets = [sock] if sock else list(self._clients)
        if not targets:
            return False
        ok = True
        for s in targets:
            try:
                s.setblocking(True)
                s.sendall(frame)
            except OSError:
                ok = False
            finally:
                with contextlib.suppress(OSError):
                    s.setblocking(False)
        return ok

    def _release(self) -> None:
        with self._clients_lock:
            clients = list(self._clients)
        for s in clients:
            self._forget(s)
        self._server.close()
        super()._release()


class SerialLink(Link):
    """A serial port (telemetry radio, USB) through pyserial; also its ``loop://`` URL."""

    _POLL_S = 0.02

    def __init__(self, address: LinkAddress, codec: MavCodec) -> None:
        super().__init__(address, codec)
        import serial  # local: only serial links need pyserial

        try:
            self._port = serial.serial_for_url(address.device, baudrate=address.baud_rate,
                                               timeout=self._POLL_S, write_timeout=5.0)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise LinkError(f"cannot open serial port {address.device} at "
                            f"{address.baud_rate} baud: {exc}; check the device name and that "
                            "you may use it (dialout group)") from None
        self._serial_exception = serial.SerialException
        self._start()

    def _run(self) -> None:
        while not self._closed.is_set():
            try:
                data = self._port.read(max(1, self._port.in_waiting))
            except (self._serial_exception, OSError, TypeError):
                if self._closed.is_set():
                    return
                time.sleep(0.5)  # unplugged radio: keep trying until closed
                continue
            if data:
                self._deliver(self.codec.decode(data))

    def _write(self, frame: bytes, target_system: int) -> bool:
        return self._port.write(frame) == len(frame)

    def _wake(self) -> None:
        pass  # the read loop polls every _POLL_S

    def _release(self) -> None:
        with contextlib.suppress(Exception):
            self._port.close()


def open_link(
    connection: str | LinkAddress,
    *,
    system_id: int = GCS_SYSTEM_ID,
    component_id: int = GCS_COMPONENT_ID,
    signing: SigningConfig | None = None,
) -> Link:
    """Open a link from a connection string; MAVLink 2 always, signed if ``signing`` is given.

    ``system_id``/``component_id`` are our identity on the link (a ground station's
    255/190 by default). Raises :class:`ConnectionStringError` for a string we cannot
    read and :class:`LinkError` when the socket or port cannot be opened.
    """
    address = connection if isinstance(connection, LinkAddress) else \
        parse_connection_string(connection)
    codec = MavCodec(system_id, component_id, signing)
    if address.kind in ("udpin", "udpout"):
        return UdpLink(address, codec)
    if address.kind == "tcp":
        return TcpClientLink(address, codec)
    if address.kind == "tcpin":
        return TcpServerLink(address, codec)
    return SerialLink(address, codec)
