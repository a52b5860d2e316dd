"""The MAVLink 2 codec: round trips, signing guards, garbage tolerance."""

import random

import pytest

from mavlink_io.wire import MavCodec, SigningConfig

KEY = bytes(range(32))


def heartbeat(codec: MavCodec) -> bytes:
    return codec.encode(
        codec.build("HEARTBEAT", type=6, autopilot=8, base_mode=0, custom_mode=0,
                    system_status=0, mavlink_version=3)
    )


def test_round_trip_is_mavlink2():
    frame = heartbeat(MavCodec(255, 190))
    assert frame[0] == 0xFD
    (msg,) = MavCodec(1, 1).decode(frame)
    assert msg.get_type() == "HEARTBEAT"
    assert msg.get_srcSystem() == 255 and msg.get_srcComponent() == 190


def test_signed_accepted_unsigned_and_wrong_key_rejected():
    rx = MavCodec(1, 1, SigningConfig(KEY))
    assert len(rx.decode(heartbeat(MavCodec(255, 190, SigningConfig(KEY))))) == 1
    assert rx.decode(heartbeat(MavCodec(254, 190))) == []
    assert rx.decode(heartbeat(MavCodec(253, 190, SigningConfig(bytes(32))))) == []
    assert rx.stats.unsigned_rejected == 1
    assert rx.stats.bad_signature_rejected == 1


def test_replay_rejected():
    rx = MavCodec(1, 1, SigningConfig(KEY))
    frame = heartbeat(MavCodec(255, 190, SigningConfig(KEY)))
    assert len(rx.decode(frame)) == 1
    assert rx.decode(frame) == []
    assert rx.stats.replay_rejected == 1


def test_forged_future_timestamp_does_not_lock_out_the_real_sender():
    rx = MavCodec(1, 1, SigningConfig(KEY))
    real = MavCodec(255, 190, SigningConfig(KEY))
    assert len(rx.decode(heartbeat(real))) == 1
    forger = MavCodec(255, 190, SigningConfig(bytes(32)))
    forger._mav.signing.timestamp += 10**12  # a frame "from the far future"
    assert rx.decode(heartbeat(forger)) == []
    assert len(rx.decode(heartbeat(real))) == 1


def test_garbage_never_raises_and_datagram_parser_recovers_at_once():
    rx = MavCodec(1, 1)
    rng = random.Random(7)
    assert rx.decode_datagram(bytes(rng.getrandbits(8) for _ in range(10_000))) == []
    assert rx.stats.bad_frames > 0
    assert [m.get_type() for m in rx.decode_datagram(heartbeat(MavCodec(255, 190)))] == ["HEARTBEAT"]


def test_stream_parser_resynchronises_after_garbage():
    rx = MavCodec(1, 1)
    tx = MavCodec(255, 190)
    rng = random.Random(11)
    assert rx.decode(bytes(rng.getrandbits(8) for _ in range(10_000))) == []
    # A stream may lose the frame the garbage ran into, but no more than a couple.
    got = rx.decode(b"".join(heartbeat(tx) for _ in range(10)))
    assert len(got) >= 8


def test_bad_key_length_is_a_clear_error():
    with pytest.raises(ValueError, match="32 bytes"):
        SigningConfig(b"short")


def test_single_frame_datagrams_keep_every_check():
    """The one-frame datagram fast path still rejects what the stream parser rejects."""
    rx = MavCodec(1, 1, SigningConfig(KEY))
    real = MavCodec(255, 190, SigningConfig(KEY))
    frame = heartbeat(real)
    assert len(rx.decode_datagram(frame)) == 1
    assert rx.decode_datagram(frame) == []  # replay
    assert rx.decode_datagram(heartbeat(MavCodec(254, 190))) == []  # unsigned
    forger = MavCodec(255, 190, SigningConfig(bytes(32)))
    forger._mav.signing.timestamp += 10**12
    assert rx.decode_datagram(heartbeat(forger)) == []  # forged, future timestamp
    assert len(rx.decode_datagram(heartbeat(real))) == 1  # the real sender is not locked out
    corrupt = bytearray(heartbeat(real))
    corrupt[-14] ^= 0xFF  # a payload byte: the CRC no longer matches
    assert rx.decode_datagram(bytes(corrupt)) == []
    assert rx.stats.replay_rejected == 1 and rx.stats.unsigned_rejected == 1
    assert rx.stats.bad_signature_rejected == 1 and rx.stats.bad_frames == 1
    # Two frames in one datagram take the stream path and both arrive.
    assert len(rx.decode_datagram(heartbeat(real) + heartbeat(real))) == 2
