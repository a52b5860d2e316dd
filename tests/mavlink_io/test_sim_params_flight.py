"""The simulated vehicle flies its parameter table: stock values, seeds from the config,
and a PARAM_SET over MAVLink that changes the flight while it runs."""

from __future__ import annotations

import math

import pytest
from test_sim_support import MiniGcs, quiet_config, start_mission

from mavlink_io.sim import SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.sim.geo import offset_m
from mavlink_io.sim.kinematics import FixedWingFlight, MultirotorFlight
from mavlink_io.types import MissionItem, MissionType
from mavlink_io.wire import Message

REAL32 = 9
INT16 = 4


def test_stock_tables_give_the_stock_flight_models() -> None:
    """The numbers the firmware ships (AC_WPNav.cpp, ArduCopter/Parameters.cpp,
    multicopter_autonomous_params.c, ArduPlane/config.h, AP_L1_Control.cpp, AP_TECS.cpp)."""
    copter = SimVehicleConfig().vehicle_params()
    assert copter.flight == MultirotorFlight(
        accel_m_s2=2.5, jerk_m_s3=1.0, corner_accel_m_s2=5.0, waypoint_radius_m=2.0,
        accepts_at_radius=False, land_speed_m_s=0.5, land_slow_below_m=10.0, rtl_loiter_s=5.0)
    assert (copter.climb_rate_m_s, copter.descent_rate_m_s) == (2.5, 1.5)  # WPNAV_SPEED_UP/DN
    px4 = SimVehicleConfig(autopilot="px4").vehicle_params()
    assert px4.flight == MultirotorFlight(
        accel_m_s2=3.0, jerk_m_s3=4.0, corner_accel_m_s2=1.5, waypoint_radius_m=10.0,
        accepts_at_radius=True, land_speed_m_s=0.7, land_slow_below_m=5.0, rtl_loiter_s=0.0,
        brakes_on_curve=True, settle_s=1.4)  # TrajMath.hpp; the catch-up measured on SIH
    assert (px4.climb_rate_m_s, px4.descent_rate_m_s) == (3.0, 1.5)  # MPC_Z_V_AUTO_UP/DN
    plane = SimVehicleConfig(vehicle_type=1).vehicle_params()
    assert plane.flight == FixedWingFlight(
        roll_limit_deg=45.0, l1_period_s=17.0, l1_damping=0.75, waypoint_radius_m=90.0,
        loiter_radius_m=60.0, rtl_radius_m=0.0, climb_rate_m_s=5.0, sink_rate_m_s=5.0)
    assert MultirotorFlight.arducopter() == copter.flight  # no-argument: the stock table


def test_config_seeds_and_overrides_are_what_it_flies() -> None:
    config = SimVehicleConfig(cruise_speed_m_s=7.0, climb_rate_m_s=4.0,
                              parameters=(("WPNAV_RADIUS", 500.0), ("WPNAV_ACCEL_C", 400.0)))
    table, params = config.param_table(), config.vehicle_params()
    assert table.value("WPNAV_SPEED") == 700.0 and table.value("WPNAV_SPEED_UP") == 400.0
    assert (params.cruise_speed_m_s, params.climb_rate_m_s) == (7.0, 4.0)
    assert isinstance(params.flight, MultirotorFlight)
    assert (params.flight.waypoint_radius_m, params.flight.corner_accel_m_s2) == (5.0, 4.0)
    plane = SimVehicleConfig(vehicle_type=1, parameters=(("WP_LOITER_RAD", -80.0),))
    flight = plane.vehicle_params().flight
    assert isinstance(flight, FixedWingFlight) and flight.loiter_radius_m == 80.0
    with pytest.raises(ValueError, match="cruise_speed_m_s must be > 0"):
        SimVehicleConfig(parameters=(("WPNAV_SPEED", 0.0),))


def _param_set(gcs: MiniGcs, name: str, value: float, param_type: int) -> float | None:
    gcs.send("PARAM_SET", target_system=1, target_component=1, param_id=name.encode(),
             param_value=value, param_type=param_type)
    echo = gcs.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == name)
    return None if echo is None else echo.param_value


def _ground_speed_m_s(m: Message) -> float:
    return math.hypot(m.vx, m.vy) / 100.0


