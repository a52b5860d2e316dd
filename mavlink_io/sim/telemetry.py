"""The simulated vehicle's telemetry: message builders and a per-stream rate schedule.

Builders turn a :class:`~mavlink_io.sim.vehicle_model.VehicleState` (plus the firmware-facing
facts in :class:`TelemetryContext`) into MAVLink messages in the units the spec uses
(degrees × 1e7, millimetres, centimetres per second, centidegrees). The schedule runs on
the wall clock, so a vehicle flying at 50× time scale still sends one heartbeat a second.

Example:
    >>> from mavlink_io.sim.config import TelemetryRates
    >>> sched = TelemetryScheduler(TelemetryRates.quiet(), now_s=0.0)
    >>> sched.due(0.0), sched.due(0.5), sched.due(1.0)
    (['HEARTBEAT'], [], ['HEARTBEAT'])
    >>> sched.set_interval_us(message_id("GLOBAL_POSITION_INT"), 100_000, now_s=1.0)
    True
    >>> sched.due(1.1)
    ['GLOBAL_POSITION_INT']
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavlink_io.sim.config import TelemetryRates
from mavlink_io.sim.vehicle_model import LandedState, MissionState, VehicleState
from mavlink_io.wire import Message, build_message, const, message_id

_LANDED = {
    LandedState.ON_GROUND: const("MAV_LANDED_STATE_ON_GROUND"),
    LandedState.TAKING_OFF: const("MAV_LANDED_STATE_TAKEOFF"),
    LandedState.IN_AIR: const("MAV_LANDED_STATE_IN_AIR"),
    LandedState.LANDING: const("MAV_LANDED_STATE_LANDING"),
}
_MISSION_STATE = {
    MissionState.NO_MISSION: const("MISSION_STATE_NO_MISSION"),
    MissionState.NOT_STARTED: const("MISSION_STATE_NOT_STARTED"),
    MissionState.ACTIVE: const("MISSION_STATE_ACTIVE"),
    MissionState.PAUSED: const("MISSION_STATE_PAUSED"),
    MissionState.COMPLETE: const("MISSION_STATE_COMPLETE"),
}
# Gyro, accelerometer, magnetometer, barometer, GPS, motor outputs, AHRS, battery: present,
# enabled and healthy as ArduPilot reports them (libraries/GCS_MAVLink/GCS.cpp:
# update_sensor_status_flags); GPS healthy only with a 3D fix. PREARM_CHECK is present
# and enabled, healthy while armed or when the pre-arm checks pass (the same function;
# MAVSDK's is_armable reads it). GEOFENCE: present, enabled and healthy as the vehicle
# computes them (:meth:`SimVehicle._context`), healthy unless breached
# (libraries/AC_Fence/AC_Fence.cpp: sys_status_failed): a ground station reads "present
# but not healthy" as a breach.
_GPS = const("MAV_SYS_STATUS_SENSOR_GPS")
_AHRS = const("MAV_SYS_STATUS_AHRS")
_PREARM = const("MAV_SYS_STATUS_PREARM_CHECK")
_GEOFENCE = const("MAV_SYS_STATUS_GEOFENCE")
_SENSORS = (0x01 | 0x02 | 0x04 | 0x08 | _GPS | 0x8000 | _AHRS | 0x2000000)
# EKF_STATUS_REPORT / ESTIMATOR_STATUS flags: attitude, vertical velocity and position
# only (constant-position mode) before the fix; then horizontal velocity and position
# too, relative, absolute and predicted (0x33F = 831, what a healthy ArduPilot EKF reads).
ESTIMATOR_FLAGS_NO_FIX = 0x01 | 0x04 | 0x20 | 0x80
ESTIMATOR_FLAGS_FIXED = 0x01 | 0x02 | 0x04 | 0x08 | 0x10 | 0x20 | 0x100 | 0x200
ESTIMATOR_CONST_POS_MODE = 0x80
_CAPABILITIES = (
    const("MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT") | const("MAV_PROTOCOL_CAPABILITY_MISSION_INT")
    | const("MAV_PROTOCOL_CAPABILITY_COMMAND_INT") | const("MAV_PROTOCOL_CAPABILITY_MAVLINK2")
    | const("MAV_PROTOCOL_CAPABILITY_MISSION_FENCE") | const("MAV_PROTOCOL_CAPABILITY_MISSION_RALLY")
    | const("MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT")
)
# Version words (major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE_OFFICIAL).
_FLIGHT_SW_VERSION = {"ardupilot": (4 << 24) | (5 << 16) | 255, "px4": (1 << 24) | (14 << 16) | 255}

STREAMS: tuple[str, ...] = tuple(TelemetryRates().by_message())
"""The messages sent at a rate (the others are sent on events or on request)."""
ON_REQUEST: tuple[str, ...] = STREAMS + ("AUTOPILOT_VERSION",)
"""What MAV_CMD_REQUEST_MESSAGE can ask for."""


@dataclass(frozen=True)
class TelemetryContext:
    """What the messages need besides the model's state."""

    autopilot_name: str
    mav_autopilot: int
    vehicle_type: int
    base_mode: int  # with MAV_MODE_FLAG_SAFETY_ARMED already applied
    custom_mode: int
    system_status: int  # MAV_STATE
    in_mission_mode: bool
    time_boot_s: float
    system_id: int
    battery_cells: int
    battery_endurance_s: float
    gps_fixed: bool = True  # before the fix: no position, no home, estimator not ready
    prearm_ok: bool = True
    fence_present: bool = False
    fence_enabled: bool = False


