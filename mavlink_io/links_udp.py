"""UDP links: ``udpin`` (listen; peers learnt from who speaks, replies by system id) and
``udpout`` (send to a fixed address, as SITL's ``--out`` or a GCS port does).

Example:
    >>> from mavlink_io.links import open_link
    >>> with open_link("udpin:127.0.0.1:0") as link:
    ...     link.peers
    []
"""

from __future__ import annotations

import selectors
import socket
import threading
import time

from mavlink_io.connection_strings import LinkAddress, LinkError
from mavlink_io.link_base import _SocketLink
from mavlink_io.wire import MavCodec, Message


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
