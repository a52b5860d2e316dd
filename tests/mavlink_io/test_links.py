"""Links over real loopback sockets and pyserial's loop:// port; connection strings."""

from __future__ import annotations

import random
import socket
import threading

import pytest

from mavlink_io.links import (
    ConnectionStringError,
    LinkAddress,
    LinkError,
    open_link,
    parse_connection_string,
    wait_until,
)
from mavlink_io.wire import MavCodec


def heartbeat(codec: MavCodec):
    return codec.build("HEARTBEAT", type=2, autopilot=3, base_mode=0, custom_mode=0,
                       system_status=4, mavlink_version=3)


def collector(link):
    got = []
    link.add_listener(lambda msg, _link: got.append(msg))
    return got


@pytest.mark.parametrize("text, expected", [
    ("udpin:127.0.0.1:14550", LinkAddress("udpin", "127.0.0.1", 14550)),
    ("udp:127.0.0.1:14550", LinkAddress("udpin", "127.0.0.1", 14550)),
    ("udpin://127.0.0.1:14540", LinkAddress("udpin", "127.0.0.1", 14540)),
    ("udpout:127.0.0.2:14555", LinkAddress("udpout", "127.0.0.2", 14555)),
    ("udpout://localhost:14550", LinkAddress("udpout", "localhost", 14550)),
    ("tcp:127.0.0.1:5760", LinkAddress("tcp", "127.0.0.1", 5760)),
    ("tcp://localhost:5760", LinkAddress("tcp", "localhost", 5760)),
    ("tcpin:127.0.0.1:5760", LinkAddress("tcpin", "127.0.0.1", 5760)),
    ("/dev/ttyUSB0,57600", LinkAddress("serial", device="/dev/ttyUSB0", baud_rate=57600)),
    ("/dev/ttyACM0", LinkAddress("serial", device="/dev/ttyACM0", baud_rate=115200)),
    ("COM3,57600", LinkAddress("serial", device="COM3", baud_rate=57600)),
    ("serial:/dev/ttyUSB0:921600", LinkAddress("serial", device="/dev/ttyUSB0", baud_rate=921600)),
    ("serial:///dev/ttyAMA0:57600", LinkAddress("serial", device="/dev/ttyAMA0", baud_rate=57600)),
])
def test_connection_strings_people_use(text, expected):
    assert parse_connection_string(text) == expected


@pytest.mark.parametrize("text, hint", [
    ("", "empty"), ("udpin:14550", "HOST:PORT"), ("udpout:host:99999", "outside"),
    ("tcp:host:port", "not a number"), ("udpout:host:0", "outside 1..65535"),
    ("/dev/ttyUSB0,fast", "baud rate"), ("/dev/ttyUSB0,-5", "positive"),
    ("http://example.com:80", "unknown scheme"), ("ttyUSB0", "expected udpin"),
    ("udpin:my host:14550", "not a host"),
])
def test_bad_connection_strings_are_one_line_value_errors(text, hint):
    with pytest.raises(ConnectionStringError) as info:
        parse_connection_string(text)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    assert hint in message and "\n" not in message and "udpin:HOST:PORT" in message


def test_udpin_udpout_both_ways_and_replies_go_to_the_right_peer():
    with open_link("udpin:127.0.0.1:0") as ground:
        port = ground.local_port
        with open_link(f"udpout:127.0.0.1:{port}", system_id=1, component_id=1) as v1, \
                open_link(f"udpout:127.0.0.1:{port}", system_id=2, component_id=1) as v2:
            at_ground, at_v1, at_v2 = collector(ground), collector(v1), collector(v2)
            assert v1.send(heartbeat(v1.codec)) and v2.send(heartbeat(v2.codec))
            assert wait_until(lambda: len(at_ground) == 2, 2.0)
            assert {m.get_srcSystem() for m in at_ground} == {1, 2}
            assert len(ground.peers) == 2
            ping = ground.codec.build("PING", time_usec=1, seq=7, target_system=2,
                                      target_component=1)
            assert ground.send(ping, target_system=2)
            assert wait_until(lambda: at_v2, 2.0)
            assert not wait_until(lambda: at_v1, 0.1)  # addressed: only vehicle 2's address
            assert ground.send(heartbeat(ground.codec))  # target 0: every peer
            assert wait_until(lambda: at_v1 and len(at_v2) == 2, 2.0)
            assert ground.stats.frames_in == 2 and ground.stats.frames_out == 2


