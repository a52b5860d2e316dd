"""TCP links: ``tcp`` (connect out, reconnect when the peer goes) and ``tcpin`` (listen,
serve any number of clients, each with its own stream parser).

Example:
    >>> from mavlink_io.links import open_link
    >>> with open_link("tcpin:127.0.0.1:0") as server:
    ...     server.client_count
    0
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading

from mavlink_io.connection_strings import LinkAddress, LinkError
from mavlink_io.link_base import _SocketLink
from mavlink_io.wire import CodecStats, MavCodec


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
