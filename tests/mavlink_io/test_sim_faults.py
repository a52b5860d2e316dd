"""Every fault the simulator injects, seen from a ground station on a real socket."""

from __future__ import annotations

import math
import os
import random
import socket
import time

import pytest
from test_sim_support import MiniGcs, quiet_config, start_mission, survey_items

from mavlink_io.sim import (
    FaultConfigError,
    LinkImpairment,
    MissionServerSettings,
    SimVehicle,
    TelemetryRates,
)
from mavlink_io.sim.faults import ImpairedChannel
from mavlink_io.types import MissionResult
from mavlink_io.wire import MavCodec, SigningConfig, frame_signed, signing_timestamp_now

KEY = bytes(range(32))
# PX4 timings (re-request after 250 ms) and a client retrying after 100 ms keep lossy
# transfers short.
FAST = dict(autopilot="px4")


def assert_mission_is(sim: SimVehicle, gcs: MiniGcs, items: list) -> None:
    """Nothing lost, nothing extra: the download equals the upload item for item."""
    got = gcs.download(timeout_s=0.05, retries=100)
    assert got is not None
    assert [(m.seq, m.command, m.x, m.y, m.z) for m in got] == [
        (i.seq, i.command, i.latitude_e7, i.longitude_e7, i.altitude_m) for i in items]
    assert len(sim.state.mission) == len(items)


