"""Telemetry on request and readiness, against an autopilot that sends nothing until asked."""

from __future__ import annotations

import pytest
from quiet_autopilot import QuietAutopilot

from mavlink_io.gcs import GroundStation
from mavlink_io.links import wait_until
from mavlink_io.readiness import NoPositionError, VehicleNotReadyError
from mavlink_io.streams import StreamConfig
from mavlink_io.wire import message_id

QUICK_STREAMS = StreamConfig(first_request_after_s=0.2, stale_min_s=0.6, retry_s=0.3,
                             home_request_every_s=0.3)
SET_MESSAGE_INTERVAL, REQUEST_MESSAGE = 511, 512
# For vehicles that stream unasked: time for their first frames to be taken in (the first
# ArduPilot heartbeat loads pymavlink's mode tables on the receiver thread).
PATIENT_STREAMS = StreamConfig(first_request_after_s=1.5, stale_min_s=0.6, retry_s=0.3,
                               home_request_every_s=0.3)


def interval_requests(sv: QuietAutopilot, name: str) -> list[float]:
    return [p2 for cmd, p1, p2 in list(sv.commands_seen)
            if cmd == SET_MESSAGE_INTERVAL and int(p1) == message_id(name)]


@pytest.fixture
def station():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, lost_after_s=0.6,
                       stream_config=QUICK_STREAMS) as gcs:
        yield gcs


def test_the_streams_a_run_needs_are_requested_and_then_arrive(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert v.telemetry.gps is None  # nothing but heartbeats until asked
        assert wait_until(lambda: v.telemetry.gps is not None
                          and v.telemetry.null_position_s is not None, 5.0)
        assert interval_requests(sv, "GLOBAL_POSITION_INT") == [200_000.0]  # 5 Hz
        for name in ("GPS_RAW_INT", "SYS_STATUS", "MISSION_CURRENT", "VFR_HUD", "ATTITUDE",
                     "BATTERY_STATUS", "EKF_STATUS_REPORT", "EXTENDED_SYS_STATE"):
            assert wait_until(lambda n=name: interval_requests(sv, n), 3.0), name
        assert sv.data_streams_seen == []  # SET_MESSAGE_INTERVAL worked: no fallback
        status = v.streams.status()
        assert status["GLOBAL_POSITION_INT"].last_result == "accepted"


def test_before_a_fix_the_vehicle_is_not_ready_and_zeros_are_no_position(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: v.telemetry.gps is not None
                          and v.telemetry.null_position_s is not None
                          and v.telemetry.estimator is not None, 5.0)
        r = v.readiness()
        assert not r.ready and r.position_is_null_island and v.telemetry.position is None
        assert r.problems[:2] == ("position reads (0, 0): the autopilot has no fix yet",
                                  "no 3D GPS fix yet (GPS_RAW_INT fix_type 1)")
        assert r.estimator_healthy is False and not r.home_set
        with pytest.raises(NoPositionError, match="vehicle 1: no position within 0.3 s "
                                                  r"\(it reports \(0, 0\)"):
            v.wait_ready(0.3)
        sv.state.got_fix()
        r = v.wait_ready(5.0)  # home comes on MAV_CMD_REQUEST_MESSAGE, asked until it does
        assert r.ready and r.has_3d_fix and r.estimator_healthy and r.home_set
        assert v.telemetry.home.latitude_deg == pytest.approx(40.4547)
        assert any(cmd == REQUEST_MESSAGE and int(p1) == message_id("HOME_POSITION")
                   for cmd, p1, _ in sv.commands_seen)


def test_an_unhealthy_estimator_is_named(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.got_fix()
        sv.state.ekf_flags = 1 | 2 | 4  # attitude and velocities, no absolute position
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: v.telemetry.estimator is not None, 5.0)
        with pytest.raises(VehicleNotReadyError) as info:
            v.wait_ready(1.5)
        assert str(info.value).startswith("vehicle 1 not ready after 1.5 s: estimator not "
                                          "healthy (EKF_STATUS_REPORT: absolute horizontal "
                                          "position, absolute vertical position)")


def test_ardupilot_falls_back_to_request_data_stream(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.interval_result = 3  # MAV_RESULT_UNSUPPORTED
        sv.state.got_fix()
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: v.telemetry.position is not None, 5.0)
        # Position can arrive (stream 6) before the last streams are asked for: under
        # load (six test workers on two cores) the requests for 10 and 12 came after it.
        assert wait_until(lambda: set(sv.data_streams_seen) >= {2, 6, 10, 11, 12}, 5.0)


def test_a_vehicle_already_streaming_is_left_at_its_rates():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2,
                       stream_config=PATIENT_STREAMS) as station, \
            QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.got_fix()
        sv.intervals_s["GLOBAL_POSITION_INT"] = 0.02  # 50 Hz, faster than we would ask
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: interval_requests(sv, "GPS_RAW_INT"), 5.0)
        assert interval_requests(sv, "GLOBAL_POSITION_INT") == []
        assert v.streams.status()["GLOBAL_POSITION_INT"].requests == 0


