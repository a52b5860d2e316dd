"""The simulator's flavours behave like the real autopilots, over loopback.

Each test names the firmware source the behaviour comes from; the simulator's modules
cite the same files.
"""

from __future__ import annotations

import math
import struct
import time

import pytest
from test_sim_support import MiniGcs, quiet_config

from mavlink_io.sim import SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.types import MissionItem, MissionResult, MissionType
from mavlink_io.wire import SigningConfig, const

NAN = math.nan
LAT, LON = 473977420, 85455940
PREARM = const("MAV_SYS_STATUS_PREARM_CHECK")
GEOFENCE = const("MAV_SYS_STATUS_GEOFENCE")
GPS_BIT = const("MAV_SYS_STATUS_SENSOR_GPS")
AHRS = const("MAV_SYS_STATUS_AHRS")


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


# --- streams -------------------------------------------------------------------------

def _stock(autopilot: str = "ardupilot", **changes: object) -> SimVehicleConfig:
    """A vehicle as the firmware ships: stock streams, stock parameters."""
    changes.setdefault("gps_fix_after_s", 0.0)
    return SimVehicleConfig(autopilot=autopilot, **changes)  # type: ignore[arg-type]


def _types_within(gcs: MiniGcs, seconds: float) -> set[str]:
    """Message types heard in the next ``seconds`` (enough for several 1 Hz heartbeats)."""
    gcs.drain()
    end = time.monotonic() + seconds
    seen: set[str] = set()
    while time.monotonic() < end:
        m = gcs.recv(("HEARTBEAT", "GLOBAL_POSITION_INT", "ATTITUDE", "SYS_STATUS",
                      "VFR_HUD", "GPS_RAW_INT", "BATTERY_STATUS", "MISSION_CURRENT",
                      "EKF_STATUS_REPORT", "ESTIMATOR_STATUS", "EXTENDED_SYS_STATE",
                      "HOME_POSITION"), timeout_s=0.1)
        if m is not None:
            seen.add(m.get_type())
    return seen


def _median_period_ms(gcs: MiniGcs, name: str, samples: int) -> float:
    """The median gap between ``name`` messages, by the vehicle's own boot clock."""
    gcs.drain()
    stamps = []
    while len(stamps) < samples:
        m = gcs.recv(name, timeout_s=5.0)
        assert m is not None, f"no {name}"
        stamps.append(m.time_boot_ms)
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False))
    return gaps[len(gaps) // 2]


@pytest.mark.slow
def test_stock_arducopter_sends_only_heartbeats_until_asked() -> None:
    # GCS_MAVLink_Parameters.cpp: every SRn_ rate defaults to 0 on Copter.
    with SimVehicle(_stock()) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.wait_heartbeat() is not None
        assert _types_within(gcs, 1.5) == {"HEARTBEAT"}
        # REQUEST_DATA_STREAM POSITION (6) at 10 Hz: GLOBAL_POSITION_INT only.
        gcs.send("REQUEST_DATA_STREAM", target_system=1, target_component=1,
                 req_stream_id=6, req_message_rate=10, start_stop=1)
        assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 8) == pytest.approx(100, abs=30)
        # EXTENDED_STATUS (2): SYS_STATUS, GPS_RAW_INT and MISSION_CURRENT together.
        gcs.send("REQUEST_DATA_STREAM", target_system=1, target_component=1,
                 req_stream_id=2, req_message_rate=2, start_stop=1)
        for name in ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT"):
            assert gcs.recv(name, timeout_s=3.0) is not None
        # ... and stopped again.
        gcs.send("REQUEST_DATA_STREAM", target_system=1, target_component=1,
                 req_stream_id=6, req_message_rate=0, start_stop=0)
        time.sleep(0.3)
        assert "GLOBAL_POSITION_INT" not in _types_within(gcs, 1.0)
        assert sim.errors == []