def test_wpnav_speed_set_in_flight_changes_the_copters_cruise() -> None:
    rates = TelemetryRates.quiet().with_changes(global_position_int_hz=20.0)
    with SimVehicle(quiet_config(time_scale=20.0, telemetry=rates)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        lat, lon = round(sim.config.home[0] * 1e7), round(sim.config.home[1] * 1e7)
        items = [MissionItem(0, 22, frame=6, altitude_m=10.0),
                 MissionItem(1, 16, frame=6, latitude_e7=lat + 100_000, longitude_e7=lon,
                             altitude_m=10.0)]  # 1.1 km north
        assert gcs.upload(sim.autopilot.to_vehicle_list(items, MissionType.MISSION)) == 0
        start_mission(gcs, sim)
        climbing = gcs.recv("GLOBAL_POSITION_INT", 10.0, lambda m: m.vz < 0)
        assert climbing is not None and climbing.vz == -250  # WPNAV_SPEED_UP 250 cm/s, stock
        fast = gcs.recv("GLOBAL_POSITION_INT", 30.0, lambda m: _ground_speed_m_s(m) > 9.9)
        assert fast is not None  # cruising at the seeded WPNAV_SPEED 1000 cm/s
        assert _param_set(gcs, "WPNAV_SPEED", 450.0, REAL32) == 450.0
        settled = gcs.recv("GLOBAL_POSITION_INT", 10.0,
                           lambda m: abs(_ground_speed_m_s(m) - 4.5) < 0.01)
        assert settled is not None, sim.state
        gcs.drain()
        later = [gcs.recv("GLOBAL_POSITION_INT", 2.0) for _ in range(20)]
        assert all(m is not None and _ground_speed_m_s(m) <= 4.51 for m in later)
        assert sim.state.cruise_speed_m_s == pytest.approx(4.5)
        # A DO_CHANGE_SPEED holds until the next WPNAV_SPEED, which ArduCopter takes at once.
        assert gcs.command(178, 1.0, 3.0, -1.0) == 0
        assert sim.state.cruise_speed_m_s == pytest.approx(3.0)
        assert _param_set(gcs, "WPNAV_SPEED", 600.0, REAL32) == 600.0
        assert sim.state.cruise_speed_m_s == pytest.approx(6.0)
        # A value it cannot fly gets no answer and changes nothing.
        assert _param_set(gcs, "WPNAV_SPEED", 0.0, REAL32) is None
        assert sim.params.value("WPNAV_SPEED") == 600.0
        assert sim.errors == []


def _plane_closest_to_corner_m(wp_radius_m: float | None) -> float:
    """Fly an ArduPlane north 700 m then turn 90 degrees east; how close it came to the
    corner, with WP_RADIUS set over MAVLink after arming (None: stock 90 m)."""
    config = quiet_config(vehicle_type=1, cruise_speed_m_s=22.0, time_scale=50.0,
                          track_interval_s=0.1)
    with SimVehicle(config) as sim, MiniGcs(sim.connection_string) as gcs:
        lat, lon = round(sim.config.home[0] * 1e7), round(sim.config.home[1] * 1e7)
        corner = (lat + 90_000, lon)  # 1 km north
        items = [MissionItem(0, 22, frame=6, param1=15.0, altitude_m=40.0),
                 MissionItem(1, 16, frame=6, latitude_e7=corner[0], longitude_e7=corner[1],
                             altitude_m=40.0),
                 MissionItem(2, 16, frame=6, latitude_e7=corner[0], longitude_e7=lon + 150_000,
                             altitude_m=40.0)]
        vehicle_items = sim.autopilot.to_vehicle_list(items, MissionType.MISSION)
        assert gcs.upload(vehicle_items) == 0
        start_mission(gcs, sim)
        if wp_radius_m is not None:
            assert _param_set(gcs, "WP_RADIUS", wp_radius_m, INT16) == wp_radius_m
        last = sim.autopilot.vehicle_seq(2)
        assert sim.wait_for(lambda s: s.mission_seq >= last, 30.0), sim.state
        assert sim.errors == []
        return min(math.hypot(*offset_m(p.latitude_deg, p.longitude_deg,
                                        corner[0] * 1e-7, corner[1] * 1e-7))
                   for p in sim.track())


def test_wp_radius_set_in_flight_changes_the_planes_acceptance_distance() -> None:
    """ArduPlane/commands_logic.cpp verify_nav_wp: reached within min(WP_RADIUS, L1
    distance) at a 90 degree turn; at 22 m/s the L1 distance is 89 m, so stock it turns
    some 90 m early and never comes near the corner; with WP_RADIUS 10 it flies to it."""
    stock_m = _plane_closest_to_corner_m(None)
    tight_m = _plane_closest_to_corner_m(10.0)
    assert stock_m > 30.0
    assert tight_m < 12.0


def test_arduplane_keeps_do_change_speed_over_airspeed_cruise_until_a_reboot() -> None:
    """ArduPlane/navigation.cpp: a DO_CHANGE_SPEED airspeed (new_airspeed_cm) wins over
    AIRSPEED_CRUISE; the parameter is stored and flown again after a reboot."""
    with SimVehicle(quiet_config(vehicle_type=1, cruise_speed_m_s=22.0)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert sim.params.value("AIRSPEED_CRUISE") == 22.0  # seeded from the config
        assert _param_set(gcs, "AIRSPEED_CRUISE", 18.0, REAL32) == 18.0
        assert sim.state.cruise_speed_m_s == pytest.approx(18.0)
        assert gcs.command(178, 0.0, 25.0, -1.0) == 0  # DO_CHANGE_SPEED airspeed 25 m/s
        assert _param_set(gcs, "AIRSPEED_CRUISE", 20.0, REAL32) == 20.0
        assert sim.state.cruise_speed_m_s == pytest.approx(25.0)
        booted_s = sim.state.sim_time_s
        sim.faults.reboot(keep_mission=True, down_s=0.0)
        assert sim.wait_for(lambda s: s.sim_time_s > booted_s and s.cruise_speed_m_s == 20.0, 5.0), \
            sim.state
        assert sim.errors == []


def test_px4_nav_acc_rad_and_climb_rate_set_over_mavlink_reach_the_flight_model() -> None:
    with SimVehicle(quiet_config(autopilot="px4")) as sim, MiniGcs(sim.connection_string) as gcs:
        assert _param_set(gcs, "NAV_ACC_RAD", 4.0, REAL32) == 4.0
        assert _param_set(gcs, "MPC_Z_V_AUTO_UP", 2.0, REAL32) == 2.0
        params = sim.model.params
        assert isinstance(params.flight, MultirotorFlight)
        assert params.flight.waypoint_radius_m == 4.0 and params.climb_rate_m_s == 2.0
        # MPC_Z_VEL_MAX_UP is the manual modes' limit: stored, not flown in a mission.
        assert _param_set(gcs, "MPC_Z_VEL_MAX_UP", 5.0, REAL32) == 5.0
        assert sim.model.params.climb_rate_m_s == 2.0
        assert sim.errors == []
