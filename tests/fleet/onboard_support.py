"""Test helpers for the on-board negotiation: fleet files, a lossy capturing UDP proxy,
agents in threads, the ground-mode reference, and the private byte patterns.

Only loopback (127.0.0.1). Nothing here mocks our code: the proxy is a real UDP relay
between an agent's socket and the ground station's.
"""

from __future__ import annotations

import contextlib
import random
import selectors
import socket
import struct
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from fleet.config import FleetConfig, load_fleet
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.onboard import AgentOutcome, run_agent
from fleet.planning import negotiate_ground
from missions.files import read_area
from negotiation.area_negotiation import AreaAgreement

DEMO = files("fleet") / "data"

# The embedded demo's vehicles: (name, speed, endurance, swath, start lat, start lon, zone).
_VEHICLES = [
    ("hexa", 7, 1500, 30, 40.4497, -3.7503, None),
    ("quad", 12, 1100, 35, 40.4497, -3.7402, None),
    ("wing", 16, 3000, 45, 40.4547, -3.7503, "demo_nofly_wing.geojson"),
]


def write_fleet(folder: Path, *, seed: int = 7, agent_timeout_s: float = 10.0,
                signing_key: bytes | None = None, area: Path | None = None,
                names: Sequence[str] | None = None,
                zones: dict[str, Path] | None = None) -> FleetConfig:
    """The demo fleet as a file in ``folder`` (absolute paths to the demo's area files);
    ``zones`` gives vehicles another no-fly zone file instead of the demo's."""
    area = area or Path(str(DEMO / "demo_area.geojson"))
    lines = [
        "[survey]", f'area = "{area}"', "altitude_m = 40", "",
        "[negotiation]", 'mode = "onboard"', f"seed = {seed}", "max_steps = 400",
        f"agent_timeout_s = {agent_timeout_s}", "",
    ]
    if signing_key is not None:
        key_file = folder / "fleet.key"
        key_file.write_text(signing_key.hex())
        lines += ["[signing]", f'key_file = "{key_file}"', ""]
    for index, (name, speed, endurance, swath, lat, lon, zone) in enumerate(_VEHICLES):
        if names is not None and name not in names:
            continue
        lines += [
            "[[vehicles]]", f'name = "{name}"', f'connection = "udpout:127.0.0.1:{14561 + index}"',
            f"system_id = {index + 1}", f"cruise_speed_m_s = {speed}",
            f"endurance_s = {endurance}", f"swath_m = {swath}", f"start = [{lat}, {lon}]",
        ]
        zone_file = (zones or {}).get(name) or (DEMO / zone if zone is not None else None)
        if zone_file is not None:
            lines.append(f'no_fly_zones = ["{zone_file}"]')
        lines.append("")
    path = folder / "fleet.toml"
    path.write_text("\n".join(lines))
    return load_fleet(path)


def ground_agreement(config: FleetConfig, names: Sequence[str] | None = None) -> AreaAgreement:
    """What the ground mode (``fleet plan`` / ``fleet run``) negotiates for the same file."""
    survey = load_survey(config)
    return negotiate_ground(config, survey, starts_from_config(config, survey), names=names)


def assert_same_agreement(onboard: AreaAgreement, ground: AreaAgreement) -> None:
    """Every field but wall time and the event stream, geometry exactly."""
    for name in ("outcome", "steps", "messages", "wire_bytes", "names", "dropped", "claims",
                 "shares", "repaired_shares", "predicted_shares", "capability_shares",
                 "discount_factors", "dim_total_m2", "global_coverage_m2",
                 "global_coverage_repaired_m2"):
        assert getattr(onboard, name) == getattr(ground, name), name
    assert list(onboard.sub_areas) == list(ground.sub_areas)
    for vehicle, geometry in ground.sub_areas.items():
        assert onboard.sub_areas[vehicle].equals_exact(geometry, 0.0), vehicle