def test_set_message_interval_sets_the_rate_and_request_message_answers_once() -> None:
    with SimVehicle(_stock()) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.command(511, 33.0, 50_000.0) == 0  # GLOBAL_POSITION_INT every 50 ms
        assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 10) == pytest.approx(50, abs=20)
        assert gcs.command(511, 33.0, 250_000.0) == 0
        assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 5) == pytest.approx(250, abs=60)
        assert gcs.command(512, 148.0) == 0  # REQUEST_MESSAGE AUTOPILOT_VERSION
        assert gcs.recv("AUTOPILOT_VERSION") is not None
        assert gcs.command(512, 242.0) == 0  # HOME_POSITION
        assert gcs.recv("HOME_POSITION") is not None


@pytest.mark.slow
def test_stock_arduplane_streams_its_groups_at_one_hertz() -> None:
    with SimVehicle(_stock(vehicle_type=1)) as plane, MiniGcs(plane.connection_string) as gcs:
        assert {"GLOBAL_POSITION_INT", "SYS_STATUS", "ATTITUDE", "VFR_HUD",
                "EKF_STATUS_REPORT"} <= _types_within(gcs, 1.2)
        assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 3) == pytest.approx(1000, abs=200)


@pytest.mark.slow
def test_stock_px4_streams_its_normal_mode_table() -> None:
    with SimVehicle(_stock("px4")) as px4, MiniGcs(px4.connection_string) as gcs:
        seen = _types_within(gcs, 2.2)  # 0.5 Hz streams among them
        assert {"GLOBAL_POSITION_INT", "SYS_STATUS", "ESTIMATOR_STATUS", "HOME_POSITION",
                "EXTENDED_SYS_STATE"} <= seen
        assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 6) == pytest.approx(200, abs=50)
        # PX4 has no REQUEST_DATA_STREAM: the request changes nothing.
        gcs.send("REQUEST_DATA_STREAM", target_system=1, target_component=1,
                 req_stream_id=6, req_message_rate=0, start_stop=0)
        assert "GLOBAL_POSITION_INT" in _types_within(gcs, 1.0)


# --- before the fix --------------------------------------------------------------------

@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_zeros_no_fix_and_no_home_until_the_gps_has_its_fix(autopilot: str) -> None:
    rates = TelemetryRates.quiet().with_changes(
        global_position_int_hz=10.0, gps_raw_int_hz=10.0, sys_status_hz=10.0,
        ekf_status_report_hz=10.0 if autopilot == "ardupilot" else 0.0,
        estimator_status_hz=10.0 if autopilot == "px4" else 0.0, home_position_hz=10.0)
    estimator = "EKF_STATUS_REPORT" if autopilot == "ardupilot" else "ESTIMATOR_STATUS"
    config = SimVehicleConfig(autopilot=autopilot, telemetry=rates, gps_fix_after_s=1.5)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        pos = gcs.recv("GLOBAL_POSITION_INT")
        gps = gcs.recv("GPS_RAW_INT")
        status = gcs.recv("SYS_STATUS")
        flags = gcs.recv(estimator)
        assert pos is not None and (pos.lat, pos.lon) == (0, 0)
        assert gps is not None and gps.fix_type < 3 and (gps.lat, gps.lon) == (0, 0)
        assert status is not None
        assert not status.onboard_control_sensors_health & PREARM
        assert not status.onboard_control_sensors_health & GPS_BIT
        assert flags is not None and not flags.flags & 0x10  # no absolute horizontal position
        # GET_HOME_POSITION: ArduPilot FAILED (no home yet); PX4 accepts, sends nothing.
        assert gcs.command(410, 0.0) == (4 if autopilot == "ardupilot" else 0)
        assert "HOME_POSITION" not in {m.get_type() for m in gcs.history}
        # The fix comes: HOME_POSITION is sent, positions are real, health is good.
        home = gcs.recv("HOME_POSITION", timeout_s=5.0)
        assert home is not None and home.latitude == LAT
        fixed = gcs.recv("GLOBAL_POSITION_INT", where=lambda m: m.lat != 0)
        assert fixed is not None and fixed.lat == LAT
        assert gcs.recv("GPS_RAW_INT", where=lambda m: m.fix_type == 3) is not None
        ready = gcs.recv("SYS_STATUS", where=lambda m: m.onboard_control_sensors_health & PREARM)
        assert ready is not None and ready.onboard_control_sensors_health & GPS_BIT
        # Healthy; PX4 adds CONST_POS_MODE (0x80) while at rest (ekf_helper.cpp).
        healthy = 0x33F | (0x80 if autopilot == "px4" else 0)
        assert gcs.recv(estimator, where=lambda m: m.flags == healthy) is not None
        assert sim.errors == []