@pytest.mark.slow
@pytest.mark.parametrize("fault", [
    dict(loss_rate=0.2),
    dict(duplicate_rate=0.3),
    dict(reorder_rate=0.3, reorder_delay_s=0.02),
    dict(latency_s=0.01),
    dict(loss_rate=0.1, duplicate_rate=0.1, reorder_rate=0.1, latency_s=0.01),
], ids=["loss", "duplication", "reordering", "latency", "all"])
def test_upload_survives_link_faults(fault: dict) -> None:
    with SimVehicle(quiet_config(seed=11, **FAST)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.wait_heartbeat() is not None
        sim.faults.set(**fault)
        items = survey_items(20, sim.config.home)
        assert gcs.upload(items, timeout_s=0.05, retries=100) == MissionResult.ACCEPTED
        assert_mission_is(sim, gcs, items)
        assert sim.errors == []


def test_impaired_channel_is_deterministic_and_hits_its_rates() -> None:
    imp = LinkImpairment(loss_rate=0.2, duplicate_rate=0.1)

    def run(seed: int) -> list[int]:
        ch = ImpairedChannel(seed, "in")
        return [len(ch.submit(0.0, imp, 40, n)) for n in range(10_000)]

    a, b, c = run(1), run(1), run(2)
    assert a == b and a != c
    assert a.count(0) / len(a) == pytest.approx(0.2, abs=0.02)
    assert a.count(2) / len(a) == pytest.approx(0.08, abs=0.015)  # 10 % of the 80 % kept


def test_bad_fault_settings_are_one_line_errors() -> None:
    sim = SimVehicle(quiet_config())
    with pytest.raises(FaultConfigError, match="loss_rate must be between 0 and 1"):
        sim.faults.loss_rate = 1.5
    with pytest.raises(FaultConfigError, match="unknown link fault 'lossrate'"):
        sim.faults.set(lossrate=0.1)
    with pytest.raises(FaultConfigError, match="bandwidth_bytes_s"):
        sim.faults.bandwidth_bytes_s = 0
    with pytest.raises(FaultConfigError, match="direction"):
        sim.faults.set(direction="up", loss_rate=0.1)


def test_bandwidth_cap_paces_frames_like_a_radio() -> None:
    with SimVehicle(quiet_config(**FAST)) as sim, MiniGcs(sim.connection_string) as gcs:
        items = survey_items(40, sim.config.home)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        rate = 2000.0
        sim.faults.set(direction="out", bandwidth_bytes_s=rate)
        gcs.drain()
        start = len(gcs.raw)
        t0 = time.monotonic()
        for seq in range(40):  # a burst of requests: the answers queue in the "radio"
            gcs.send("MISSION_REQUEST_INT", target_system=1, target_component=1, seq=seq,
                     mission_type=0)
        got = [gcs.recv("MISSION_ITEM_INT", 5.0, lambda m, s=seq: m.seq == s) for seq in range(40)]
        elapsed = time.monotonic() - t0
        assert all(got)
        sent_bytes = sum(len(d) for d in gcs.raw[start:])
        assert elapsed == pytest.approx(sent_bytes / rate, rel=0.15)


def test_latency_delays_every_answer() -> None:
    with SimVehicle(quiet_config()) as sim, MiniGcs(sim.connection_string) as gcs:
        sim.faults.set(direction="out", latency_s=0.25)
        t0 = time.monotonic()
        assert gcs.command(512, 242.0) == 0  # REQUEST_MESSAGE: HOME_POSITION
        assert time.monotonic() - t0 >= 0.25  # never sooner than the latency


def test_outage_silences_the_link_then_it_returns() -> None:
    config = quiet_config(telemetry=TelemetryRates.quiet().with_changes(heartbeat_hz=20.0))
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.wait_heartbeat() is not None
        sim.faults.outage(0.6)
        time.sleep(0.05)
        gcs.drain()
        t0 = time.monotonic()
        assert gcs.command(512, 242.0, timeout_s=0.2) is None  # our command is lost too
        assert gcs.recv("HEARTBEAT", 1.0) is not None
        assert time.monotonic() - t0 > 0.5  # 20 Hz heartbeats stopped for the outage
        assert gcs.command(512, 242.0) == 0


@pytest.mark.parametrize("keep_mission", [True, False])
def test_reboot_mid_upload(keep_mission: bool) -> None:
    with SimVehicle(quiet_config(**FAST, tcp_port=0)) as sim, \
            MiniGcs(sim.connection_string) as gcs, MiniGcs(sim.tcp_connection_string) as tcp:
        old = survey_items(3, sim.config.home)
        assert gcs.upload(old) == MissionResult.ACCEPTED
        sim.faults.reboot(keep_mission=keep_mission, down_s=0.5, on_upload_seq=5)
        new = survey_items(20, sim.config.home, altitude_m=50.0)
        assert gcs.upload(new, timeout_s=0.1, retries=3) is None  # it went away mid-upload
        assert sim.wait_for(lambda s: not s.rebooting, 2.0)
        assert gcs.wait_heartbeat(timeout_s=2.0) is not None
        state = sim.state
        assert state.mission == (tuple(old) if keep_mission else ())
        assert not state.armed and state.mode == "POSCTL"
        assert any(e.kind == "reboot" for e in sim.events())
        assert gcs.upload(new) == MissionResult.ACCEPTED  # and it takes uploads again
        # The reboot closed the TCP connection, as a real autopilot's would: the
        # client's reader saw the end of the stream.
        tcp._rx.join(2.0)
        assert not tcp._rx.is_alive()


def test_signing_required_rejects_unsigned_wrong_key_and_replays() -> None:
    with SimVehicle(quiet_config(signing_key=KEY)) as sim:
        signed = SigningConfig(KEY, link_id=1)
        # A valid frame is answered at once with a heartbeat: silence means rejection.
        with MiniGcs(sim.connection_string) as plain:
            assert plain.wait_heartbeat(timeout_s=0.4) is None  # never learnt as a peer
        assert sim.link_stats().unsigned_rejected > 0
        with MiniGcs(sim.connection_string, signing=SigningConfig(bytes(32))) as wrong:
            assert wrong.wait_heartbeat(timeout_s=0.4) is None
        assert sim.link_stats().bad_signature_rejected > 0
        with MiniGcs(sim.connection_string, signing=signed) as gcs:
            assert gcs.wait_heartbeat() is not None
            assert all(frame_signed(d) for d in gcs.raw[-5:])  # the vehicle signs too
            frame = gcs.codec.encode(gcs.codec.build(
                "COMMAND_LONG", target_system=1, target_component=1, command=512,
                confirmation=0, param1=242.0, param2=0, param3=0, param4=0, param5=0,
                param6=0, param7=0))
            gcs.send_raw(frame)
            assert gcs.recv("COMMAND_ACK") is not None
            replays_before = sim.link_stats().replay_rejected
            gcs.send_raw(frame)  # had it got through, the repeat would be ACKed again
            assert gcs.recv("COMMAND_ACK", 0.3) is None
            assert sim.link_stats().replay_rejected == replays_before + 1


def test_forged_future_timestamp_does_not_lock_out_the_real_sender() -> None:
    with SimVehicle(quiet_config(signing_key=KEY)) as sim, \
            MiniGcs(sim.connection_string, signing=SigningConfig(KEY)) as gcs:
        assert gcs.wait_heartbeat() is not None
        forger = MavCodec(255, 190, SigningConfig(bytes([7]) * 32))
        forger._mav.signing.timestamp = signing_timestamp_now() + 10**12  # far in the future
        gcs.send_raw(forger.encode(forger.build("HEARTBEAT", type=6, autopilot=8, base_mode=0,
                                                custom_mode=0, system_status=4,
                                                mavlink_version=3)))
        time.sleep(0.1)
        assert gcs.command(512, 242.0) == 0  # the real ground station still gets through


def test_signing_switched_on_while_running() -> None:
    with SimVehicle(quiet_config()) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.command(512, 242.0) == 0
        sim.faults.require_signing(KEY)
        time.sleep(0.2)
        assert gcs.command(512, 242.0, timeout_s=0.5) is None
        sim.faults.require_signing(None)
        time.sleep(0.2)
        assert gcs.command(512, 242.0) == 0


def test_vehicle_dies_silently_mid_mission() -> None:
    with SimVehicle(quiet_config(time_scale=20.0, **FAST)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(survey_items(10, sim.config.home)) == MissionResult.ACCEPTED
        sim.faults.kill("silent", on_mission_seq=4)
        start_mission(gcs, sim)
        assert sim.wait_for(lambda s: not s.alive, 10.0)
        assert sim.state.mission_seq == 4
        gcs.drain()
        assert gcs.recv("HEARTBEAT", 1.1) is None  # 1 Hz heartbeats: one would have come
        assert gcs.command(512, 242.0, timeout_s=0.2) is None


def test_vehicle_reports_a_failsafe_and_lands() -> None:
    with SimVehicle(quiet_config(time_scale=20.0, **FAST)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(survey_items(10, sim.config.home)) == MissionResult.ACCEPTED
        sim.faults.kill("failsafe", on_mission_seq=3, reason="motor 2 failed")
        start_mission(gcs, sim)
        text = gcs.recv("STATUSTEXT", 10.0, lambda m: "Failsafe" in m.text)
        assert text is not None and text.severity == 2 and "motor 2 failed" in text.text
        assert gcs.recv("HEARTBEAT", 2.0, lambda m: m.system_status == 5) is not None
        assert sim.wait_for(lambda s: not s.armed, 10.0)
        assert sim.state.mode == "LAND" and sim.state.relative_altitude_m == 0.0
        assert sim.state.failsafe == "motor 2 failed"


def test_garbage_never_crashes_or_hangs_it() -> None:
    rng = random.Random(4)
    with SimVehicle(quiet_config(tcp_port=0)) as sim, MiniGcs(sim.connection_string) as gcs:
        blob = bytes(rng.randrange(256) for _ in range(10_000))
        noise = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for i in range(0, len(blob), 137):  # datagrams of garbage
            noise.sendto(blob[i:i + 137], ("127.0.0.1", sim.udp_port))
        gcs.send_raw(blob[:1500])  # garbage from a known peer, too
        noise.close()
        with socket.create_connection(("127.0.0.1", sim.tcp_port)) as tcp:
            tcp.sendall(blob)  # one stream of garbage
            tcp.sendall(os.urandom(5000) + b"\xfd" * 300)
        assert gcs.command(512, 242.0) == 0
        stats = sim.link_stats()
        assert stats.bad_frames + stats.unknown_frames > 0
        assert sim.errors == []
        # Garbage made no UDP peer: only the ground station is one.
        udp_peers = [p for p in sim.peers() if p.startswith("udp")]
        assert udp_peers == [f"udp:127.0.0.1:{gcs.sock.getsockname()[1]}"]


def test_mission_server_answers_odd_but_wellformed_requests() -> None:
    """Fields at their extremes (NaN params, unknown mission types, huge counts)."""
    settings = MissionServerSettings(mission_capacity=100)
    with SimVehicle(quiet_config(mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        nan = float("nan")
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=65535,
                 mission_type=0)
        assert gcs.recv("MISSION_ACK").type == MissionResult.NO_SPACE
        gcs.send("MISSION_REQUEST_LIST", target_system=1, target_component=1, mission_type=77)
        assert gcs.recv("MISSION_ACK").type == MissionResult.UNSUPPORTED
        gcs.send("MISSION_REQUEST_INT", target_system=1, target_component=1, seq=9,
                 mission_type=0)
        assert gcs.recv("MISSION_ACK").type == MissionResult.INVALID_SEQUENCE
        for command in (400, 176, 22, 300, 224, 511, 512, 179, 193, 178, 9999):
            assert gcs.command(command, nan, nan, nan, nan, nan, nan, nan) is not None
        gcs.send("SET_MODE", target_system=1, base_mode=255, custom_mode=0xFFFFFFFF)
        assert gcs.recv("COMMAND_ACK", where=lambda m: m.command == 176).result == 2
        assert sim.errors == []


def test_random_wellformed_messages_never_raise() -> None:
    """Every message the simulator acts on, with random field values (NaN and infinities
    for floats, any value of the wire type for integers), from several sources."""
    rng = random.Random(5)

    def f() -> float:
        return rng.choice([math.nan, math.inf, -math.inf, 0.0, -1.0, 1e9,
                           rng.uniform(-1000, 1000)])

    def u(bits: int) -> int:
        return rng.choice([0, 1, (1 << bits) - 1, rng.randrange(1 << bits)])

    def i32() -> int:
        return rng.choice([0, -(1 << 31), (1 << 31) - 1, rng.randrange(-(1 << 31), 1 << 31)])

    def item(name: str) -> dict:
        xy = (f(), f()) if name == "MISSION_ITEM" else (i32(), i32())
        return dict(seq=u(16), frame=u(8), command=rng.choice([16, 20, 21, 22, 177, 178,
                                                                5001, 5100, u(16)]),
                    current=u(8), autocontinue=u(8), param1=f(), param2=f(), param3=f(),
                    param4=f(), x=xy[0], y=xy[1], z=f(), mission_type=rng.choice([0, 1, 2, u(8)]))

    makers = {
        "MISSION_COUNT": lambda: dict(count=rng.choice([0, 1, 3, u(16)]),
                                      mission_type=rng.choice([0, 1, 2, 255, u(8)])),
        "MISSION_ITEM_INT": lambda: item("MISSION_ITEM_INT"),
        "MISSION_ITEM": lambda: item("MISSION_ITEM"),
        "MISSION_REQUEST_INT": lambda: dict(seq=u(16), mission_type=u(8)),
        "MISSION_REQUEST": lambda: dict(seq=u(16), mission_type=u(8)),
        "MISSION_REQUEST_LIST": lambda: dict(mission_type=u(8)),
        "MISSION_CLEAR_ALL": lambda: dict(mission_type=rng.choice([0, 255, u(8)])),
        "MISSION_SET_CURRENT": lambda: dict(seq=u(16)),
        "MISSION_ACK": lambda: dict(type=u(8), mission_type=u(8)),
        "COMMAND_LONG": lambda: dict(command=rng.choice([20, 21, 22, 176, 178, 179, 193, 224,
                                                         300, 400, 410, 511, 512, 520, u(16)]),
                                     confirmation=u(8), param1=f(), param2=f(), param3=f(),
                                     param4=f(), param5=f(), param6=f(), param7=f()),
        "COMMAND_INT": lambda: dict(frame=u(8), command=rng.choice([22, 176, 179, 300, u(16)]),
                                    current=u(8), autocontinue=u(8), param1=f(), param2=f(),
                                    param3=f(), param4=f(), x=i32(), y=i32(), z=f()),
    }
    with SimVehicle(quiet_config(time_scale=50.0)) as sim, MiniGcs(sim.connection_string) as gcs, \
            MiniGcs(sim.connection_string, system_id=77, component_id=1) as other:
        for n in range(600):
            name = rng.choice(sorted(makers))
            sender = gcs if n % 3 else other
            sender.send(name, target_system=1, target_component=rng.choice([0, 1]),
                        **makers[name]())
            if n % 50 == 0:
                sender.send("SET_MODE", target_system=1, base_mode=u(8), custom_mode=u(32))
        time.sleep(0.3)
        assert sim.errors == []
        assert sim.link_stats().frames_in >= 600  # they all arrived and were looked at
        gcs.drain()
        assert gcs.command(512, 242.0) == 0  # still answering