def test_streams_are_requested_again_after_a_reboot(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.got_fix()
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: v.telemetry.position is not None, 5.0)
        sv.reboot()  # every requested rate is gone; only heartbeats now
        assert wait_until(lambda: len(interval_requests(sv, "GLOBAL_POSITION_INT")) >= 2, 5.0)
        before = v.telemetry.position.received_s
        assert wait_until(lambda: v.telemetry.position.received_s > before, 3.0)


def test_streams_are_requested_again_when_a_lost_link_comes_back(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=12, vehicle_type=2) as sv:
        sv.state.got_fix()
        events = []
        station.add_listener(lambda e: events.append(e.kind))
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: v.telemetry.position is not None, 5.0)
        asked = len(interval_requests(sv, "GLOBAL_POSITION_INT"))
        sv.go_silent(True)
        assert wait_until(lambda: "lost" in events, 3.0)
        sv.reboot()  # it restarted while out of reach
        sv.go_silent(False)
        assert wait_until(lambda: "back" in events, 3.0)
        assert wait_until(lambda: len(interval_requests(sv, "GLOBAL_POSITION_INT")) > asked, 5.0)
        # PX4's estimator message: its request follows the position's, not with it (the
        # suite under load once looked between the two).
        assert wait_until(lambda: interval_requests(sv, "ESTIMATOR_STATUS"), 5.0)


def test_a_quiet_simulator_streams_what_the_station_asks_for_and_becomes_ready():
    from mavlink_io.sim import SimVehicle, SimVehicleConfig, TelemetryRates

    cfg = SimVehicleConfig(system_id=4, autopilot="ardupilot", home=(40.4547, -3.7503, 600.0),
                           telemetry=TelemetryRates.quiet())
    sim = SimVehicle(cfg).start()
    try:
        with GroundStation(sim.connection_string, heartbeat_period_s=0.2,
                           stream_config=QUICK_STREAMS) as gcs:
            v = gcs.wait_for_vehicle(4, timeout_s=5)
            r = v.wait_ready(10.0)
            assert r.ready and r.home_set and r.has_3d_fix
            p = v.telemetry.position
            assert (p.latitude_deg, p.longitude_deg) == pytest.approx((40.4547, -3.7503), abs=1e-4)
            assert v.streams.status()["GLOBAL_POSITION_INT"].requests >= 1
    finally:
        sim.close()


def test_a_rate_override_is_what_gets_asked_for():
    config = StreamConfig(first_request_after_s=0.2, rates_hz={"GLOBAL_POSITION_INT": 40.0})
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, stream_config=config) as gcs, \
            QuietAutopilot(gcs.links[0].local_port, autopilot=12, vehicle_type=2) as sv:
        gcs.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: interval_requests(sv, "GLOBAL_POSITION_INT"), 5.0)
        assert interval_requests(sv, "GLOBAL_POSITION_INT") == [25_000.0]
    with pytest.raises(ValueError, match="stream rate for VFR_HUD must be > 0 Hz"):
        StreamConfig(rates_hz={"VFR_HUD": 0.0})


def test_a_stream_that_stalls_is_asked_back_at_the_rate_it_had():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2,
                       stream_config=PATIENT_STREAMS) as station, \
            QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.got_fix()
        sv.intervals_s["GLOBAL_POSITION_INT"] = 0.04  # 25 Hz, unasked
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: 15 < (v.streams.status()["GLOBAL_POSITION_INT"].observed_hz
                                        or 0) < 35, 5.0)
        del sv.intervals_s["GLOBAL_POSITION_INT"]  # it stops
        assert wait_until(lambda: interval_requests(sv, "GLOBAL_POSITION_INT"), 5.0)
        asked_us = interval_requests(sv, "GLOBAL_POSITION_INT")[0]
        assert 30_000 <= asked_us <= 50_000  # about 25 Hz again, not our 5 Hz


def test_a_stream_flowing_well_below_the_wanted_rate_is_raised():
    # A stock ArduPlane streams its position group at 1 Hz unasked (SRn_POSITION); a run
    # that wants 20 Hz must ask, or its track has a point every 22 m.
    config = StreamConfig(first_request_after_s=0.2, stale_min_s=0.6, retry_s=0.3,
                          home_request_every_s=0.3, rates_hz={"GLOBAL_POSITION_INT": 20.0})
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2,
                       stream_config=config) as station, \
            QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=1) as sv:
        sv.state.got_fix()
        sv.intervals_s["GLOBAL_POSITION_INT"] = 0.25  # 4 Hz, a fifth of what we want
        station.wait_for_vehicle(1, timeout_s=3)
        assert wait_until(lambda: interval_requests(sv, "GLOBAL_POSITION_INT"), 8.0)
        assert interval_requests(sv, "GLOBAL_POSITION_INT")[0] == 50_000.0
