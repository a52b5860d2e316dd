"""ArduPilot (Copter, Plane, Rover, Sub): custom_mode is one number per vehicle type,
and mission seq 0 is the home position.

Example:
    >>> AUTOPILOT.encode_mode("AUTO", vehicle_type=2)
    (1, 3)
    >>> AUTOPILOT.decode_mode(1, 3, vehicle_type=2)
    'AUTO'
    >>> AUTOPILOT.mode_name_for(FlightIntent.HOLD, vehicle_type=10)
    'HOLD'
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

from mavlink_io.autopilots.base import (
    COPTER_TYPES,
    FIXED_WING_TYPES,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    ROVER_TYPES,
    SUBMARINE_TYPES,
    VTOL_TYPES,
    Autopilot,
    FlightIntent,
    ModeCommand,
    StartSequence,
    StreamRequest,
    UnknownModeError,
    c_uint,
    f32,
)
from mavlink_io.types import MissionItem, MissionType
from mavlink_io.wire import mode_mapping_ardupilot

MAV_AUTOPILOT_ARDUPILOTMEGA = 3

# MAV_DATA_STREAM ids, and which of ArduPilot's stream groups carries each message a run
# needs (libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp: STREAM_EXTENDED_STATUS_msgs has
# SYS_STATUS, MISSION_CURRENT (MSG_CURRENT_WAYPOINT), GPS_RAW_INT; STREAM_POSITION_msgs
# GLOBAL_POSITION_INT (MSG_LOCATION); STREAM_EXTRA1_msgs ATTITUDE; STREAM_EXTRA2_msgs
# VFR_HUD; STREAM_EXTRA3_msgs BATTERY_STATUS and EKF_STATUS_REPORT). REQUEST_DATA_STREAM
# sets a whole group's rate (GCS_Param.cpp: handle_request_data_stream); it is the
# fallback when MAV_CMD_SET_MESSAGE_INTERVAL is refused. EXTENDED_SYS_STATE and
# HOME_POSITION belong to no group: interval or request only (GCS_Common.cpp's
# msgid -> ap_message map). HOME_POSITION is also sent unasked once home is set
# (AP_AHRS.cpp: set_home).
DATA_STREAM_EXTENDED_STATUS = 2
DATA_STREAM_POSITION = 6
DATA_STREAM_EXTRA1 = 10
DATA_STREAM_EXTRA2 = 11
DATA_STREAM_EXTRA3 = 12

_STREAMS: tuple[StreamRequest, ...] = (
    StreamRequest("GLOBAL_POSITION_INT", 5.0, DATA_STREAM_POSITION),
    StreamRequest("GPS_RAW_INT", 1.0, DATA_STREAM_EXTENDED_STATUS),
    StreamRequest("SYS_STATUS", 1.0, DATA_STREAM_EXTENDED_STATUS),
    StreamRequest("MISSION_CURRENT", 1.0, DATA_STREAM_EXTENDED_STATUS),
    StreamRequest("VFR_HUD", 2.0, DATA_STREAM_EXTRA2),
    StreamRequest("ATTITUDE", 2.0, DATA_STREAM_EXTRA1),
    StreamRequest("BATTERY_STATUS", 0.5, DATA_STREAM_EXTRA3),
    StreamRequest("EKF_STATUS_REPORT", 1.0, DATA_STREAM_EXTRA3),
    StreamRequest("EXTENDED_SYS_STATE", 1.0),
    StreamRequest("HOME_POSITION", 0.0, on_request=True),
)

# MAV_CMD numbers the stored-form rules name.
_WAYPOINT, _LOITER_UNLIM, _LOITER_TURNS, _LOITER_TIME, _RTL, _LAND, _TAKEOFF = \
    16, 17, 18, 19, 20, 21, 22
_CONTINUE_AND_CHANGE_ALT, _LOITER_TO_ALT, _SPLINE_WAYPOINT = 30, 31, 82
_CONDITION_DELAY, _CONDITION_DISTANCE, _DO_JUMP, _DO_CHANGE_SPEED = 112, 114, 177, 178
_DO_SET_CAM_TRIGG_DIST = 206
# AP_Mission.cpp: stored_in_location (the commands whose lat/lon/alt are kept); the
# fence and rally ones live in other lists and are not normalised here.
_LOCATION_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 179, 188, 189, 191, 195,
                                201, 84, 85, 94})
_GLOBAL_RELATIVE, _GLOBAL, _TERRAIN = 3, 0, 10
_RELATIVE_FRAMES = frozenset({3, 6})
_TERRAIN_FRAMES = frozenset({10, 11})

# Which mode each intent maps to, per vehicle family. Copter holds in LOITER (needs GPS,
# which every survey vehicle has); Rover calls its hold HOLD; Plane circles in LOITER.
_INTENT_MODES: dict[str, dict[FlightIntent, str]] = {
    "copter": {
        FlightIntent.MISSION: "AUTO", FlightIntent.HOLD: "LOITER", FlightIntent.RETURN: "RTL",
        FlightIntent.LAND: "LAND", FlightIntent.TAKEOFF: "GUIDED",
        FlightIntent.GUIDED: "GUIDED", FlightIntent.MANUAL: "STABILIZE",
    },
    "plane": {
        FlightIntent.MISSION: "AUTO", FlightIntent.HOLD: "LOITER", FlightIntent.RETURN: "RTL",
        FlightIntent.LAND: "QLAND", FlightIntent.TAKEOFF: "TAKEOFF",
        FlightIntent.GUIDED: "GUIDED", FlightIntent.MANUAL: "MANUAL",
    },
    "rover": {
        FlightIntent.MISSION: "AUTO", FlightIntent.HOLD: "HOLD", FlightIntent.RETURN: "RTL",
        FlightIntent.GUIDED: "GUIDED", FlightIntent.MANUAL: "MANUAL",
    },
    "sub": {
        FlightIntent.MISSION: "AUTO", FlightIntent.HOLD: "POSHOLD",
        FlightIntent.GUIDED: "GUIDED", FlightIntent.MANUAL: "MANUAL",
    },
}


def _family(vehicle_type: int) -> str:
    if vehicle_type in FIXED_WING_TYPES or vehicle_type in VTOL_TYPES:
        return "plane"
    if vehicle_type in ROVER_TYPES:
        return "rover"
    if vehicle_type in SUBMARINE_TYPES:
        return "sub"
    return "copter"


@cache
def _modes(vehicle_type: int) -> dict[str, int]:
    # Vehicle types pymavlink has no table for (e.g. GCS, generic) fall back to Copter's.
    return mode_mapping_ardupilot(vehicle_type) or mode_mapping_ardupilot(2)


class ArduPilot(Autopilot):
    name = "ardupilot"
    mav_autopilot = MAV_AUTOPILOT_ARDUPILOTMEGA
    mission_home_at_seq0 = True
    default_mission_capacity = 700  # Copter on 1 MB boards stores ~700 items on its SD/flash

    def mode_names(self, vehicle_type: int) -> list[str]:
        return list(_modes(vehicle_type))

    def _number(self, name: str, vehicle_type: int) -> int:
        modes = _modes(vehicle_type)
        key = name.strip().upper()
        if key not in modes:
            raise UnknownModeError(
                f"ArduPilot has no mode {name!r} for vehicle type {vehicle_type}; "
                f"use one of {', '.join(modes)}"
            )
        return modes[key]

    def encode_mode(self, name: str, vehicle_type: int) -> tuple[int, int]:
        return MODE_FLAG_CUSTOM_MODE_ENABLED, self._number(name, vehicle_type)

    def decode_mode(self, base_mode: int, custom_mode: int, vehicle_type: int) -> str:
        if not base_mode & MODE_FLAG_CUSTOM_MODE_ENABLED:
            return f"Mode(0x{base_mode:02x})"
        for name, number in _modes(vehicle_type).items():
            if number == custom_mode:
                return name
        return f"Mode({custom_mode})"

    def set_mode_command(self, name: str, vehicle_type: int) -> ModeCommand:
        return ModeCommand(float(MODE_FLAG_CUSTOM_MODE_ENABLED), float(self._number(name, vehicle_type)))

    def mode_from_command(self, param1: float, param2: float, param3: float,
                          vehicle_type: int) -> str:
        if not int(param1) & MODE_FLAG_CUSTOM_MODE_ENABLED:
            raise UnknownModeError("DO_SET_MODE without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED is "
                                   "not supported by ArduPilot; set param1 to 1")
        name = self.decode_mode(MODE_FLAG_CUSTOM_MODE_ENABLED, int(param2), vehicle_type)
        if name.startswith("Mode("):
            raise UnknownModeError(f"ArduPilot has no custom mode {int(param2)} for vehicle type "
                                   f"{vehicle_type}")
        return name

    estimator_message = "EKF_STATUS_REPORT"
    # AP_Arming.cpp (check_failed) prefixes failures "PreArm: " when its periodic checks
    # run and "Arm: " on an arm command, so the prefix says little. These are the checks
    # that clear by themselves while sensors and the EKF settle after boot ("Gyros
    # inconsistent", "AHRS: waiting for home", "GPS 1: Bad fix", "GPS and AHRS differ",
    # "Need Position Estimate", EKF "not ready"...). A mode that cannot arm ("Arm: AUTO
    # mode not armable"), RC, servo or parameter problems are final.
    temporary_refusal_texts = ("prearm:", "not ready", "waiting for", "inconsistent",
                               "not healthy", "bad fix", "gps and ahrs differ",
                               "gps positions differ", "need position estimate",
                               "need 3d fix", "ekf", "ahrs", "calibration running",
                               "rc calibrating", "temperature cal running")

    def telemetry_streams(self, vehicle_type: int) -> tuple[StreamRequest, ...]:
        return _STREAMS

    def start_sequence(self, vehicle_type: int) -> StartSequence:
        if _family(vehicle_type) == "plane":
            # ArduPlane/mode_auto.cpp: ModeAuto::_pre_arm_checks returns true (AUTO is
            # armable, bypassing the base class's checks), and the mission's NAV_TAKEOFF
            # launches it; GCS_MAVLink_Plane.cpp's MAV_CMD_MISSION_START only sets AUTO.
            return StartSequence("AUTO", True, False,
                                 "ArduPlane arms in AUTO (ArduPlane/mode_auto.cpp: "
                                 "ModeAuto::_pre_arm_checks) and takes off on NAV_TAKEOFF")
        if _family(vehicle_type) == "copter":
            # ArduCopter/mode_auto.cpp: ModeAuto::allows_arming needs AUTO_OPTIONS bit 0
            # (default 0), so Copter refuses to arm in AUTO ("Arm: AUTO mode not
            # armable"). It arms in GUIDED; MAV_CMD_MISSION_START then switches to AUTO,
            # sets auto_armed and starts the mission (ArduCopter/GCS_MAVLink_Copter.cpp:
            # handle_MAV_CMD_MISSION_START), whose first item is NAV_TAKEOFF.
            return StartSequence("GUIDED", True, True,
                                 "ArduCopter arms in GUIDED, then MAV_CMD_MISSION_START "
                                 "(ArduCopter/mode_auto.cpp: ModeAuto::allows_arming)")
        return StartSequence("AUTO", True, True, "ArduPilot Rover/Sub: AUTO, arm, mission start")

    def stored_form(self, item: MissionItem, vehicle_type: int) -> MissionItem:
        """What AP_Mission keeps of a mission item and sends back.

        From libraries/AP_Mission/AP_Mission.cpp: mavlink_int_to_mission_cmd (upload) and
        mission_cmd_to_mavlink_int (download). The download starts from a zeroed packet
        with autocontinue 1; commands with a location (stored_in_location) come back with
        their lat/lon, the altitude through whole centimetres (``alt = z * 100`` into an
        int32, ``z = alt * 0.01f``) and frame GLOBAL_RELATIVE_ALT (3), GLOBAL (0) or
        GLOBAL_TERRAIN_ALT (10); every other command comes back with frame 0 and no
        position. Of the params, each command keeps only what its storage holds:

        - NAV_WAYPOINT: Copter keeps param1 (delay, uint16); Plane param2 (acceptance
          radius) and param3 (pass-by distance) as bytes. The yaw (param4) is dropped.
        - NAV_TAKEOFF: param1 (minimum pitch, uint16); NAV_LAND: param1 (abort altitude,
          uint16) and param4 as the yaw direction, -1 if negative else 1.
        - NAV_RETURN_TO_LAUNCH: nothing.
        - DO_CHANGE_SPEED: param1 (speed type, uint8), param2, param3 (floats).
        - DO_SET_CAM_TRIGG_DIST: param1 (float), param3 (trigger now, uint8).
        - NAV_LOITER_UNLIM / LOITER_TIME / LOITER_TO_ALT, CONDITION_DELAY / DISTANCE,
          DO_JUMP: as their storage says (below).

        Other commands are compared as sent. Fence lists are stored by
        AC_PolyFence_loader and read back by
        libraries/GCS_MAVLink/MissionItemProtocol_Fence.cpp (get_item_as_mission_item)
        from a zeroed packet: the command, x and y, and param1 (a polygon vertex's
        vertex count, a uint8; a circle's radius); frame 0, z 0, autocontinue 0 (seen on
        ArduPlane SITL: the fence read back with autocontinue 0 against the 1 sent).
        Rally lists are compared as sent.
        """
        if item.mission_type is MissionType.FENCE:
            return _fence_form(item)
        if item.mission_type is not MissionType.MISSION:
            return item
        plane = _family(vehicle_type) == "plane"
        cmd = item.command
        p = [0.0, 0.0, 0.0, 0.0]
        if cmd == _WAYPOINT:
            if plane:
                p[1] = float(min(255, c_uint(item.param2, 16)))
                p[2] = float(min(255, c_uint(item.param3, 16)))
            else:
                p[0] = float(c_uint(item.param1, 16))
        elif cmd in (_TAKEOFF, _CONTINUE_AND_CHANGE_ALT, _SPLINE_WAYPOINT):
            p[0] = float(c_uint(item.param1, 16))
        elif cmd == _LAND:
            p[0] = float(c_uint(item.param1, 16))
            p[3] = -1.0 if (not math.isnan(item.param4) and item.param4 < 0) else 1.0
        elif cmd == _LOITER_UNLIM:
            radius = float(c_uint(abs(item.param3), 16))
            p[2] = -radius if item.param3 < 0 else radius
        elif cmd == _LOITER_TIME:
            p[0] = float(c_uint(item.param1, 16))
            p[2] = -1.0 if item.param3 < 0 else 1.0
            p[3] = 1.0 if item.param4 > 0 else 0.0
        elif cmd == _LOITER_TO_ALT:
            radius = float(c_uint(abs(item.param2), 16))
            p[1] = -radius if item.param2 < 0 else radius
            p[3] = 1.0 if item.param4 > 0 else 0.0
        elif cmd == _DO_CHANGE_SPEED:
            p[0], p[1], p[2] = float(c_uint(item.param1, 8)), f32(item.param2), f32(item.param3)
        elif cmd == _DO_SET_CAM_TRIGG_DIST:
            p[0], p[2] = f32(item.param1), float(c_uint(item.param3, 8))
        elif cmd in (_CONDITION_DELAY, _CONDITION_DISTANCE):
            p[0] = f32(item.param1)
        elif cmd == _DO_JUMP:
            p[0], p[1] = float(c_uint(item.param1, 16)), float(int(item.param2))
        elif cmd != _RTL and cmd not in _LOCATION_COMMANDS:
            return item  # a command whose storage we have not documented: compared as sent
        elif cmd != _RTL:
            p = [item.param1, item.param2, item.param3, item.param4]
        if cmd in _LOCATION_COMMANDS:
            frame = _TERRAIN if item.frame in _TERRAIN_FRAMES else \
                _GLOBAL_RELATIVE if item.frame in _RELATIVE_FRAMES else _GLOBAL
            alt_cm = int(f32(f32(item.altitude_m) * 100.0))  # C truncates toward zero
            return replace(item, frame=frame, param1=p[0], param2=p[1], param3=p[2],
                           param4=p[3], altitude_m=f32(float(alt_cm) * f32(0.01)),
                           autocontinue=True)
        return replace(item, frame=_GLOBAL, param1=p[0], param2=p[1], param3=p[2],
                       param4=p[3], latitude_e7=0, longitude_e7=0, altitude_m=0.0,
                       autocontinue=True)

    def mode_before_takeoff(self, vehicle_type: int) -> str | None:
        # Copter takes NAV_TAKEOFF only in GUIDED; Plane's TAKEOFF mode is the takeoff.
        return self.mode_name_for(FlightIntent.TAKEOFF, vehicle_type)

    def mode_name_for(self, intent: FlightIntent, vehicle_type: int) -> str:
        family = _family(vehicle_type)
        name = _INTENT_MODES[family].get(intent)
        if name is None or name not in _modes(vehicle_type):
            raise UnknownModeError(f"ArduPilot {family} has no mode for {intent.value!r}")
        return name


AUTOPILOT = ArduPilot()
"""The ArduPilot conventions (an immutable singleton)."""

__all__ = ["AUTOPILOT", "COPTER_TYPES", "DATA_STREAM_EXTENDED_STATUS", "DATA_STREAM_EXTRA1",
           "DATA_STREAM_EXTRA2", "DATA_STREAM_EXTRA3", "DATA_STREAM_POSITION",
           "MAV_AUTOPILOT_ARDUPILOTMEGA", "ArduPilot"]


_FENCE_VERTICES = frozenset({5001, 5002})  # MAV_CMD_NAV_FENCE_POLYGON_VERTEX_IN/EXCLUSION
_FENCE_CIRCLES = frozenset({5003, 5004})  # MAV_CMD_NAV_FENCE_CIRCLE_IN/EXCLUSION
_FENCE_RETURN_POINT = 5000


def _fence_form(item: MissionItem) -> MissionItem:
    """A fence item as ArduPilot reads it back (:meth:`ArduPilot.stored_form`)."""
    if item.command in _FENCE_VERTICES:
        param1 = float(c_uint(item.param1, 8))
    elif item.command in _FENCE_CIRCLES:
        param1 = f32(item.param1)
    elif item.command == _FENCE_RETURN_POINT:
        param1 = 0.0
    else:
        return item  # not a fence command: compared as sent
    return replace(item, frame=_GLOBAL, param1=param1, param2=0.0, param3=0.0, param4=0.0,
                   altitude_m=0.0, autocontinue=False)