def build(name: str, s: VehicleState, ctx: TelemetryContext) -> Message | None:
    """The message ``name`` describing the vehicle now (one of :data:`ON_REQUEST`); None
    when the firmware would send nothing (HOME_POSITION before home is set: ArduPilot's
    GCS_MAVLINK::send_home_position returns early, PX4 publishes no home)."""
    boot_ms = int(ctx.time_boot_s * 1000) & 0xFFFFFFFF
    if ctx.gps_fixed:
        lat_e7, lon_e7 = round(s.latitude_deg * 1e7), round(s.longitude_deg * 1e7)
    else:
        lat_e7 = lon_e7 = 0  # no fix: the position is unknown and reads (0, 0)
    percent = max(0, min(100, round(s.battery_fraction * 100)))
    if name == "HEARTBEAT":
        return build_message("HEARTBEAT", type=ctx.vehicle_type, autopilot=ctx.mav_autopilot,
                             base_mode=ctx.base_mode, custom_mode=ctx.custom_mode,
                             system_status=ctx.system_status, mavlink_version=3)
    if name == "GLOBAL_POSITION_INT":
        return build_message(
            "GLOBAL_POSITION_INT", time_boot_ms=boot_ms, lat=lat_e7, lon=lon_e7,
            alt=_i32((s.altitude_amsl_m if ctx.gps_fixed else s.relative_altitude_m) * 1000), relative_alt=_i32(s.relative_altitude_m * 1000),
            vx=_i16(s.velocity_north_m_s * 100), vy=_i16(s.velocity_east_m_s * 100),
            vz=_i16(-s.climb_rate_m_s * 100), hdg=round(s.heading_deg * 100) % 36000)
    if name == "ATTITUDE":
        yaw = math.remainder(math.radians(s.heading_deg), 2 * math.pi)
        return build_message("ATTITUDE", time_boot_ms=boot_ms, roll=0.0, pitch=0.0, yaw=yaw,
                             rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0)
    if name == "VFR_HUD":
        throttle = 0 if not s.armed else (55 if s.landed_state is not LandedState.ON_GROUND else 5)
        return build_message("VFR_HUD", airspeed=s.ground_speed_m_s,
                             groundspeed=s.ground_speed_m_s, heading=round(s.heading_deg) % 360,
                             throttle=throttle, alt=s.altitude_amsl_m, climb=s.climb_rate_m_s)
    if name == "SYS_STATUS":
        present = enabled = _SENSORS | _PREARM
        health = _SENSORS | _GEOFENCE
        if ctx.fence_present:
            present |= _GEOFENCE
            if ctx.fence_enabled:
                enabled |= _GEOFENCE
        if not ctx.gps_fixed:
            health &= ~_GPS
        if ctx.prearm_ok or s.armed:
            health |= _PREARM
        return build_message(
            "SYS_STATUS", onboard_control_sensors_present=present,
            onboard_control_sensors_enabled=enabled, onboard_control_sensors_health=health,
            load=250, voltage_battery=round(s.battery_voltage_v * 1000),
            current_battery=_i16(s.battery_current_a * 100), battery_remaining=percent,
            drop_rate_comm=0, errors_comm=0, errors_count1=0, errors_count2=0, errors_count3=0,
            errors_count4=0, onboard_control_sensors_present_extended=0,
            onboard_control_sensors_enabled_extended=0, onboard_control_sensors_health_extended=0)
    if name == "BATTERY_STATUS":
        cell_mv = round(s.battery_voltage_v / ctx.battery_cells * 1000)
        cells = [cell_mv] * min(ctx.battery_cells, 10) + [0xFFFF] * (10 - min(ctx.battery_cells, 10))
        charge_state = 1 if percent > 20 else (2 if percent > 10 else (3 if percent > 0 else 4))
        return build_message(
            "BATTERY_STATUS", id=0, battery_function=const("MAV_BATTERY_FUNCTION_ALL"),
            type=const("MAV_BATTERY_TYPE_LIPO"), temperature=0x7FFF, voltages=cells,
            current_battery=_i16(s.battery_current_a * 100),
            current_consumed=_i32(s.battery_consumed_mah), energy_consumed=-1,
            battery_remaining=percent,
            time_remaining=round(s.battery_fraction * ctx.battery_endurance_s),
            charge_state=charge_state, voltages_ext=[0, 0, 0, 0], mode=0, fault_bitmask=0)
    if name == "GPS_RAW_INT":
        return build_message(
            "GPS_RAW_INT", time_usec=int(ctx.time_boot_s * 1e6),
            fix_type=3 if ctx.gps_fixed else 1, lat=lat_e7,
            lon=lon_e7, alt=_i32(s.altitude_amsl_m * 1000) if ctx.gps_fixed else 0,
            eph=70 if ctx.gps_fixed else 0xFFFF, epv=110 if ctx.gps_fixed else 0xFFFF,
            vel=min(0xFFFE, round(s.ground_speed_m_s * 100)),
            cog=round(s.heading_deg * 100) % 36000,
            satellites_visible=16 if ctx.gps_fixed else 3,
            alt_ellipsoid=_i32(s.altitude_amsl_m * 1000), h_acc=400,
            v_acc=700, vel_acc=150, hdg_acc=0, yaw=0)
    if name == "EXTENDED_SYS_STATE":
        return build_message("EXTENDED_SYS_STATE", vtol_state=0, landed_state=_LANDED[s.landed_state])
    if name == "MISSION_CURRENT":
        mode = 1 if ctx.in_mission_mode else (2 if s.mission_state is MissionState.PAUSED else 0)
        return build_message("MISSION_CURRENT", seq=s.mission_seq, total=s.mission_count,
                             mission_state=_MISSION_STATE[s.mission_state], mission_mode=mode)
    if name == "EKF_STATUS_REPORT":
        ok = ctx.gps_fixed
        return build_message(
            "EKF_STATUS_REPORT",
            flags=ESTIMATOR_FLAGS_FIXED if ok else ESTIMATOR_FLAGS_NO_FIX,
            velocity_variance=0.02 if ok else 0.0, pos_horiz_variance=0.01 if ok else 0.0,
            pos_vert_variance=0.02, compass_variance=0.01, terrain_alt_variance=0.0,
            airspeed_variance=0.0)
    if name == "ESTIMATOR_STATUS":
        ok = ctx.gps_fixed
        flags = ESTIMATOR_FLAGS_FIXED if ok else ESTIMATOR_FLAGS_NO_FIX
        if s.landed_state is LandedState.ON_GROUND:
            # PX4 sets CONST_POS_MODE while the vehicle is at rest, fix or not
            # (src/modules/ekf2/EKF/ekf_helper.cpp: get_ekf_soln_status, vehicle_at_rest):
            # a stock PX4 SIH quad on the ground reports 0x3ff.
            flags |= ESTIMATOR_CONST_POS_MODE
        return build_message(
            "ESTIMATOR_STATUS", time_usec=int(ctx.time_boot_s * 1e6),
            flags=flags,
            vel_ratio=0.1, pos_horiz_ratio=0.1 if ok else 0.0, pos_vert_ratio=0.1,
            mag_ratio=0.1, hagl_ratio=0.0, tas_ratio=0.0,
            pos_horiz_accuracy=0.4 if ok else 0.0, pos_vert_accuracy=0.7)
    if name == "HOME_POSITION":
        if not ctx.gps_fixed:
            return None
        return build_message(
            "HOME_POSITION", latitude=round(s.home_latitude_deg * 1e7),
            longitude=round(s.home_longitude_deg * 1e7),
            altitude=_i32(s.home_altitude_amsl_m * 1000), x=0.0, y=0.0, z=0.0,
            q=[1.0, 0.0, 0.0, 0.0], approach_x=0.0, approach_y=0.0, approach_z=0.0,
            time_usec=int(ctx.time_boot_s * 1e6))
    if name == "AUTOPILOT_VERSION":
        return build_message(
            "AUTOPILOT_VERSION", capabilities=_CAPABILITIES,
            flight_sw_version=_FLIGHT_SW_VERSION.get(ctx.autopilot_name, 0),
            middleware_sw_version=0, os_sw_version=0, board_version=0,
            flight_custom_version=[0] * 8, middleware_custom_version=[0] * 8,
            os_custom_version=[0] * 8, vendor_id=0, product_id=0,
            uid=0x51A0000000000000 | ctx.system_id, uid2=[0] * 18)
    raise ValueError(f"the simulator has no builder for {name!r}; use one of {', '.join(ON_REQUEST)}")


