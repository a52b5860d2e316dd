"""Ground station: heartbeat out, discovery by heartbeat, demultiplexing, lost and back."""

from __future__ import annotations

import socket
import time

import pytest
from mavsdk_peers import MavsdkAutopilot
from mavsdk_test_items import three_items
from scripted_vehicle import ScriptedVehicle

from mavlink_io.gcs import GroundStation, VehicleNotFoundError
from mavlink_io.links import open_link, wait_until
from mavlink_io.wire import MavCodec


def test_heartbeat_goes_out_at_the_configured_rate_as_a_gcs():
    vehicle_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle_sock.bind(("127.0.0.1", 0))
    vehicle_sock.settimeout(0.5)
    codec = MavCodec(1, 1)
    port = vehicle_sock.getsockname()[1]
    with GroundStation(f"udpout:127.0.0.1:{port}", heartbeat_period_s=0.1):
        t0 = time.monotonic()
        beats = []
        while time.monotonic() - t0 < 1.0:
            data, _ = vehicle_sock.recvfrom(2048)
            beats += [m for m in codec.decode_datagram(data) if m.get_type() == "HEARTBEAT"]
    vehicle_sock.close()
    assert 8 <= len(beats) <= 12
    assert {(m.type, m.autopilot, m.get_srcSystem(), m.get_srcComponent()) for m in beats} == \
        {(6, 8, 255, 190)}  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
    assert all(bytes(m.get_msgbuf())[0] == 0xFD for m in beats)  # MAVLink 2 frames


def test_discovery_reports_ids_autopilot_and_type_and_ignores_other_gcs():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs:
        port = gcs.links[0].local_port
        events = []
        gcs.add_listener(events.append)
        other_gcs = open_link(f"udpout:127.0.0.1:{port}", system_id=254, component_id=190)
        other_gcs.send(other_gcs.codec.build("HEARTBEAT", type=6, autopilot=8, base_mode=0,
                                             custom_mode=0, system_status=4, mavlink_version=3))
        with ScriptedVehicle(port, system_id=42, autopilot=3, vehicle_type=1):
            v = gcs.wait_for_vehicle(42, timeout_s=3)
            assert (v.system_id, v.component_id, v.mav_autopilot, v.vehicle_type) == (42, 1, 3, 1)
            assert v.autopilot.name == "ardupilot"
            assert list(gcs.vehicles) == [42]  # the other ground station is no vehicle
            assert [(e.kind, e.vehicle.system_id) for e in events] == [("discovered", 42)]
        other_gcs.close()
        with pytest.raises(VehicleNotFoundError, match="no vehicle with system id 7"):
            gcs.vehicle(7)


def test_several_vehicles_on_one_link_are_demultiplexed_by_system_id():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs:
        port = gcs.links[0].local_port
        with MavsdkAutopilot(port, system_id=11) as a, MavsdkAutopilot(port, system_id=12) as b:
            v11, v12 = gcs.wait_for_vehicles(2, timeout_s=5)
            assert (v11.system_id, v12.system_id) == (11, 12)
            v11.mission.upload(three_items(1.0), verify=False)
            v12.mission.upload(three_items(2.0), verify=False)
            (_, got_a), = a.wait_received(1)
            (_, got_b), = b.wait_received(1)
            assert [i.z for i in got_a] == [1.0] * 3 and [i.z for i in got_b] == [2.0] * 3


def test_one_link_per_vehicle():
    with GroundStation(["udpin:127.0.0.1:0", "udpin:127.0.0.1:0"], heartbeat_period_s=0.2) as gcs:
        p1, p2 = (link.local_port for link in gcs.links)
        with ScriptedVehicle(p1, system_id=1) as s1, ScriptedVehicle(p2, system_id=2) as s2:
            v1, v2 = gcs.wait_for_vehicles(2, timeout_s=3)
            assert v1.link is gcs.links[0] and v2.link is gcs.links[1]
            assert v1.mission.upload(three_items(5.0)).verified
            assert v2.mission.upload(three_items(6.0)).verified
            assert [i.altitude_m for i in s1.lists[0]] == [5.0] * 3
            assert [i.altitude_m for i in s2.lists[0]] == [6.0] * 3


def test_vehicle_lost_after_silence_and_back_when_it_speaks():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, lost_after_s=1.6) as gcs:
        events = []
        gcs.add_listener(lambda e: events.append((e.kind, e.vehicle.system_id)))
        with MavsdkAutopilot(gcs.links[0].local_port, system_id=5) as autopilot:
            v = gcs.wait_for_vehicle(5, timeout_s=5)
            assert not v.lost
            autopilot.disconnect()
            assert wait_until(lambda: v.lost, 3.0)
            assert v.telemetry.link_health.heartbeat_age_s > 1.6
            autopilot.reconnect()
            assert wait_until(lambda: not v.lost, 3.0)
            assert events == [("discovered", 5), ("lost", 5), ("back", 5)]
            assert v.telemetry.link_health.heartbeat_age_s < 1.6


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="heartbeat_period_s must be > 0"):
        GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0)
    with pytest.raises(ValueError, match="bad connection string"):
        GroundStation(["udpin:127.0.0.1:0", "udpin:nowhere"])


def test_closing_the_station_leaves_no_threads_or_sockets():
    import threading

    before = {t.ident for t in threading.enumerate()}
    with GroundStation(["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"], heartbeat_period_s=0.1,
                       route_between_links=True) as gcs:
        with ScriptedVehicle(gcs.links[0].local_port) as sv:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=3)
            assert vehicle.mission.upload(three_items(1.0)).verified
        links = list(gcs.links)
    assert all(link.closed for link in links)
    assert {t.ident for t in threading.enumerate()} <= before
    assert sv.sock.fileno() == -1