def test_udpin_with_nobody_heard_yet_reports_the_send_failed():
    with open_link("udpin:127.0.0.1:0") as ground:
        assert not ground.send(heartbeat(ground.codec))
        assert ground.stats.send_failures == 1


def test_tcp_client_and_server_both_ways_and_reconnect():
    with open_link("tcpin:127.0.0.1:0", system_id=1, component_id=1) as server:
        port = server.local_port
        with open_link(f"tcp:127.0.0.1:{port}") as client:
            at_server, at_client = collector(server), collector(client)
            assert client.send(heartbeat(client.codec))
            assert wait_until(lambda: at_server, 2.0)
            assert server.send(heartbeat(server.codec), target_system=255)
            assert wait_until(lambda: at_client, 2.0)
            assert server.client_count == 1
    # The server side went away and comes back on the same port: the client reconnects.
    with open_link("tcpin:127.0.0.1:0", system_id=1, component_id=1) as server:
        port = server.local_port
        client = open_link(f"tcp:127.0.0.1:{port}")
        try:
            assert wait_until(lambda: server.client_count == 1, 2.0)
            server.close()
            assert wait_until(lambda: not client.connected, 2.0)
            with open_link(f"tcpin:127.0.0.1:{port}", system_id=1, component_id=1) as again:
                at_again = collector(again)
                assert wait_until(lambda: client.connected, 3.0)
                assert client.reconnects == 1
                assert wait_until(lambda: client.send(heartbeat(client.codec)) and at_again, 2.0)
        finally:
            client.close()


def test_serial_link_over_pyserial_loopback():
    with open_link("serial:loop://:57600", system_id=1, component_id=1) as link:
        got = collector(link)  # loop:// hands our own bytes back to us
        for _ in range(3):
            assert link.send(heartbeat(link.codec))
        assert wait_until(lambda: len(got) == 3, 2.0)
        assert link.address.baud_rate == 57600


def test_open_failures_are_clear_link_errors():
    with open_link("udpin:127.0.0.1:0") as taken, \
            pytest.raises(LinkError, match="cannot open udpin:127.0.0.1"):
        open_link(f"udpin:127.0.0.1:{taken.local_port}")
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    port = free.getsockname()[1]
    free.close()
    with pytest.raises(LinkError, match="cannot connect to tcp:127.0.0.1"):
        open_link(f"tcp:127.0.0.1:{port}")
    with pytest.raises(LinkError, match="cannot open serial port /dev/does-not-exist"):
        open_link("/dev/does-not-exist,57600")


@pytest.mark.parametrize("kind", ["udp", "tcp"])
def test_ten_thousand_random_bytes_do_not_crash_or_hang_a_link(kind):
    rng = random.Random(1234)
    garbage = bytes(rng.getrandbits(8) for _ in range(10_000))
    peer_codec = MavCodec(1, 1)
    if kind == "udp":
        link = open_link("udpin:127.0.0.1:0")
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.connect(("127.0.0.1", link.local_port))
        for i in range(0, len(garbage), 1000):
            raw.send(garbage[i:i + 1000])
    else:
        link = open_link("tcpin:127.0.0.1:0")
        raw = socket.create_connection(("127.0.0.1", link.local_port))
        raw.sendall(garbage)
    with link:
        got = collector(link)
        assert wait_until(lambda: link.stats.bad_frames + link.stats.unknown_frames > 0, 2.0)
        for _ in range(20):
            raw.send(peer_codec.encode(heartbeat(peer_codec)))
        # A stream parser may sit inside a false frame the garbage started (up to 280
        # bytes claimed) and lose a frame or two there; datagrams lose nothing.
        assert wait_until(lambda: len(got) >= (20 if kind == "udp" else 15), 2.0)
        assert all(m.get_srcSystem() == 1 for m in got if m.get_type() == "HEARTBEAT")
    raw.close()


def test_close_releases_threads_and_a_bad_listener_does_not_kill_the_link():
    before = threading.active_count()
    link = open_link("udpin:127.0.0.1:0")
    got = []
    link.add_listener(lambda msg, _l: 1 / 0)
    link.add_listener(lambda msg, _l: got.append(msg))
    tx = MavCodec(1, 1)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.sendto(tx.encode(heartbeat(tx)), ("127.0.0.1", link.local_port))
    assert wait_until(lambda: got, 2.0)
    assert link.stats.listener_errors == 1
    link.close()
    link.close()  # idempotent
    raw.close()
    assert link.closed and threading.active_count() == before