# --- arming ------------------------------------------------------------------------------

def _set_mode(gcs: MiniGcs, sim: SimVehicle, name: str) -> int | None:
    cmd = sim.autopilot.set_mode_command(name, sim.config.vehicle_type)
    return gcs.command(176, cmd.param1, cmd.param2, cmd.param3)


def test_arducopter_refuses_to_arm_in_auto_unless_auto_options_allows_it() -> None:
    # ArduCopter/mode_auto.cpp: ModeAuto::allows_arming; AP_Arming_Copter.cpp: arm_checks.
    with SimVehicle(_stock(telemetry=TelemetryRates.quiet())) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items()) == MissionResult.ACCEPTED
        assert _set_mode(gcs, sim, "AUTO") == 0
        assert gcs.command(400, 1.0) == 4  # MAV_RESULT_FAILED
        text = gcs.recv("STATUSTEXT", where=lambda m: m.text.startswith("Arm:"))
        assert text is not None and text.text == "Arm: AUTO mode not armable"
        assert text.severity == 2  # CRITICAL
        assert not sim.state.armed
        # PARAM_SET AUTO_OPTIONS = 1 (bit 0: allow arming) takes effect at once.
        gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=b"AUTO_OPTIONS",
                 param_value=1.0, param_type=6)
        echo = gcs.recv("PARAM_VALUE", where=lambda m: m.param_id == "AUTO_OPTIONS")
        assert echo is not None and echo.param_value == 1.0
        assert gcs.command(400, 1.0) == 0
        assert sim.state.armed


def test_arducopter_refuses_to_arm_before_the_fix_with_a_prearm_text() -> None:
    config = SimVehicleConfig(telemetry=TelemetryRates.quiet(), gps_fix_after_s=30.0)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.command(400, 1.0) == 4
        text = gcs.recv("STATUSTEXT", where=lambda m: m.text.startswith("PreArm:"))
        assert text is not None and text.text == "PreArm: GPS 1: Bad fix"


def test_px4_rejects_arming_temporarily_until_ready_then_arms_in_mission() -> None:
    # src/modules/commander/Commander.cpp: a denied arm is TEMPORARILY_REJECTED.
    config = SimVehicleConfig(autopilot="px4", telemetry=TelemetryRates.quiet(),
                              gps_fix_after_s=1.5)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.command(400, 1.0) == 1  # MAV_RESULT_TEMPORARILY_REJECTED
        assert gcs.recv("STATUSTEXT", where=lambda m: m.text.startswith("Arming denied")) \
            is not None
        assert gcs.upload(_items()[1:]) == MissionResult.ACCEPTED
        deadline = time.monotonic() + 10.0
        result = None
        while time.monotonic() < deadline:  # what a client does: retry until a deadline
            result = gcs.command(400, 1.0)
            if result != 1:
                break
            time.sleep(0.2)
        assert result == 0
        assert _set_mode(gcs, sim, "MISSION") == 0


def test_arduplane_arms_in_auto() -> None:
    # ArduPlane/mode.cpp: Mode::_pre_arm_checks refuses only on a quadplane.
    with SimVehicle(_stock(vehicle_type=1, telemetry=TelemetryRates.quiet())) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items()) == MissionResult.ACCEPTED
        assert _set_mode(gcs, sim, "AUTO") == 0
        assert gcs.command(400, 1.0) == 0


# --- parameters ----------------------------------------------------------------------------

