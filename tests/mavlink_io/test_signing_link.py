"""MAVLink 2 signing on a ground-station link: accepted, rejected, replayed, forged."""

from __future__ import annotations

import socket

import pytest
from scripted_vehicle import Script, ScriptedVehicle

from mavlink_io.gcs import GroundStation, SigningProblemError
from mavlink_io.links import wait_until
from mavlink_io.signing import (
    SigningKeyError,
    key_from_passphrase,
    load_signing_key,
    signing_for_link,
)
from mavlink_io.signing_setup import SigningSetupError
from mavlink_io.types import MissionItem
from mavlink_io.wire import MavCodec, SigningConfig, frame_signed

KEY = bytes(range(1, 33))


def heartbeat_frame(codec: MavCodec) -> bytes:
    return codec.encode(codec.build("HEARTBEAT", type=2, autopilot=12, base_mode=0,
                                    custom_mode=0, system_status=4, mavlink_version=3))


@pytest.fixture
def signed_gcs():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2,
                       signing=signing_for_link(KEY)) as gcs:
        yield gcs


def send(gcs: GroundStation, frame: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(frame, ("127.0.0.1", gcs.links[0].local_port))


def test_signed_vehicle_accepted_and_our_frames_are_signed(signed_gcs):
    with ScriptedVehicle(signed_gcs.links[0].local_port, system_id=2,
                         signing=SigningConfig(KEY)) as sv:
        v = signed_gcs.wait_for_vehicle(2, timeout_s=3)
        items = [MissionItem(seq=i, command=16, latitude_e7=470000000 + i) for i in range(5)]
        assert v.mission.upload(items).verified  # the vehicle checks our signatures too
        assert sv.codec.stats.unsigned_rejected == 0 and sv.codec.stats.bad_signature_rejected == 0
        assert all(frame_signed(bytes(m.get_msgbuf())) for m in sv.received)
        assert signed_gcs.links[0].stats.signing_rejected == 0


def test_unsigned_and_wrongly_signed_vehicles_are_rejected_and_counted(signed_gcs):
    send(signed_gcs, heartbeat_frame(MavCodec(3, 1)))
    send(signed_gcs, heartbeat_frame(MavCodec(4, 1, SigningConfig(bytes(32)))))
    link = signed_gcs.links[0]
    assert wait_until(lambda: link.stats.unsigned_rejected == 1
                      and link.stats.bad_signature_rejected == 1, 2.0)
    assert signed_gcs.vehicles == {}
    assert link.stats.rejected_frames >= 2


def test_radio_status_is_allow_listed_unsigned(signed_gcs):
    radio = MavCodec(51, 68)  # a SiK radio's identity
    got = []
    signed_gcs.links[0].add_listener(lambda m, _l: got.append(m.get_type()))
    send(signed_gcs, radio.encode(radio.build("RADIO_STATUS", rssi=200, remrssi=190, txbuf=90,
                                              noise=40, remnoise=41, rxerrors=0, fixed=0)))
    assert wait_until(lambda: "RADIO_STATUS" in got, 2.0)


def test_replayed_frame_is_rejected(signed_gcs):
    vehicle = MavCodec(5, 1, SigningConfig(KEY))
    frame = heartbeat_frame(vehicle)
    send(signed_gcs, frame)
    signed_gcs.wait_for_vehicle(5, timeout_s=2)
    send(signed_gcs, frame)
    assert wait_until(lambda: signed_gcs.links[0].stats.replay_rejected == 1, 2.0)


def test_forged_future_timestamp_does_not_lock_out_the_real_sender(signed_gcs):
    real = MavCodec(6, 1, SigningConfig(KEY))
    send(signed_gcs, heartbeat_frame(real))
    v = signed_gcs.wait_for_vehicle(6, timeout_s=2)
    forger = MavCodec(6, 1, SigningConfig(bytes(32)))
    forger._mav.signing.timestamp += 10**12  # a frame "from the far future", wrong key
    send(signed_gcs, heartbeat_frame(forger))
    before = v.telemetry.sequence.received
    for _ in range(3):
        send(signed_gcs, heartbeat_frame(real))
    assert wait_until(lambda: v.telemetry.sequence.received == before + 3, 2.0)
    assert signed_gcs.links[0].stats.bad_signature_rejected == 1


def test_key_files_raw_and_hex_and_clear_errors(tmp_path):
    raw = tmp_path / "key.bin"
    raw.write_bytes(KEY)
    hexfile = tmp_path / "key.hex"
    hexfile.write_text(KEY.hex().upper() + "\n")
    assert load_signing_key(raw) == KEY == load_signing_key(hexfile)
    assert signing_for_link(hexfile, link_id=3).link_id == 3
    assert len(key_from_passphrase("correct horse")) == 32
    short = tmp_path / "short"
    short.write_bytes(b"abc")
    with pytest.raises(SigningKeyError, match="32 raw bytes or 64 hex digits"):
        load_signing_key(short)
    with pytest.raises(SigningKeyError, match="cannot read signing key file"):
        load_signing_key(tmp_path / "missing")


# --- provisioning over SETUP_SIGNING, and unsigned vehicles reported as such ---------------

NEW_KEY = bytes(range(100, 132))


def test_provision_a_key_on_an_unsigned_link_then_clear_it():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, system_id=2) as sv:
        v = gcs.wait_for_vehicle(2, timeout_s=3)
        v.signing.provision(NEW_KEY)
        assert sv.codec.signing is not None and sv.codec.signing.secret_key == NEW_KEY
        assert gcs.links[0].codec.signing.secret_key == NEW_KEY
        items = [MissionItem(seq=i, command=16, latitude_e7=470000000 + i) for i in range(3)]
        assert v.mission.upload(items).verified  # both ends sign and check now
        n = len(sv.received)
        assert wait_until(lambda: len(sv.received) > n + 2, 2.0)
        assert all(frame_signed(bytes(m.get_msgbuf())) for m in sv.received[n:])
        v.signing.clear()
        assert sv.codec.signing is None and gcs.links[0].codec.signing is None
        assert v.mission.upload(items).verified


