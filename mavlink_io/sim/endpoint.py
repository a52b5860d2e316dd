"""The simulated vehicle's sockets: a UDP server, a TCP server, UDP targets, and peers.

Like an autopilot's serial ports, each peer (a UDP address that has sent us a valid
frame, a fixed UDP target, or an accepted TCP connection) gets its own codec: its own
outgoing sequence numbers (so a ground station's loss count from sequence gaps is right)
and its own parser and signing state. Garbage never creates a UDP peer: a datagram from
an unknown address is parsed by a spare codec, which becomes the peer's only once it
yields a valid message.

Nothing here blocks: :meth:`SimEndpoint.poll` waits at most its timeout, sends never
wait (a full socket buffer drops the frame, as a full radio buffer would).

Example:
    >>> import socket
    >>> from mavlink_io.wire import MavCodec
    >>> ep = SimEndpoint(system_id=1, component_id=1, udp_port=0)
    >>> ep.open()
    >>> gcs = MavCodec(255, 190)
    >>> s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    >>> _ = s.sendto(gcs.encode(gcs.build("HEARTBEAT", type=6, autopilot=8, base_mode=0,
    ...     custom_mode=0, system_status=0, mavlink_version=3)), ("127.0.0.1", ep.udp_port))
    >>> [(m.get_type(), p.transport) for p, m in ep.poll(1.0)]
    [('HEARTBEAT', 'udp')]
    >>> s.close(); ep.close()
"""

from __future__ import annotations

import contextlib
import ipaddress
import itertools
import selectors
import socket
from dataclasses import dataclass, field, fields

from mavlink_io.types import MavlinkIoError
from mavlink_io.wire import CodecStats, MavCodec, Message, SigningConfig

_MAX_DATAGRAMS_PER_POLL = 512  # then give timers a turn
_TCP_TX_LIMIT_BYTES = 1 << 20  # a stalled TCP reader loses frames beyond this backlog
_SOCKET_BUFFER_BYTES = 1 << 20


class EndpointError(MavlinkIoError, ValueError):
    """The simulator could not open its sockets (port taken, bad host)."""


@dataclass(eq=False)
class Peer:
    """One connected counterpart of the vehicle."""

    peer_id: int
    transport: str  # "udp" | "tcp"
    address: tuple[str, int]
    codec: MavCodec
    fixed: bool = False  # a UDP target from the configuration: never expires
    sock: socket.socket | None = None  # TCP only
    tx: bytearray = field(default_factory=bytearray)
    last_heard_s: float = 0.0
    routes: set[tuple[int, int]] = field(default_factory=set)  # (system, component) seen here
    greeted: bool = False  # the owner has sent this peer its first heartbeat

    @property
    def label(self) -> str:
        return f"{self.transport}:{self.address[0]}:{self.address[1]}"