def test_param_list_read_and_set_on_arducopter() -> None:
    with SimVehicle(_stock(telemetry=TelemetryRates.quiet())) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        gcs.send("PARAM_REQUEST_LIST", target_system=1, target_component=1)
        values = {}
        while (m := gcs.recv("PARAM_VALUE", timeout_s=1.0)) is not None:
            values[m.param_id] = m
        assert len(values) == next(iter(values.values())).param_count
        assert sorted(m.param_index for m in values.values()) == list(range(len(values)))
        assert values["WPNAV_SPEED"].param_value == 1000.0  # cm/s, stock
        assert values["WPNAV_SPEED"].param_type == 9  # REAL32
        assert values["AUTO_OPTIONS"].param_value == 0.0 and values["AUTO_OPTIONS"].param_type == 6
        assert values["RTL_ALT"].param_value == 1500.0
        assert values["WP_YAW_BEHAVIOR"].param_value == 2.0
        # Read by index and by name.
        index = values["WPNAV_RADIUS"].param_index
        gcs.send("PARAM_REQUEST_READ", target_system=1, target_component=1, param_id=b"",
                 param_index=index)
        by_index = gcs.recv("PARAM_VALUE")
        assert by_index is not None and by_index.param_id == "WPNAV_RADIUS"
        assert by_index.param_value == 200.0
        # Set: the cruise speed changes; an unknown name gets no answer.
        gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=b"WPNAV_SPEED",
                 param_value=550.0, param_type=9)
        echo = gcs.recv("PARAM_VALUE", where=lambda m: m.param_id == "WPNAV_SPEED")
        assert echo is not None and echo.param_value == 550.0
        assert sim.state.cruise_speed_m_s == pytest.approx(5.5)
        gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=b"NO_SUCH",
                 param_value=1.0, param_type=9)
        assert gcs.recv("PARAM_VALUE", timeout_s=0.5) is None


def test_px4_params_are_bytewise_and_plane_params_are_the_plane_stock() -> None:
    with SimVehicle(_stock("px4", telemetry=TelemetryRates.quiet())) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        gcs.send("PARAM_REQUEST_READ", target_system=1, target_component=1,
                 param_id=b"NAV_DLL_ACT", param_index=-1)
        m = gcs.recv("PARAM_VALUE")
        assert m is not None and m.param_type == 6
        gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=b"NAV_DLL_ACT",
                 param_value=struct.unpack("<f", struct.pack("<i", 2))[0], param_type=6)
        echo = gcs.recv("PARAM_VALUE", where=lambda m: m.param_id == "NAV_DLL_ACT")
        assert echo is not None
        assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 2
        assert sim.params.value("NAV_DLL_ACT") == 2.0
        assert sim.params.value("NAV_ACC_RAD") == 10.0 and sim.params.value("MIS_TAKEOFF_ALT") == 10.0
    plane = SimVehicle(_stock(vehicle_type=1))
    assert plane.params.value("WP_RADIUS") == 90.0
    assert plane.params.value("WP_LOITER_RAD") == 60.0
    assert "AUTO_OPTIONS" not in plane.params.names()


def test_unknown_parameter_override_is_a_one_line_error() -> None:
    with pytest.raises(ValueError, match="has no parameter 'WPNAV_SPEEED'") as info:
        SimVehicleConfig(parameters=(("WPNAV_SPEEED", 5.0),))
    assert "\n" not in str(info.value)
    assert SimVehicle(SimVehicleConfig(parameters=(("AUTO_OPTIONS", 1.0),))).params.value(
        "AUTO_OPTIONS") == 1.0


# --- health ------------------------------------------------------------------------------