def test_provision_a_new_key_on_an_already_signed_link(signed_gcs):
    with ScriptedVehicle(signed_gcs.links[0].local_port, system_id=2,
                         signing=SigningConfig(KEY)) as sv:
        v = signed_gcs.wait_for_vehicle(2, timeout_s=3)
        v.signing.provision(NEW_KEY)
        assert sv.codec.signing.secret_key == NEW_KEY
        assert signed_gcs.links[0].codec.signing.secret_key == NEW_KEY
        seen = v.telemetry.sequence.received
        assert wait_until(lambda: v.telemetry.sequence.received > seen + 2, 2.0)


def test_a_vehicle_that_refuses_the_key_is_reported_with_its_text():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, system_id=2,
                            script=Script(refuse_signing_setup=True)):
        v = gcs.wait_for_vehicle(2, timeout_s=3)
        v.signing.heartbeat_timeout_s = 0.5
        with pytest.raises(SigningSetupError, match="Won't setup signing when armed"):
            v.signing.provision(NEW_KEY, attempts=2)
        assert gcs.links[0].codec.signing is None  # left as it was


def test_unsigned_vehicle_on_a_signed_link_is_a_signing_problem_not_silence(signed_gcs):
    with ScriptedVehicle(signed_gcs.links[0].local_port, system_id=7):
        with pytest.raises(SigningProblemError) as info:
            signed_gcs.wait_for_vehicle(7, timeout_s=1.0)
        assert str(info.value).startswith(
            "vehicle 7 sends unsigned frames on udpin:127.0.0.1:")
        assert str(info.value).endswith("which requires signing: provision a key with "
                                        "`fleet keys`")
        assert signed_gcs.signing_problem(7).unsigned_frames > 0
    with ScriptedVehicle(signed_gcs.links[0].local_port, system_id=8,
                         signing=SigningConfig(NEW_KEY)), \
            pytest.raises(SigningProblemError, match="vehicle 8 signs with a different key"):
        signed_gcs.wait_for_vehicle(8, timeout_s=1.0)
