"""The router: TUNNEL frames between vehicles' companion computers through the ground station."""

from __future__ import annotations

import socket

import pytest

from mavlink_io.gcs import GroundStation
from mavlink_io.links import wait_until
from mavlink_io.wire import MavCodec, SigningConfig


class Peer:
    """A companion computer on its own UDP socket, talking to one ground-station port."""

    def __init__(self, port: int, system_id: int, signing: SigningConfig | None = None) -> None:
        self.codec = MavCodec(system_id, 191, signing)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = port

    def send(self, name: str, **fields) -> bytes:
        frame = self.codec.encode(self.codec.build(name, **fields))
        self.sock.sendto(frame, ("127.0.0.1", self.port))
        return frame

    def hello(self) -> None:
        self.send("HEARTBEAT", type=18, autopilot=8, base_mode=0, custom_mode=0,
                  system_status=4, mavlink_version=3)

    def tunnel(self, target_system: int, payload: bytes) -> bytes:
        return self.send("TUNNEL", target_system=target_system, target_component=191,
                         payload_type=32768, payload_length=len(payload),
                         payload=list(payload.ljust(128, b"\0")))

    def frames(self) -> list[bytes]:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except TimeoutError:
                return out
            out.append(data)

    def messages(self, kind: str) -> list:
        return [m for f in self.frames() for m in self.codec.decode_datagram(f)
                if m.get_type() == kind]

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def routed_gcs():
    with GroundStation(["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"], heartbeat_period_s=5.0,
                       route_between_links=True) as gcs:
        yield gcs


def test_tunnel_crosses_links_byte_for_byte_and_routes_are_learnt(routed_gcs):
    port_a, port_b = (link.local_port for link in routed_gcs.links)
    x, y = Peer(port_a, 1), Peer(port_b, 2)
    x.hello()
    y.hello()
    assert wait_until(lambda: len(routed_gcs.router.routes) == 2, 2.0)
    x.frames(), y.frames()
    sent = x.tunnel(2, b"bid 17.5")
    got = [f for f in y.frames() if f == sent]
    assert got == [sent]  # the very bytes, header sequence and CRC unchanged
    (msg,) = y.codec.decode_datagram(got[0])
    assert bytes(msg.payload[:msg.payload_length]) == b"bid 17.5"
    assert routed_gcs.router.stats.forwarded == 1
    x.close(), y.close()


def test_relay_between_two_peers_on_one_link_and_nothing_for_us_is_forwarded(routed_gcs):
    port_a = routed_gcs.links[0].local_port
    x, z = Peer(port_a, 1), Peer(port_a, 3)
    x.hello()
    z.hello()
    assert wait_until(lambda: len(routed_gcs.router.routes) == 2, 2.0)
    x.frames(), z.frames()
    x.tunnel(3, b"to three")
    assert [bytes(m.payload[:8]) for m in z.messages("TUNNEL")] == [b"to three"]
    assert x.messages("TUNNEL") == []  # not echoed to its sender
    x.send("PING", time_usec=1, seq=1, target_system=255, target_component=0)
    assert z.messages("PING") == []
    x.close(), z.close()


def test_signed_frames_stay_verifiable_end_to_end():
    key = bytes(range(32))
    with GroundStation(["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"], heartbeat_period_s=5.0,
                       signing=SigningConfig(key), route_between_links=True) as gcs:
        port_a, port_b = (link.local_port for link in gcs.links)
        x, y = Peer(port_a, 1, SigningConfig(key)), Peer(port_b, 2, SigningConfig(key))
        x.hello()
        y.hello()
        assert wait_until(lambda: len(gcs.router.routes) == 2, 2.0)
        y.frames()
        x.tunnel(2, b"signed")
        tunnels = y.messages("TUNNEL")
        assert len(tunnels) == 1 and y.codec.stats.bad_signature_rejected == 0
        x.close(), y.close()


def test_only_the_named_components_are_relayed():
    """The autopilots' telemetry stays with the station; the companions' frames cross."""
    with GroundStation(["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"], heartbeat_period_s=5.0,
                       route_between_links=True, relayed_components=(191,)) as gcs:
        port_a, port_b = (link.local_port for link in gcs.links)
        x, y = Peer(port_a, 1), Peer(port_b, 2)
        autopilot = MavCodec(1, 1)
        x.hello()
        y.hello()
        assert wait_until(lambda: len(gcs.router.routes) == 2, 2.0)
        y.frames()
        position = autopilot.encode(autopilot.build(
            "GLOBAL_POSITION_INT", time_boot_ms=1, lat=0, lon=0, alt=0, relative_alt=0,
            vx=0, vy=0, vz=0, hdg=0))
        x.sock.sendto(position, ("127.0.0.1", port_a))  # from the autopilot (component 1)
        x.tunnel(2, b"offer")
        received = y.frames()
        assert position not in received
        assert [bytes(m.payload[:5]) for f in received for m in y.codec.decode_datagram(f)
                if m.get_type() == "TUNNEL"] == [b"offer"]
        assert gcs.router.stats.forwarded == 1
        x.close(), y.close()
