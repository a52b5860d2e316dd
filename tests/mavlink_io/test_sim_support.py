"""A tiny ground station for the simulator's tests, and tests of the plumbing under it.

``MiniGcs`` is deliberately small and independent of the project's client code: a
:class:`~mavlink_io.wire.MavCodec`, one real socket (UDP or TCP on 127.0.0.1) and a
receiver thread. Its mission upload/download follow the protocol plainly, with a
simple resend-on-timeout, so the simulator is tested against a second implementation
rather than against itself.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import pytest

from mavlink_io.autopilots import FlightIntent
from mavlink_io.sim import EndpointError, SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.types import MavlinkIoError, MissionItem, MissionType
from mavlink_io.wire import MavCodec, Message, SigningConfig


class MiniGcs:
    """Ground station (system 255, component 190) talking to one simulator socket."""

    def __init__(self, connection: str, system_id: int = 255, component_id: int = 190,
                 signing: SigningConfig | None = None, heartbeat: bool = True) -> None:
        kind, host, port = connection.split(":")
        self.codec = MavCodec(system_id, component_id, signing)
        self.kind = kind
        self.address = (host, int(port))
        if kind == "udpout":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", 0))
        elif kind == "udpin":  # we listen, the vehicle sends to us
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(self.address)
            self.address = None  # type: ignore[assignment]  # learnt from the first datagram
        elif kind == "tcp":
            self.sock = socket.create_connection(self.address, timeout=5.0)
        else:
            raise ValueError(connection)
        self.sock.settimeout(0.05)
        self._cond = threading.Condition()
        self.inbox: list[Message] = []
        self.history: list[Message] = []
        self.raw: list[bytes] = []  # what arrived, as received (datagrams or TCP chunks)
        self._stop = threading.Event()
        self._rx = threading.Thread(target=self._receive, daemon=True)
        self._rx.start()
        self._hb: threading.Thread | None = None
        if heartbeat:
            self._hb = threading.Thread(target=self._heartbeats, daemon=True)
            self._hb.start()

    # --- plumbing ---------------------------------------------------------------------

    def send_raw(self, data: bytes) -> None:
        if self.kind == "tcp":
            self.sock.sendall(data)
        elif self.address is not None:
            self.sock.sendto(data, self.address)

    def send(self, name: str, **fields: Any) -> None:
        self.send_raw(self.codec.encode(self.codec.build(name, **fields)))

    def heartbeat(self) -> None:
        self.send("HEARTBEAT", type=6, autopilot=8, base_mode=0, custom_mode=0,
                  system_status=4, mavlink_version=3)

    def _heartbeats(self) -> None:
        while not self._stop.is_set():
            with contextlib.suppress(OSError):
                self.heartbeat()
            self._stop.wait(0.5)

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                if self.kind == "tcp":
                    data = self.sock.recv(65536)
                    if not data:
                        return
                    msgs = self.codec.decode(data)
                else:
                    data, addr = self.sock.recvfrom(65536)
                    if self.address is None:
                        self.address = addr
                    msgs = self.codec.decode_datagram(data)
            except (TimeoutError, BlockingIOError):
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            self.raw.append(data)
            if msgs:
                with self._cond:
                    self.inbox.extend(msgs)
                    self.history.extend(msgs)
                    self._cond.notify_all()

    def recv(self, types: str | Iterable[str], timeout_s: float = 2.0,
             where: Callable[[Message], bool] = lambda m: True) -> Message | None:
        """The next message of one of ``types`` matching ``where`` (taken out of the inbox;
        the others stay for later calls)."""
        wanted = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for i, m in enumerate(self.inbox):
                    if m.get_type() in wanted and where(m):
                        del self.inbox[i]
                        return m
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    def drain(self) -> None:
        with self._cond:
            self.inbox.clear()

    def close(self) -> None:
        self._stop.set()
        self._rx.join(2.0)
        if self._hb is not None:
            self._hb.join(2.0)
        self.sock.close()

    def __enter__(self) -> MiniGcs:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- protocol ---------------------------------------------------------------------

    def wait_heartbeat(self, system_id: int = 1, timeout_s: float = 3.0) -> Message | None:
        return self.recv("HEARTBEAT", timeout_s, lambda m: m.get_srcSystem() == system_id)

    def command(self, command: int, *params: float, target: int = 1,
                timeout_s: float = 2.0) -> int | None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send("COMMAND_LONG", target_system=target, target_component=1, command=command,
                  confirmation=0, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                  param5=p[4], param6=p[5], param7=p[6])
        ack = self.recv("COMMAND_ACK", timeout_s, lambda m: m.command == command)
        return None if ack is None else ack.result

    def upload(self, items: list[MissionItem], mission_type: int = 0, target: int = 1,
               timeout_s: float = 0.3, retries: int = 20) -> int | None:
        """Upload; the MISSION_ACK result (None: the vehicle stopped answering)."""
        self.drain()

        def send_count() -> None:
            self.send("MISSION_COUNT", target_system=target, target_component=1,
                      count=len(items), mission_type=mission_type)

        send_count()
        last_sent: Callable[[], None] = send_count
        misses = 0
        while misses <= retries:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s,
                          lambda m: m.get_srcSystem() == target
                          and m.mission_type == mission_type)
            if m is None:
                misses += 1
                last_sent()
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            item = items[m.seq]

            def send_item(item: MissionItem = item, seq: int = m.seq) -> None:
                self.send("MISSION_ITEM_INT", target_system=target, target_component=1,
                          seq=seq, frame=item.frame, command=item.command, current=0,
                          autocontinue=int(item.autocontinue), param1=item.param1,
                          param2=item.param2, param3=item.param3, param4=item.param4,
                          x=item.latitude_e7, y=item.longitude_e7, z=item.altitude_m,
                          mission_type=mission_type)

            send_item()
            last_sent = send_item
        return None

    def download(self, mission_type: int = 0, target: int = 1, timeout_s: float = 0.3,
                 retries: int = 20) -> list[Message] | None:
        self.drain()
        count_msg = None
        for _ in range(retries):
            self.send("MISSION_REQUEST_LIST", target_system=target, target_component=1,
                      mission_type=mission_type)
            # Only the COUNT: a stray ACK may be a duplicate from the last transfer.
            count_msg = self.recv("MISSION_COUNT", timeout_s,
                                  lambda m: m.mission_type == mission_type)
            if count_msg is not None:
                break
        if count_msg is None:
            return None
        out: list[Message] = []
        for seq in range(count_msg.count):
            for _ in range(retries):
                self.send("MISSION_REQUEST_INT", target_system=target, target_component=1,
                          seq=seq, mission_type=mission_type)
                m = self.recv("MISSION_ITEM_INT", timeout_s, lambda m, s=seq: m.seq == s)
                if m is not None:
                    out.append(m)
                    break
            else:
                return None
        self.send("MISSION_ACK", target_system=target, target_component=1, type=0,
                  mission_type=mission_type)
        return out


def survey_items(n: int, home: tuple[float, float, float], spacing_e7: int = 900,
                 altitude_m: float = 30.0, mission_type: int = 0) -> list[MissionItem]:
    """``n`` waypoints in a lawnmower pattern next to ``home`` (about 10 m apart)."""
    lat0, lon0 = round(home[0] * 1e7), round(home[1] * 1e7)
    items = []
    for i in range(n):
        row, col = divmod(i, 10)
        col = col if row % 2 == 0 else 9 - col
        items.append(MissionItem(seq=i, command=16, frame=6, param1=0.0,
                                 latitude_e7=lat0 + row * spacing_e7,
                                 longitude_e7=lon0 + col * spacing_e7, altitude_m=altitude_m,
                                 mission_type=MissionType(mission_type)))
    return items


def quiet_config(**changes: Any) -> SimVehicleConfig:
    """A vehicle with telemetry at low rates (so tests read protocol replies, not noise),
    with its GPS fix at boot and ready to arm (tests of the wait for readiness set
    ``gps_fix_after_s`` and ``arming_delay_after_fix_s``)."""
    rates = TelemetryRates(global_position_int_hz=2.0, attitude_hz=0.0, vfr_hud_hz=0.0,
                           sys_status_hz=0.0, battery_status_hz=0.0, gps_raw_int_hz=0.0,
                           extended_sys_state_hz=0.0, mission_current_hz=1.0,
                           home_position_hz=0.0)
    changes.setdefault("telemetry", rates)
    changes.setdefault("gps_fix_after_s", 0.0)
    changes.setdefault("arming_delay_after_fix_s", 0.0)
    return SimVehicleConfig(**changes)


# --- tests of the plumbing ------------------------------------------------------------


def test_vehicle_is_discovered_over_udp_and_tcp_with_its_flavour() -> None:
    with SimVehicle(quiet_config(system_id=3, autopilot="px4", tcp_port=0)) as sim:
        with MiniGcs(sim.udp_connection_string) as udp, MiniGcs(sim.tcp_connection_string) as tcp:
            for gcs in (udp, tcp):
                hb = gcs.wait_heartbeat(system_id=3)
                assert hb is not None, f"no heartbeat over {gcs.kind}"
                assert hb.autopilot == 12 and hb.type == 2  # PX4, quadrotor
            assert sorted(p.split(":")[0] for p in sim.peers()) == ["tcp", "udp"]
        assert sim.errors == []


def test_vehicle_sends_to_a_listening_ground_station() -> None:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    with MiniGcs(f"udpin:127.0.0.1:{port}", heartbeat=False) as gcs:
        config = quiet_config(udp_port=None, udp_targets=(("127.0.0.1", port),))
        with SimVehicle(config) as sim:
            assert gcs.wait_heartbeat() is not None
            gcs.heartbeat()  # and it hears us back on the same path
            assert gcs.command(512, 242.0) == 0  # REQUEST_MESSAGE HOME_POSITION: accepted
            assert gcs.recv("HOME_POSITION") is not None
            assert sim.peers() == [f"udp:127.0.0.1:{port}"]


def test_close_leaves_no_threads_or_sockets() -> None:
    before = {t.name for t in threading.enumerate()}
    sim = SimVehicle(quiet_config(tcp_port=0)).start()
    port = sim.udp_port
    sim.close()
    assert {t.name for t in threading.enumerate()} - before == set()
    # The port is free again: binding it succeeds.
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.close()


def start_mission(gcs: MiniGcs, sim: SimVehicle) -> None:
    """Arm, then switch to the flavour's mission mode over the wire (what a GCS does:
    ArduCopter refuses to arm in AUTO, see mavlink_io/sim/arming.py)."""
    mode = sim.autopilot.mode_name_for(FlightIntent.MISSION, sim.config.vehicle_type)
    cmd = sim.autopilot.set_mode_command(mode, sim.config.vehicle_type)
    assert gcs.command(400, 1.0, target=sim.system_id) == 0
    assert gcs.command(176, cmd.param1, cmd.param2, cmd.param3, target=sim.system_id) == 0


def test_bad_configuration_is_a_one_line_error() -> None:
    cases = [
        (dict(system_id=300), "system_id must be 1..255"),
        (dict(autopilot="betaflight"), "unknown autopilot 'betaflight'"),
        (dict(home=(95.0, 8.0, 0.0)), "latitude -90..90"),
        (dict(time_scale=0.0), "time_scale must be > 0"),
        (dict(udp_port=70000), "udp_port must be 0..65535"),
        (dict(udp_targets=(("localhost", 14550),)), "UDP target"),
        (dict(udp_port=None), "needs a socket"),
        (dict(cruise_speed_m_s=-1.0), "cruise_speed_m_s must be > 0"),
        (dict(signing_key=b"short"), "signing_key must be 32 bytes"),
    ]
    for changes, message in cases:
        with pytest.raises(ValueError, match=message) as info:
            SimVehicleConfig(**changes)
        assert "\n" not in str(info.value)
        assert isinstance(info.value, MavlinkIoError)
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        with pytest.raises(EndpointError, match="pick another port"):
            SimVehicle(SimVehicleConfig(udp_port=taken.getsockname()[1])).start()
    finally:
        taken.close()