def status_text(severity: int, text: str) -> Message:
    """A STATUSTEXT (cut to the 50 characters the message holds)."""
    return build_message("STATUSTEXT", severity=severity,
                         text=text.encode("ascii", "replace")[:50], id=0, chunk_seq=0)


def item_reached(seq: int) -> Message:
    return build_message("MISSION_ITEM_REACHED", seq=seq)


def _i16(value: float) -> int:
    return max(-32768, min(32767, round(value)))


def _i32(value: float) -> int:
    # A field's range, not the model's, bounds what is sent (a vehicle 3000 km up is a
    # test's doing, and must not make a message unencodable).
    return max(-(1 << 31), min((1 << 31) - 1, round(value)))


class TelemetryScheduler:
    """Which streams are due; rates changeable by message id (SET_MESSAGE_INTERVAL)."""

    def __init__(self, rates: TelemetryRates, now_s: float) -> None:
        self._default_period_s = {n: (1.0 / hz if hz > 0 else None)
                                  for n, hz in rates.by_message().items()}
        self._period_s = dict(self._default_period_s)
        self._by_id = {message_id(n): n for n in self._period_s}
        self._next_s: dict[str, float] = {}
        self.reset(now_s)

    def reset(self, now_s: float) -> None:
        """Everything due at once (a fresh boot), rates back to their defaults."""
        self._period_s = dict(self._default_period_s)
        self._next_s = {n: now_s for n, p in self._period_s.items() if p is not None}

    def due(self, now_s: float) -> list[str]:
        out = []
        for name, next_s in self._next_s.items():
            if now_s + 1e-9 >= next_s:
                out.append(name)
                period = self._period_s[name] or 1.0
                # Fall behind rather than burst: the next one is a period from now at most.
                self._next_s[name] = max(next_s + period, now_s + 0.5 * period)
        return out

    def next_due_s(self) -> float | None:
        return min(self._next_s.values(), default=None)

    def set_interval_us(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 stops the stream, 0 restores its default.
        False when the message is not one of the streams."""
        name = self._by_id.get(int(msg_id))
        if name is None:
            return False
        if interval_us < 0:
            self._period_s[name] = None
            self._next_s.pop(name, None)
            return True
        period = self._default_period_s[name] if interval_us == 0 else interval_us / 1e6
        self._period_s[name] = period
        if period is None:
            self._next_s.pop(name, None)
        else:
            self._next_s[name] = now_s + period
        return True

    def set_rate_hz(self, names: tuple[str, ...], rate_hz: float, now_s: float) -> None:
        """A stream group at ``rate_hz`` (0 stops it): REQUEST_DATA_STREAM."""
        for name in names:
            if name not in self._period_s:
                continue
            if rate_hz > 0:
                self._period_s[name] = 1.0 / rate_hz
                self._next_s[name] = now_s
            else:
                self._period_s[name] = None
                self._next_s.pop(name, None)

    def interval_us(self, msg_id: int) -> int | None:
        """The current interval of a stream (-1 when off), None if not a stream."""
        name = self._by_id.get(int(msg_id))
        if name is None:
            return None
        period = self._period_s[name]
        return -1 if period is None else round(period * 1e6)