def test_sys_status_geofence_bits_are_ardupilots() -> None:
    # AC_Fence.cpp: Copter's stock FENCE_TYPE (circle, ceiling) is always present,
    # enabled only with FENCE_ENABLE; healthy unless breached.
    rates = TelemetryRates.quiet().with_changes(sys_status_hz=10.0)
    with SimVehicle(_stock(telemetry=rates)) as sim, MiniGcs(sim.connection_string) as gcs:
        status = gcs.recv("SYS_STATUS")
        assert status is not None
        assert status.onboard_control_sensors_present & GEOFENCE
        assert not status.onboard_control_sensors_enabled & GEOFENCE
        assert status.onboard_control_sensors_health & GEOFENCE  # healthy: no breach
        assert status.onboard_control_sensors_health & PREARM
        assert status.onboard_control_sensors_health & AHRS
        gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=b"FENCE_ENABLE",
                 param_value=1.0, param_type=2)
        enabled = gcs.recv("SYS_STATUS", where=lambda m: m.onboard_control_sensors_enabled
                           & GEOFENCE)
        assert enabled is not None and enabled.onboard_control_sensors_health & GEOFENCE
    # Plane's stock FENCE_TYPE is the polygon: present only once one is loaded.
    with SimVehicle(_stock(vehicle_type=1, telemetry=rates)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        status = gcs.recv("SYS_STATUS")
        assert status is not None and not status.onboard_control_sensors_present & GEOFENCE
        fence = [MissionItem(i, 5001, frame=0, param1=3, latitude_e7=LAT + d[0],
                             longitude_e7=LON + d[1], mission_type=MissionType.FENCE)
                 for i, d in enumerate([(0, 0), (900, 0), (0, 900)])]
        assert gcs.upload(fence, mission_type=1) == MissionResult.ACCEPTED
        loaded = gcs.recv("SYS_STATUS", where=lambda m: m.onboard_control_sensors_present
                          & GEOFENCE)
        assert loaded is not None and not loaded.onboard_control_sensors_enabled & GEOFENCE
        assert loaded.onboard_control_sensors_health & GEOFENCE


# --- signing -------------------------------------------------------------------------------

def test_setup_signing_provisions_a_key_and_all_zero_clears_it() -> None:
    # libraries/GCS_MAVLink/GCS_Signing.cpp: handle_setup_signing, load_signing_key.
    key = bytes(range(1, 33))

    def signing_is(detail: str) -> bool:
        return any(e.kind == "signing" and e.detail == detail for e in sim.events())

    with SimVehicle(_stock(telemetry=TelemetryRates.quiet())) as sim:
        with MiniGcs(sim.connection_string) as plain:
            assert plain.wait_heartbeat() is not None
            plain.send("SETUP_SIGNING", target_system=1, target_component=1,
                       initial_timestamp=1, secret_key=list(key))
            assert sim.wait_for(lambda _s: signing_is("required"), 3.0)
            assert plain.command(512, 148.0, timeout_s=1.0) is None  # unsigned: dropped
        signed = SigningConfig(secret_key=key, link_id=1)
        with MiniGcs(sim.connection_string, signing=signed) as gcs:
            assert gcs.command(512, 148.0) == 0  # signed: answered
            assert gcs.raw and all(frame[2] & 0x01 for frame in gcs.raw)  # it signs too
            gcs.send("SETUP_SIGNING", target_system=1, target_component=1,
                     initial_timestamp=0, secret_key=[0] * 32)
            assert sim.wait_for(lambda _s: signing_is("off"), 3.0)
        with MiniGcs(sim.connection_string) as plain_again:
            # Heard first, as the first client was (under a loaded CI the 2 s command
            # timeout ran out while the new link came up).
            assert plain_again.wait_heartbeat() is not None
            assert plain_again.command(512, 148.0, timeout_s=3.0) == 0


def test_setup_signing_is_refused_while_armed() -> None:
    with SimVehicle(_stock(telemetry=TelemetryRates.quiet())) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.command(400, 1.0) == 0
        gcs.send("SETUP_SIGNING", target_system=1, target_component=1, initial_timestamp=1,
                 secret_key=list(range(32)))
        text = gcs.recv("STATUSTEXT", where=lambda m: "signing" in m.text)
        assert text is not None and text.text == "ERROR: Won't setup signing when armed"
        assert gcs.command(512, 148.0) == 0  # still unsigned


# --- stall ---------------------------------------------------------------------------------

def test_stall_fault_keeps_the_item_current_while_the_vehicle_flies_away() -> None:
    from test_sim_support import start_mission, survey_items

    from mavlink_io.sim.geo import offset_m

    config = quiet_config(autopilot="px4", time_scale=30.0)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        items = survey_items(20, sim.config.home)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        sim.faults.stall_after_item = 4  # set while it runs
        start_mission(gcs, sim)
        assert sim.wait_for(lambda s: s.mission_seq == 5, 10.0)
        target = items[5]

        def distance_m(s: object) -> float:
            return math.hypot(*offset_m(s.latitude_deg, s.longitude_deg,  # type: ignore[attr-defined]
                                        target.latitude_e7 * 1e-7, target.longitude_e7 * 1e-7))

        # It flies on along its heading (here straight over item 5, as PX4 passed its
        # item 2.3 m away) and away from it, the item still current.
        assert sim.wait_for(lambda s: distance_m(s) > 200, 15.0)
        state = sim.state
        assert state.mission_seq == 5 and state.mode == "MISSION" and state.armed
        current = gcs.recv("MISSION_CURRENT", where=lambda m: m.seq == 5)
        assert current is not None
        assert 5 not in [int(e.detail) for e in sim.events() if e.kind == "reached"]
        assert not [m for m in gcs.history
                    if m.get_type() == "MISSION_ITEM_REACHED" and m.seq >= 5]
        assert sim.faults.stall_after_item is None  # one-shot
        # Hold, then RTL: the vehicle obeys and comes home.
        assert _set_mode(gcs, sim, "LOITER") == 0
        assert _set_mode(gcs, sim, "RTL") == 0
        assert sim.wait_for(lambda s: not s.armed, 20.0)
        assert sim.errors == []


# --- the command line ----------------------------------------------------------------------

def test_command_line_vehicle_is_stock_with_parameters_changed_by_name() -> None:
    from mavlink_io.sim.process import SimFleetProcess

    fleet = SimFleetProcess(1, extra_args=["--param", "AUTO_OPTIONS=1", "--gps-fix-after-s", "0"])
    with fleet, MiniGcs(fleet.connection_strings[1]) as gcs:
        assert gcs.wait_heartbeat() is not None
        gcs.send("PARAM_REQUEST_READ", target_system=1, target_component=1,
                 param_id=b"AUTO_OPTIONS", param_index=-1)
        value = gcs.recv("PARAM_VALUE")
        assert value is not None and value.param_value == 1.0
        assert "GLOBAL_POSITION_INT" not in {m.get_type() for m in gcs.history}


@pytest.mark.parametrize("autopilot, answer", [("ardupilot", MissionResult.ERROR),
                                               ("px4", MissionResult.ACCEPTED)])
def test_a_repeated_last_item_after_the_upload(autopilot: str, answer: MissionResult) -> None:
    # ArduPilot GCS_Common.cpp handle_mission_item: no upload in progress -> ERROR;
    # PX4 mavlink_mission.cpp answers the repeat with the final ACK again.
    items = _items() if autopilot == "ardupilot" else _items()[1:]
    with SimVehicle(quiet_config(autopilot=autopilot)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(items) == MissionResult.ACCEPTED
        last = items[-1]
        gcs.send("MISSION_ITEM_INT", target_system=1, target_component=1, seq=len(items) - 1,
                 frame=last.frame, command=last.command, current=0, autocontinue=1,
                 param1=last.param1, param2=last.param2, param3=last.param3,
                 param4=last.param4, x=0, y=0, z=0.0, mission_type=0)
        ack = gcs.recv("MISSION_ACK")
        assert ack is not None and ack.type == answer


@pytest.mark.parametrize("autopilot, mode, answer", [("ardupilot", "AUTO", 4),
                                                     ("ardupilot", "GUIDED", 4),
                                                     ("px4", "MISSION", 1)])
def test_modes_that_need_a_position_are_refused_before_the_fix(autopilot: str, mode: str,
                                                               answer: int) -> None:
    # ArduCopter/mode.cpp: Copter::set_mode "requires position"; PX4 Commander.cpp.
    config = SimVehicleConfig(autopilot=autopilot, telemetry=TelemetryRates.quiet(),
                              gps_fix_after_s=30.0)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_items() if autopilot == "ardupilot" else _items()[1:]) == 0
        assert _set_mode(gcs, sim, mode) == answer
        assert sim.state.mode != mode
        if autopilot == "ardupilot":
            text = gcs.recv("STATUSTEXT", where=lambda m: m.text.startswith("Mode change"))
            assert text is not None and text.text == f"Mode change to {mode} failed: requires position"
        stabilize = "STABILIZE" if autopilot == "ardupilot" else "STABILIZED"
        if stabilize in sim.autopilot.mode_names(2):
            assert _set_mode(gcs, sim, stabilize) == 0  # no position needed


@pytest.mark.slow
@pytest.mark.parametrize("vehicle_type, kept", [(2, False), (1, True)])
def test_requested_streams_after_a_reboot(vehicle_type: int, kept: bool) -> None:
    # ArduPlane saves REQUEST_DATA_STREAM rates (GCS_MAVLink_Plane.h: persist_streamrates);
    # ArduCopter starts over with its stock rates, so a client must ask again.
    with SimVehicle(_stock(vehicle_type=vehicle_type)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        gcs.send("REQUEST_DATA_STREAM", target_system=1, target_component=1,
                 req_stream_id=6, req_message_rate=10, start_stop=1)
        assert gcs.recv("GLOBAL_POSITION_INT", timeout_s=3.0) is not None
        sim.faults.reboot(down_s=0.3)
        assert sim.wait_for(lambda s: s.rebooting, 3.0)
        assert sim.wait_for(lambda s: not s.rebooting, 3.0)
        assert gcs.wait_heartbeat(timeout_s=3.0) is not None
        if kept:
            assert _median_period_ms(gcs, "GLOBAL_POSITION_INT", 5) == pytest.approx(100, abs=30)
        else:
            gcs.drain()
            assert gcs.recv("GLOBAL_POSITION_INT", timeout_s=1.2) is None


def test_arducopter_keeps_camera_distance_and_trigger_only() -> None:
    cam = MissionItem(1, 206, frame=2, param1=12.5, param2=3.0, param3=1.0, param4=7.0)
    with SimVehicle(quiet_config(autopilot="ardupilot")) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload([_items()[0], cam]) == MissionResult.ACCEPTED
        got = gcs.download()
        assert got is not None
        assert (got[1].frame, got[1].param1, got[1].param2, got[1].param3, got[1].param4) == (
            0, 12.5, 0.0, 1.0, 0.0)


@pytest.mark.parametrize("autopilot, answer, text", [
    ("px4", 1, "Arming denied: Resolve system health failures first"),
    ("ardupilot", 4, "PreArm: Need Position Estimate")])
def test_arming_waits_for_the_estimator_after_the_fix(autopilot: str, answer: int,
                                                      text: str) -> None:
    rates = TelemetryRates.quiet().with_changes(global_position_int_hz=10.0, sys_status_hz=10.0)
    config = SimVehicleConfig(autopilot=autopilot, telemetry=rates, gps_fix_after_s=0.0,
                              arming_delay_after_fix_s=1.5)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        pos = gcs.recv("GLOBAL_POSITION_INT")
        assert pos is not None and pos.lat == LAT  # the fix is there...
        assert gcs.command(400, 1.0) == answer  # ... the estimator is not yet
        said = gcs.recv("STATUSTEXT", where=lambda m: text.startswith(m.text))  # 50 chars
        assert said is not None
        ready = gcs.recv("SYS_STATUS", timeout_s=5.0,
                         where=lambda m: m.onboard_control_sensors_health & PREARM)
        assert ready is not None
        assert gcs.command(400, 1.0) == 0  # PREARM_CHECK healthy: it arms
