"""Typed telemetry from MAVSDK's telemetry server, and link health from sequence numbers."""

from __future__ import annotations

import socket

import pytest
from mavsdk.plugins.telemetry_server import telemetry_server as ts
from mavsdk_peers import MavsdkAutopilot

from mavlink_io.autopilots import autopilot_for
from mavlink_io.gcs import GroundStation
from mavlink_io.links import wait_until
from mavlink_io.telemetry import SequenceTracker, Telemetry
from mavlink_io.wire import MavCodec, build_message


@pytest.mark.interop
def test_position_home_attitude_battery_and_status_text_from_mavsdk():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.5) as gcs, \
            MavsdkAutopilot(gcs.links[0].local_port, system_id=4,
                            servers=("telemetry",)) as autopilot:
        v = gcs.wait_for_vehicle(4, timeout_s=5)
        server = autopilot.telemetry
        server.publish_position(ts.Position(-33.8688, 151.2093, 120.5, 30.25),
                                ts.VelocityNed(3.0, 4.0, -1.5), ts.Heading(271.5))
        server.publish_home(ts.Position(-33.87, 151.21, 90.0, 0.0))
        server.publish_battery(ts.Battery(15.2, 0.5))
        server.publish_attitude(ts.EulerAngle(10.0, -5.0, -135.0, 0), ts.AngularVelocityBody(0, 0, 0))
        server.publish_status_text(ts.StatusText(ts.StatusTextType.WARNING, "low battery soon"))
        t = v.telemetry
        assert t.wait_for(lambda t: None not in (t.position, t.home, t.battery, t.attitude)
                          and len(t.status_texts) > 0, timeout_s=3.0)
        p = t.position
        assert (p.latitude_deg, p.longitude_deg) == pytest.approx((-33.8688, 151.2093), abs=1e-7)
        assert p.altitude_amsl_m == pytest.approx(120.5, abs=1e-3)
        assert p.relative_altitude_m == pytest.approx(30.25, abs=1e-3)
        assert p.ground_speed_m_s == pytest.approx(5.0, abs=0.01)
        assert p.climb_rate_m_s == pytest.approx(1.5, abs=0.01)
        assert p.heading_deg == pytest.approx(271.5, abs=0.01)
        assert (t.home.latitude_deg, t.home.longitude_deg) == pytest.approx((-33.87, 151.21))
        assert t.battery.voltage_v == pytest.approx(15.2, abs=1e-3)
        assert t.battery.remaining_percent == pytest.approx(50.0)
        assert t.attitude.roll_deg == pytest.approx(10.0, abs=1e-4)
        assert t.attitude.heading_deg == pytest.approx(225.0, abs=1e-4)
        assert t.status_texts[-1].text == "low battery soon"
        assert t.status_texts[-1].severity == 4  # MAV_SEVERITY_WARNING
        health = t.link_health
        assert health.packets_received > 0 and health.packets_lost == 0
        assert health.heartbeat_age_s is not None and health.heartbeat_age_s < 1.5


def test_mission_progress_and_flight_state_with_ardupilot_numbering():
    t = Telemetry(autopilot_for(3))  # ArduPilot: vehicle seq 1 is the user's first item
    t.update(build_message("HEARTBEAT", type=2, autopilot=3, base_mode=128 | 1, custom_mode=3,
                           system_status=4, mavlink_version=3))
    assert (t.armed, t.mode) == (True, "AUTO")
    # total excludes the home slot (ArduPilot GCS_Common.cpp: send_mission_current)
    t.update(build_message("MISSION_CURRENT", seq=4, total=10, mission_state=3, mission_mode=1))
    t.update(build_message("MISSION_ITEM_REACHED", seq=3))
    mp = t.mission_progress
    assert (mp.current_index, mp.reached_index, mp.total_items, mp.finished) == (3, 2, 10, False)
    t.update(build_message("MISSION_ITEM_REACHED", seq=10))
    assert t.mission_progress.finished


def test_packet_loss_counted_from_sequence_gaps_on_a_real_link():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs:
        codec = MavCodec(3, 1)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        frames = [codec.encode(codec.build("HEARTBEAT", type=2, autopilot=12, base_mode=0,
                                           custom_mode=0, system_status=4, mavlink_version=3))
                  for _ in range(40)]
        for i, frame in enumerate(frames):
            if i % 4 != 3:  # drop every fourth frame: 10 of 40 lost (the last one too)
                sock.sendto(frame, ("127.0.0.1", gcs.links[0].local_port))
        v = gcs.wait_for_vehicle(3, timeout_s=3)
        assert wait_until(lambda: v.telemetry.link_health.packets_received == 30, 2.0)
        health = v.telemetry.link_health
        assert health.packets_lost == 9  # the final drop is not visible yet
        assert health.packet_loss_fraction == pytest.approx(9 / 39)
        sock.close()


def test_sequence_tracker_wraps_and_tells_reordering_from_loss():
    t = SequenceTracker()
    for seq in [250, 251, 253, 254, 255, 0, 1, 1, 0, 3]:
        t.observe(1, 1, seq)
    assert t.lost == 2 and t.out_of_order == 2 and t.received == 10