class SimEndpoint:
    """UDP/TCP server sockets and the peer table of one simulated vehicle."""

    def __init__(self, system_id: int, component_id: int, *, bind_host: str = "127.0.0.1",
                 udp_port: int | None = 0, tcp_port: int | None = None,
                 udp_targets: tuple[tuple[str, int], ...] = (), peer_timeout_s: float = 10.0,
                 signing: SigningConfig | None = None) -> None:
        try:
            ipaddress.ip_address(bind_host)
        except ValueError:
            raise EndpointError(f"bind host must be an IP address such as 127.0.0.1, "
                                f"got {bind_host!r}") from None
        for name, port in (("udp_port", udp_port), ("tcp_port", tcp_port)):
            if port is not None and not 0 <= port <= 65535:
                raise EndpointError(f"{name} must be 0..65535 (0 = any free port), got {port}")
        self._system_id = system_id
        self._component_id = component_id
        self._bind_host = bind_host
        self._want_udp_port = udp_port
        self._want_tcp_port = tcp_port
        self._targets = tuple(udp_targets)
        self.peer_timeout_s = peer_timeout_s
        self._signing = signing
        self._ids = itertools.count(1)
        self._selector: selectors.BaseSelector | None = None
        self._udp: socket.socket | None = None
        self._tcp_listen: socket.socket | None = None
        self._wake_r: socket.socket | None = None
        self._wake_w: socket.socket | None = None
        self._peers: dict[tuple[str, object], Peer] = {}
        self._spare = self._new_codec()
        self._retired = CodecStats()
        self.udp_port: int | None = None
        self.tcp_port: int | None = None

    # --- lifecycle --------------------------------------------------------------------

    def open(self) -> None:
        sel = selectors.DefaultSelector()
        self._selector = sel
        try:
            self._wake_r, self._wake_w = socket.socketpair()
            self._wake_r.setblocking(False)
            self._wake_w.setblocking(False)
            sel.register(self._wake_r, selectors.EVENT_READ, "wake")
            if self._want_udp_port is not None or self._targets:
                udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                self._udp = udp
                udp.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCKET_BUFFER_BYTES)
                udp.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SOCKET_BUFFER_BYTES)
                udp.bind((self._bind_host, self._want_udp_port or 0))
                udp.setblocking(False)
                sel.register(udp, selectors.EVENT_READ, "udp")
                if self._want_udp_port is not None:
                    self.udp_port = udp.getsockname()[1]
            if self._want_tcp_port is not None:
                lst = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                self._tcp_listen = lst
                lst.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                lst.bind((self._bind_host, self._want_tcp_port))
                lst.listen(8)
                lst.setblocking(False)
                sel.register(lst, selectors.EVENT_READ, "listen")
                self.tcp_port = lst.getsockname()[1]
        except OSError as exc:
            self.close()
            raise EndpointError(f"cannot open simulator sockets on {self._bind_host}: {exc}; "
                                "pick another port or 0 for any free one") from None
        for host, port in self._targets:
            self.add_udp_target(host, port)

    def close(self) -> None:
        for peer in list(self._peers.values()):
            self._drop_peer(peer)
        for sock in (self._udp, self._tcp_listen, self._wake_r, self._wake_w):
            if sock is not None:
                with contextlib.suppress(Exception):
                    if self._selector is not None and sock in (self._udp, self._tcp_listen,
                                                               self._wake_r):
                        self._selector.unregister(sock)
                sock.close()
        self._udp = self._tcp_listen = self._wake_r = self._wake_w = None
        if self._selector is not None:
            self._selector.close()
            self._selector = None

    def wake(self) -> None:
        """Make a blocked :meth:`poll` return now (callable from any thread)."""
        w = self._wake_w
        if w is not None:
            with contextlib.suppress(OSError):
                w.send(b"\x00")

    # --- peers ------------------------------------------------------------------------

    def add_udp_target(self, host: str, port: int) -> Peer:
        """Send to a UDP listener (a ground station on ``udpin:HOST:PORT``) from now on."""
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise EndpointError(f"UDP target host must be an IP address, got {host!r}") from None
        if not 1 <= port <= 65535:
            raise EndpointError(f"UDP target port must be 1..65535, got {port}")
        key = ("udp", (host, port))
        peer = self._peers.get(key)
        if peer is None:
            peer = Peer(next(self._ids), "udp", (host, port), self._new_codec(), fixed=True)
            self._peers[key] = peer
        peer.fixed = True
        return peer

    def peers(self) -> list[Peer]:
        return list(self._peers.values())

    def forget_peers(self) -> None:
        """A reboot: TCP connections close, learnt UDP peers are forgotten, every codec
        (sequence numbers, signing streams) starts afresh. UDP targets stay."""
        for peer in list(self._peers.values()):
            if peer.fixed:
                self._retire_stats(peer.codec)
                peer.codec = self._new_codec()
                peer.routes.clear()
                peer.tx.clear()
                peer.greeted = False
            else:
                self._drop_peer(peer)

    def expire(self, now_s: float) -> None:
        """Forget UDP peers silent for longer than the peer timeout."""
        for peer in list(self._peers.values()):
            if (peer.transport == "udp" and not peer.fixed
                    and now_s - peer.last_heard_s > self.peer_timeout_s):
                self._drop_peer(peer)

    def set_signing(self, signing: SigningConfig | None) -> None:
        self._signing = signing
        for codec in [p.codec for p in self._peers.values()] + [self._spare]:
            codec.set_signing(signing)

    def stats(self) -> CodecStats:
        """Frames in/out and rejections, summed over every peer there has been."""
        total = CodecStats(**{f.name: getattr(self._retired, f.name) for f in fields(CodecStats)})
        for codec in [p.codec for p in self._peers.values()] + [self._spare]:
            for f in fields(CodecStats):
                setattr(total, f.name, getattr(total, f.name) + getattr(codec.stats, f.name))
        return total

    # --- I/O --------------------------------------------------------------------------

    def poll(self, timeout_s: float, now_s: float = 0.0) -> list[tuple[Peer, Message]]:
        """Wait up to ``timeout_s`` for input; the decoded messages and who sent them."""
        return self.read(self.wait(timeout_s), now_s)

    def wait(self, timeout_s: float) -> list[tuple[selectors.SelectorKey, int]]:
        """Block until a socket is ready or ``timeout_s`` passes (touches no peer state,
        so the owner may run it without its lock)."""
        sel = self._selector
        if sel is None:
            return []
        try:
            return sel.select(max(0.0, timeout_s))
        except (OSError, ValueError):
            return []  # closed under us: the owner is shutting down

    def read(self, ready: list[tuple[selectors.SelectorKey, int]],
             now_s: float = 0.0) -> list[tuple[Peer, Message]]:
        """Read what :meth:`wait` found ready; the decoded messages and who sent them."""
        if self._selector is None:
            return []
        out: list[tuple[Peer, Message]] = []
        for key, events in ready:
            kind = key.data
            if kind == "wake":
                with contextlib.suppress(OSError):
                    key.fileobj.recv(4096)  # type: ignore[union-attr]
            elif kind == "udp":
                self._read_udp(out, now_s)
            elif kind == "listen":
                self._accept()
            elif isinstance(kind, Peer):
                if events & selectors.EVENT_WRITE:
                    self._flush_tcp(kind)
                if events & selectors.EVENT_READ:
                    self._read_tcp(kind, out, now_s)
        return out

    def send(self, peer: Peer, frame: bytes) -> None:
        """Send one frame to a peer; never blocks (drops when the socket is full)."""
        if peer.transport == "udp":
            if self._udp is None:
                return
            # A UDP target nobody listens on answers with ICMP "port unreachable",
            # which Linux reports on the next call: not an error of ours.
            with contextlib.suppress(OSError):
                self._udp.sendto(frame, peer.address)
            return
        if peer.sock is None:
            return
        if len(peer.tx) + len(frame) > _TCP_TX_LIMIT_BYTES:
            return
        peer.tx += frame
        self._flush_tcp(peer)

    def _read_udp(self, out: list[tuple[Peer, Message]], now_s: float) -> None:
        udp = self._udp
        assert udp is not None
        for _ in range(_MAX_DATAGRAMS_PER_POLL):
            try:
                data, addr = udp.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # ICMP errors from earlier sends surface here; keep reading
            address = (addr[0], addr[1])
            peer = self._peers.get(("udp", address))
            if peer is None:
                msgs = self._spare.decode_datagram(data)
                if not msgs:
                    continue
                peer = Peer(next(self._ids), "udp", address, self._spare)
                self._peers[("udp", address)] = peer
                self._spare = self._new_codec()
            else:
                msgs = peer.codec.decode_datagram(data)
            if msgs:
                peer.last_heard_s = now_s
                out.extend((peer, m) for m in msgs)

    def _accept(self) -> None:
        lst = self._tcp_listen
        assert lst is not None and self._selector is not None
        while True:
            try:
                conn, addr = lst.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            peer = Peer(next(self._ids), "tcp", (addr[0], addr[1]), self._new_codec(), sock=conn)
            self._peers[("tcp", peer.peer_id)] = peer
            self._selector.register(conn, selectors.EVENT_READ, peer)

    def _read_tcp(self, peer: Peer, out: list[tuple[Peer, Message]], now_s: float) -> None:
        assert peer.sock is not None
        try:
            data = peer.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self._drop_peer(peer)
            return
        msgs = peer.codec.decode(data)
        if msgs:
            peer.last_heard_s = now_s
            out.extend((peer, m) for m in msgs)

    def _flush_tcp(self, peer: Peer) -> None:
        sock = peer.sock
        if sock is None or self._selector is None:
            return
        if peer.tx:
            try:
                sent = sock.send(peer.tx)
                del peer.tx[:sent]
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                self._drop_peer(peer)
                return
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if peer.tx else 0)
        with contextlib.suppress(KeyError, ValueError):
            self._selector.modify(sock, events, peer)

    def _drop_peer(self, peer: Peer) -> None:
        key = ("tcp", peer.peer_id) if peer.transport == "tcp" else ("udp", peer.address)
        self._peers.pop(key, None)
        self._retire_stats(peer.codec)
        if peer.sock is not None:
            if self._selector is not None:
                with contextlib.suppress(KeyError, ValueError):
                    self._selector.unregister(peer.sock)
            with contextlib.suppress(OSError):
                peer.sock.close()
            peer.sock = None

    def _retire_stats(self, codec: MavCodec) -> None:
        for f in fields(CodecStats):
            setattr(self._retired, f.name, getattr(self._retired, f.name) + getattr(codec.stats, f.name))

    def _new_codec(self) -> MavCodec:
        return MavCodec(self._system_id, self._component_id, self._signing)
