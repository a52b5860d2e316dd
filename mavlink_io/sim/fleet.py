"""Many simulated vehicles in one process, each on its own port, optionally also all
behind one shared UDP port (several vehicles on one link, demultiplexed by system id).

The shared port is a tiny relay in the manner of mavlink-router: datagrams from ground
stations go to every vehicle, datagrams from a vehicle go to every ground station (not
to the other vehicles, so the vehicles' own forwarding cannot loop).

Example:
    >>> with SimFleet.spawn(3, shared_udp_port=0) as fleet:
    ...     sorted(fleet.connection_strings)
    ...     fleet.shared_connection_string.startswith("udpout:127.0.0.1:")
    [1, 2, 3]
    True
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence

import mavlink_io.sim.geo as geo
from mavlink_io.sim.config import SimConfigError, SimVehicleConfig
from mavlink_io.sim.sim_vehicle import SimState, SimVehicle

_CLIENT_TIMEOUT_S = 30.0


class SimFleet:
    """A set of :class:`SimVehicle` started and closed together."""

    def __init__(self, configs: Sequence[SimVehicleConfig],
                 shared_udp_port: int | None = None, bind_host: str = "127.0.0.1") -> None:
        ids = [c.system_id for c in configs]
        if len(set(ids)) != len(ids):
            raise SimConfigError(f"system ids must differ within a fleet, got {ids}")
        if shared_udp_port is not None and any(c.udp_port is None for c in configs):
            raise SimConfigError("a shared UDP port needs every vehicle to have a UDP server "
                                 "(udp_port=0 or a port number)")
        self.vehicles = [SimVehicle(c) for c in configs]
        self._hub = None if shared_udp_port is None else _UdpHub(bind_host, shared_udp_port)

    @classmethod
    def spawn(cls, count: int, base: SimVehicleConfig | None = None, first_system_id: int = 1,
              spacing_m: float = 20.0, autopilots: Sequence[str] | None = None,
              shared_udp_port: int | None = None) -> SimFleet:
        """``count`` vehicles like ``base``: system ids from ``first_system_id``; vehicle
        ``k`` has its home ``(k - 1) * spacing_m`` east of ``base.home`` and seed
        ``base.seed + k - 1`` (so fleets split over processes agree); autopilots cycle
        through ``autopilots`` (e.g. ``["ardupilot", "px4"]``)."""
        if not 1 <= count <= 255 or first_system_id + count - 1 > 255:
            raise SimConfigError(f"cannot number {count} vehicles from system id {first_system_id}"
                                 " within 1..255")
        base = base or SimVehicleConfig()
        lat, lon, alt = base.home
        configs = []
        for i in range(count):
            sysid = first_system_id + i
            home_lat, home_lon = geo.moved_deg(lat, lon, 0.0, (sysid - 1) * spacing_m)
            changes: dict[str, object] = dict(system_id=sysid, home=(home_lat, home_lon, alt),
                                              seed=base.seed + sysid - 1)
            if autopilots:
                changes["autopilot"] = autopilots[i % len(autopilots)]
            configs.append(base.with_changes(**changes))
        return cls(configs, shared_udp_port=shared_udp_port, bind_host=base.bind_host)

    def start(self) -> SimFleet:
        try:
            for v in self.vehicles:
                v.start()
            if self._hub is not None:
                self._hub.start([v.udp_port for v in self.vehicles if v.udp_port is not None])
        except Exception:
            self.close()
            raise
        return self

    def close(self) -> None:
        if self._hub is not None:
            self._hub.close()
        for v in self.vehicles:
            v.close()

    def __enter__(self) -> SimFleet:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[SimVehicle]:
        return iter(self.vehicles)

    def __len__(self) -> int:
        return len(self.vehicles)

    def __getitem__(self, system_id: int) -> SimVehicle:
        for v in self.vehicles:
            if v.system_id == system_id:
                return v
        raise KeyError(f"no simulated vehicle with system id {system_id}")

    @property
    def connection_strings(self) -> dict[int, str]:
        """System id -> the vehicle's own connection string."""
        return {v.system_id: v.connection_string for v in self.vehicles}

    @property
    def shared_connection_string(self) -> str | None:
        """One ``udpout:`` string that reaches every vehicle (None without a shared port)."""
        if self._hub is None or self._hub.port is None:
            return None
        return f"udpout:{self._hub.host}:{self._hub.port}"

    def wait_all(self, predicate: Callable[[SimState], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        return all(v.wait_for(predicate, max(0.0, deadline - time.monotonic()))
                   for v in self.vehicles)


class _UdpHub:
    """Relays datagrams between ground stations on one port and every vehicle's port."""

    def __init__(self, host: str, port: int) -> None:
        self.host = host
        self._want_port = port
        self.port: int | None = None
        self._sel: selectors.BaseSelector | None = None
        self._front: socket.socket | None = None
        self._uplinks: list[socket.socket] = []
        self._clients: dict[tuple[str, int], float] = {}
        self._wake_r, self._wake_w = socket.socketpair()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, vehicle_ports: list[int]) -> None:
        sel = selectors.DefaultSelector()
        self._sel = sel
        front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front = front
        try:
            front.bind((self.host, self._want_port))
        except OSError as exc:
            raise SimConfigError(f"cannot bind the shared UDP port {self._want_port}: {exc}") from None
        front.setblocking(False)
        self.port = front.getsockname()[1]
        sel.register(front, selectors.EVENT_READ, None)
        for port in vehicle_ports:
            up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            up.bind((self.host, 0))
            up.connect((self.host, port))
            up.setblocking(False)
            self._uplinks.append(up)
            sel.register(up, selectors.EVENT_READ, up)
        self._wake_r.setblocking(False)
        sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        self._thread = threading.Thread(target=self._run, daemon=True, name="sim-fleet-hub")
        self._thread.start()

    def _run(self) -> None:
        assert self._sel is not None and self._front is not None
        while not self._stop.is_set():
            for key, _ in self._sel.select(1.0):
                if key.data == "wake":
                    continue
                self._drain(key.data)
            now = time.monotonic()
            for addr, seen in list(self._clients.items()):
                if now - seen > _CLIENT_TIMEOUT_S:
                    del self._clients[addr]

    def _drain(self, uplink: socket.socket | None) -> None:
        assert self._front is not None
        sock = uplink or self._front
        for _ in range(512):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # ICMP from a vehicle that is gone
            with contextlib.suppress(OSError):
                if uplink is None:
                    self._clients[(addr[0], addr[1])] = time.monotonic()
                    for up in self._uplinks:
                        up.send(data)
                else:
                    for client in self._clients:
                        self._front.sendto(data, client)

    def close(self) -> None:
        self._stop.set()
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\x00")
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        for sock in [self._front, *self._uplinks, self._wake_r, self._wake_w]:
            if sock is not None:
                sock.close()
        self._uplinks = []
        self._front = None
        if self._sel is not None:
            self._sel.close()
            self._sel = None
