"""The tunnel transport over real loopback links: fragments, ACKs and resends through a
lossy relay, the resend budget, duplicates, sessions, signing and addressing."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest
from onboard_support import LossyUdpProxy

from mavlink_io.links import Link, open_link, wait_until
from mavlink_io.tunnel import Address, RetransmitPolicy, TunnelEndpoint
from mavlink_io.tunnel.frames import TUNNEL_PAYLOAD_TYPE, fragment
from mavlink_io.wire import MavCodec, SigningConfig

FAST = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.02, max_timeout_s=0.2,
                        max_sends=40)
GROUND = Address(255, 190)
BOARD = Address(1, 191)


@dataclass
class Pair:
    ground: TunnelEndpoint
    board: TunnelEndpoint
    proxy: LossyUdpProxy
    ground_link: Link


@contextlib.contextmanager
def pair(*, loss: float = 0.0, policy: RetransmitPolicy = FAST,
         ground_signing: SigningConfig | None = None, board_signing: SigningConfig | None = None,
         require_signed: bool = False) -> Iterator[Pair]:
    """A ground endpoint on udpin and a board endpoint reaching it through a relay."""
    with open_link("udpin:127.0.0.1:0", signing=ground_signing) as ground_link:
        proxy = LossyUdpProxy(ground_link.local_port, loss=loss, seed=3)
        try:
            with open_link(proxy.connection, system_id=1, component_id=191,
                           signing=board_signing) as board_link, \
                    TunnelEndpoint([ground_link], policy=policy,
                                   require_signed=require_signed) as ground, \
                    TunnelEndpoint([board_link], policy=policy) as board:
                yield Pair(ground, board, proxy, ground_link)
        finally:
            proxy.close()


def receive_all(endpoint: TunnelEndpoint, count: int, timeout_s: float) -> list:
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        delivery = endpoint.receive(0.05)
        if delivery is not None:
            got.append(delivery)
    return got


def test_messages_arrive_whole_in_order_and_once_through_heavy_loss():
    rng = np.random.default_rng(5)
    messages = [rng.integers(0, 256, int(size), dtype=np.uint8).tobytes()
                for size in rng.integers(1, 1500, 30)]
    with pair(loss=0.25) as p:
        ground, board, proxy = p.ground, p.board, p.proxy
        for data in messages:
            board.send(GROUND, 42, data)
        got = receive_all(ground, len(messages), 20.0)
        assert board.flush(10.0)
        extra = ground.receive(0.2)
    assert [d.data for d in got] == messages and extra is None
    assert {(d.sender, d.session_id, d.control) for d in got} == {(BOARD, 42, False)}
    stats = board.stats
    assert proxy.dropped > 0 and stats.retransmissions > 0
    assert stats.messages_abandoned == 0 and ground.stats.duplicates > 0
    assert stats.fragments_sent > sum(-(-len(m) // 112) for m in messages)


def test_the_resend_budget_gives_up_and_later_messages_are_not_held_behind_it():
    budget = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.02, max_timeout_s=0.1,
                              max_sends=3)
    with pair(policy=budget) as p:
        ground, board, proxy = p.ground, p.board, p.proxy
        board.send(GROUND, 7, b"hello")  # let the ground learn where the board is
        assert receive_all(ground, 1, 2.0)[0].data == b"hello"
        assert board.flush(2.0) and board.abandoned() == []
        proxy.blackhole.set()
        lost = board.send(GROUND, 7, b"lost in a radio shadow")
        assert board.flush(5.0)  # it gives up (within its budget of sends), never hangs
        assert board.abandoned() == [(GROUND, 7, lost)]
        assert board.stats.messages_abandoned == 1
        proxy.blackhole.clear()
        board.send(GROUND, 7, b"after the shadow")
        (after,) = receive_all(ground, 1, 2.0)
    assert after.data == b"after the shadow"  # not stuck waiting for the abandoned one
    assert budget.give_up_after_s() == pytest.approx(0.25)


def test_duplicated_frames_are_delivered_once_and_acknowledged_every_time():
    with open_link("udpin:127.0.0.1:0") as ground_link, TunnelEndpoint([ground_link]) as ground:
        codec = MavCodec(1, 191)
        (frame,) = fragment(3, 1, 1, b"same bytes twice")
        datagram = codec.encode(codec.build(
            "TUNNEL", target_system=255, target_component=190, payload_type=TUNNEL_PAYLOAD_TYPE,
            payload_length=len(frame.encode()),
            payload=list(frame.encode().ljust(128, b"\0"))))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.settimeout(1.0)
            for _ in range(3):
                sock.sendto(datagram, ("127.0.0.1", ground_link.local_port))
            acks = [codec.decode_datagram(sock.recvfrom(4096)[0]) for _ in range(3)]
        got = receive_all(ground, 2, 0.3)
    assert [d.data for d in got] == [b"same bytes twice"]
    assert ground.stats.duplicates == 2 and ground.stats.acks_sent == 3
    assert all(m[0].get_type() == "TUNNEL" and m[0].target_system == 1 for m in acks)


def test_frames_of_other_sessions_are_neither_acknowledged_nor_delivered():
    short = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.02, max_timeout_s=0.05,
                             max_sends=4)
    with pair(policy=short) as p:
        ground, board = p.ground, p.board
        ground.accept_sessions({5})
        old = board.send(GROUND, 4, b"from an old negotiation")
        assert board.flush(3.0)
        board.send(GROUND, 5, b"current")
        got = receive_all(ground, 2, 0.3)
        assert board.abandoned() == [(GROUND, 4, old)]
    assert [(d.session_id, d.data) for d in got] == [(5, b"current")]
    assert ground.stats.stale_session_frames == 4


def test_a_signed_link_refuses_unsigned_tunnel_frames_and_accepts_signed_ones():
    key = bytes(range(32))
    no_retry = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.05,
                                max_timeout_s=0.05, max_sends=2)
    with pair(ground_signing=SigningConfig(key), policy=no_retry) as p:
        ground, board = p.ground, p.board
        board.send(GROUND, 1, b"unsigned")
        assert receive_all(ground, 1, 0.3) == []
        assert p.ground_link.stats.unsigned_rejected > 0
    with pair(ground_signing=SigningConfig(key), board_signing=SigningConfig(key),
              require_signed=True) as p:
        p.board.send(GROUND, 1, b"signed")
        assert [d.data for d in receive_all(p.ground, 1, 2.0)] == [b"signed"]


def test_require_signed_refuses_unsigned_frames_even_on_an_unsigned_link():
    no_retry = RetransmitPolicy(first_timeout_s=0.05, min_timeout_s=0.05,
                                max_timeout_s=0.05, max_sends=2)
    with pair(require_signed=True, policy=no_retry) as p:
        ground, board = p.ground, p.board
        board.send(GROUND, 1, b"unsigned")
        assert receive_all(ground, 1, 0.3) == []
        assert wait_until(lambda: ground.stats.unsigned_rejected >= 1, 1.0)


@pytest.mark.parametrize("change", ["payload_type", "target_component", "target_system"])
def test_tunnel_frames_not_for_us_are_ignored(change):
    with open_link("udpin:127.0.0.1:0") as ground_link, TunnelEndpoint([ground_link]) as ground:
        codec = MavCodec(1, 191)
        (frame,) = fragment(3, 1, 1, b"for someone else")
        fields = {"target_system": 255, "target_component": 190,
                  "payload_type": TUNNEL_PAYLOAD_TYPE}
        fields[change] = {"payload_type": 0, "target_component": 1, "target_system": 2}[change]
        datagram = codec.encode(codec.build(
            "TUNNEL", payload_length=len(frame.encode()),
            payload=list(frame.encode().ljust(128, b"\0")), **fields))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.sendto(datagram, ("127.0.0.1", ground_link.local_port))
            assert ground.receive(0.3) is None
    assert ground.stats.acks_sent == 0


def test_bad_settings_are_one_line_errors():
    with pytest.raises(ValueError, match="min"):
        RetransmitPolicy(min_timeout_s=0.5, first_timeout_s=0.1)
    with pytest.raises(ValueError, match="at least one link"):
        TunnelEndpoint([])
