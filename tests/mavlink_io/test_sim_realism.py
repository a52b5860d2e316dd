"""The simulator's flavours behave like the real autopilots, over loopback.

Each test names the firmware source the behaviour comes from; the simulator's modules
cite the same files.
"""

from __future__ import annotations

import math

import pytest
from test_sim_support import MiniGcs, quiet_config

from mavlink_io.sim import SimVehicle
from mavlink_io.types import MissionItem, MissionResult

NAN = math.nan
LAT, LON = 473977420, 85455940


def _items() -> list[MissionItem]:
    """Home slot, takeoff with a pitch, a waypoint with NaN yaw and a pass radius,
    a speed change and RTL in MAV_FRAME_MISSION (2), as ground stations send them."""
    return [
        MissionItem(0, 16, frame=0, latitude_e7=LAT, longitude_e7=LON),
        MissionItem(1, 22, frame=6, param1=15.0, param4=NAN, latitude_e7=LAT,
                    longitude_e7=LON, altitude_m=30.0),
        MissionItem(2, 16, frame=6, param1=2.0, param2=1.5, param3=4.0, param4=NAN,
                    latitude_e7=LAT + 900, longitude_e7=LON, altitude_m=30.004),
        MissionItem(3, 178, frame=2, param1=1.0, param2=8.0, param3=-1.0),
        MissionItem(4, 20, frame=2),
    ]


def test_arducopter_stores_what_ap_mission_keeps() -> None:
    # libraries/AP_Mission/AP_Mission.cpp: mavlink_int_to_mission_cmd /
    # mission_cmd_to_mavlink_int.
    with SimVehicle(quiet_config(autopilot="ardupilot")) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items()) == MissionResult.ACCEPTED
        got = gcs.download()
        assert got is not None and len(got) == 5
        takeoff, wp, speed, rtl = got[1:]
        assert (takeoff.frame, takeoff.param1, takeoff.param4) == (3, 15.0, 0.0)
        # Copter keeps only the delay (param1) of a waypoint; NaN yaw reads 0.
        assert (wp.frame, wp.param1, wp.param2, wp.param3, wp.param4) == (3, 2.0, 0.0, 0.0, 0.0)
        assert wp.z == pytest.approx(30.0)  # whole centimetres
        assert (speed.frame, speed.param1, speed.param2, speed.param3) == (0, 1.0, 8.0, -1.0)
        assert (rtl.frame, rtl.x, rtl.y, rtl.z) == (0, 0, 0, 0.0)
        assert sim.errors == []


def test_arduplane_keeps_a_waypoints_radii_not_its_delay() -> None:
    with SimVehicle(quiet_config(autopilot="ardupilot", vehicle_type=1)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items()) == MissionResult.ACCEPTED
        got = gcs.download()
        assert got is not None
        wp = got[2]
        assert (wp.param1, wp.param2, wp.param3) == (0.0, 1.0, 4.0)  # bytes: 1.5 -> 1


def test_ardupilot_refuses_nan_where_sanity_check_params_does() -> None:
    # AP_Mission::sanity_check_params: NaN only in param4 of WAYPOINT/TAKEOFF/LAND/...
    bad = _items()[:3] + [MissionItem(3, 178, frame=2, param1=1.0, param2=8.0, param3=NAN)]
    with SimVehicle(quiet_config(autopilot="ardupilot")) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(bad) == MissionResult.INVALID_PARAM3


def test_px4_keeps_nan_and_frames_but_drops_waypoint_param3_and_takeoff_pitch() -> None:
    # src/modules/mavlink/mavlink_mission.cpp: format_mavlink_mission_item.
    with SimVehicle(quiet_config(autopilot="px4")) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items()[1:]) == MissionResult.ACCEPTED
        got = gcs.download()
        assert got is not None and len(got) == 4
        takeoff, wp, speed, rtl = got
        assert takeoff.param1 == 0.0 and math.isnan(takeoff.param4) and takeoff.frame == 6
        assert (wp.param1, wp.param2, wp.param3) == (2.0, 1.5, 0.0) and math.isnan(wp.param4)
        assert (speed.frame, rtl.frame) == (2, 2)


def test_ardupilot_home_is_item_zero_even_without_a_mission() -> None:
    with SimVehicle(quiet_config(autopilot="ardupilot")) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        got = gcs.download()
        assert got is not None and len(got) == 1
        assert (got[0].seq, got[0].command, got[0].x, got[0].y) == (0, 16, LAT, LON)


def test_ardupilot_says_how_many_items_fit() -> None:
    # GCS_MAVLink/MissionItemProtocol.cpp: handle_mission_count answers NO_SPACE with a
    # text; there is no refusal for a time after boot in that code.
    from mavlink_io.sim import MissionServerSettings
    settings = MissionServerSettings(mission_capacity=10, nack_out_of_sequence=True)
    with SimVehicle(quiet_config(autopilot="ardupilot", mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=11, mission_type=0)
        ack = gcs.recv("MISSION_ACK")
        assert ack is not None and ack.type == MissionResult.NO_SPACE
        text = gcs.recv("STATUSTEXT", where=lambda m: "items are supported" in m.text)
        assert text is not None and text.text == "Only 10 items are supported"