class LossyUdpProxy:
    """A UDP relay: the agent sends to ``port``; the relay forwards to ``server_port`` and
    back, dropping ``loss`` of the datagrams in each direction, keeping every datagram
    that crossed (both directions) in ``captured``. ``blackhole`` drops everything."""

    def __init__(self, server_port: int, loss: float = 0.0, seed: int = 0) -> None:
        self.loss = loss
        self.captured: list[bytes] = []
        self.forwarded = 0
        self.dropped = 0
        self.blackhole = threading.Event()
        self._random = random.Random(seed)
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        self._back.connect(("127.0.0.1", server_port))
        self._client: tuple[str, int] | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._selector = selectors.DefaultSelector()
        for sock in (self._front, self._back):
            sock.setblocking(False)
            self._selector.register(sock, selectors.EVENT_READ)
        self._thread = threading.Thread(target=self._run, daemon=True, name="lossy proxy")
        self._thread.start()

    @property
    def port(self) -> int:
        return self._front.getsockname()[1]

    @property
    def connection(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def _pass(self, data: bytes) -> bool:
        with self._lock:
            self.captured.append(data)
            if self.blackhole.is_set() or self._random.random() < self.loss:
                self.dropped += 1
                return False
            self.forwarded += 1
            return True

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._selector.select(0.05):
                sock = key.fileobj
                try:
                    data, addr = sock.recvfrom(65535)  # type: ignore[union-attr]
                except OSError:
                    continue
                if sock is self._front:
                    self._client = addr
                    if self._pass(data):
                        with contextlib.suppress(OSError):
                            self._back.send(data)
                elif self._client is not None and self._pass(data):
                    self._front.sendto(data, self._client)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._selector.close()
        self._front.close()
        self._back.close()


@dataclass
class AgentThreads:
    """Agents run as threads, each on its own connection; ``outcomes`` when joined."""

    config: FleetConfig
    connections: dict[str, str]
    timeout_s: float = 20.0

    def __post_init__(self) -> None:
        self.stop = threading.Event()
        self.outcomes: dict[str, AgentOutcome] = {}
        self.errors: dict[str, BaseException] = {}
        self._threads = [threading.Thread(target=self._run, args=(name, conn), daemon=True,
                                          name=f"agent {name}")
                         for name, conn in self.connections.items()]

    def _run(self, name: str, connection: str) -> None:
        try:
            self.outcomes[name] = run_agent(self.config, name, connection,
                                            timeout_s=self.timeout_s, stop=self.stop)
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.errors[name] = exc

    def __enter__(self) -> AgentThreads:
        for thread in self._threads:
            thread.start()
        return self

    def join(self, timeout_s: float = 30.0) -> dict[str, AgentOutcome]:
        for thread in self._threads:
            thread.join(timeout_s)
        assert not self.errors, self.errors
        return self.outcomes

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        for thread in self._threads:
            thread.join(10.0)


def _number_patterns(values: Iterable[float]) -> dict[bytes, str]:
    """Each value as float64 and float32 in both byte orders."""
    out: dict[bytes, str] = {}
    for value in values:
        for fmt in ("<d", ">d", "<f", ">f"):
            out[struct.pack(fmt, value)] = f"{value!r} as {fmt}"
    return out


def private_patterns(config: FleetConfig, vehicle_name: str) -> dict[bytes, str]:
    """Byte patterns of what only ``vehicle_name`` may know: its no-fly zones (degrees as
    float64/float32/e7 ints, local metres as float64/float32, any byte order), its start
    position and its flight capacity limit."""
    vehicle = config.vehicle(vehicle_name)
    setup = load_survey(config, zones_of=())
    patterns: dict[bytes, str] = {}
    degrees: list[float] = []
    metres: list[float] = []
    for path in vehicle.no_fly_zones:
        for polygon in read_area(path):
            for point in polygon.points():
                degrees += [point.latitude_deg, point.longitude_deg]
                metres += list(setup.to_local(point.latitude_deg, point.longitude_deg))
    if vehicle.start_deg is not None:
        degrees += list(vehicle.start_deg)
        metres += list(setup.to_local(*vehicle.start_deg))
    assert vehicle.swath_m is not None
    capacity_m2 = vehicle.cruise_speed_m_s * vehicle.swath_m * vehicle.endurance_s
    patterns.update(_number_patterns(degrees + metres + [capacity_m2]))
    for value in degrees:
        e7 = int(round(value * 1e7))
        for fmt in ("<i", ">i"):
            patterns[struct.pack(fmt, e7)] = f"{value!r} as e7 {fmt}"
    return patterns


def find_patterns(datagrams: Iterable[bytes], patterns: dict[bytes, str]) -> list[str]:
    """Every pattern found in any datagram (an empty list when none crossed)."""
    found = []
    blob = b"\x00".join(datagrams)
    for pattern, label in patterns.items():
        if pattern in blob:
            found.append(label)
    return found


def zone_vertices_deg(config: FleetConfig, vehicle_name: str) -> np.ndarray:
    """The first no-fly zone's vertices of a vehicle as (lat, lon) rows."""
    (polygon,) = read_area(config.vehicle(vehicle_name).no_fly_zones[0])
    return np.array([[p.latitude_deg, p.longitude_deg] for p in polygon.points()])
