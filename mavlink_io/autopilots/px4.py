"""PX4: custom_mode packs a main mode (bits 16..23) and a sub mode (bits 24..31), and
mission seq 0 is an ordinary item (home is not part of the mission).

Example:
    >>> AUTOPILOT.encode_mode("MISSION", vehicle_type=2)
    (29, 67371008)
    >>> hex(67371008)  # main mode AUTO (4) << 16 | sub mode MISSION (4) << 24
    '0x4040000'
    >>> AUTOPILOT.decode_mode(29, 0x4040000, vehicle_type=2)
    'MISSION'
"""

from __future__ import annotations

import math
from dataclasses import replace

from mavlink_io.autopilots.base import (
    COMMON_STREAMS,
    MODE_FLAG_AUTO_ENABLED,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_GUIDED_ENABLED,
    MODE_FLAG_MANUAL_INPUT_ENABLED,
    MODE_FLAG_STABILIZE_ENABLED,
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

MAV_AUTOPILOT_PX4 = 12

# px4_custom_mode.h
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO = 1, 2, 3, 4
MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED, MAIN_RATTITUDE = 5, 6, 7, 8
SUB_READY, SUB_TAKEOFF, SUB_LOITER, SUB_MISSION = 1, 2, 3, 4
SUB_RTL, SUB_LAND, SUB_FOLLOW_TARGET, SUB_PRECLAND = 5, 6, 8, 9

_AUTO_FLAGS = MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_AUTO_ENABLED | \
    MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
_MANUAL_FLAGS = MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_STABILIZE_ENABLED | \
    MODE_FLAG_MANUAL_INPUT_ENABLED

# Names as pymavlink/MAVProxy print them, with (base flags, main mode, sub mode).
_MODES: dict[str, tuple[int, int, int]] = {
    "MANUAL": (_MANUAL_FLAGS, MAIN_MANUAL, 0),
    "STABILIZED": (_MANUAL_FLAGS, MAIN_STABILIZED, 0),
    "ACRO": (MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_MANUAL_INPUT_ENABLED, MAIN_ACRO, 0),
    "RATTITUDE": (MODE_FLAG_CUSTOM_MODE_ENABLED | MODE_FLAG_MANUAL_INPUT_ENABLED,
                  MAIN_RATTITUDE, 0),
    "ALTCTL": (_MANUAL_FLAGS, MAIN_ALTCTL, 0),
    "POSCTL": (_MANUAL_FLAGS, MAIN_POSCTL, 0),
    "OFFBOARD": (_AUTO_FLAGS, MAIN_OFFBOARD, 0),
    "READY": (_AUTO_FLAGS, MAIN_AUTO, SUB_READY),
    "TAKEOFF": (_AUTO_FLAGS, MAIN_AUTO, SUB_TAKEOFF),
    "LOITER": (_AUTO_FLAGS, MAIN_AUTO, SUB_LOITER),
    "MISSION": (_AUTO_FLAGS, MAIN_AUTO, SUB_MISSION),
    "RTL": (_AUTO_FLAGS, MAIN_AUTO, SUB_RTL),
    "LAND": (_AUTO_FLAGS, MAIN_AUTO, SUB_LAND),
    "FOLLOWME": (_AUTO_FLAGS, MAIN_AUTO, SUB_FOLLOW_TARGET),
    "PRECLAND": (_AUTO_FLAGS, MAIN_AUTO, SUB_PRECLAND),
}
# QGroundControl's and MAVSDK's spellings of the same modes.
_ALIASES = {
    "AUTO.MISSION": "MISSION", "AUTO.LOITER": "LOITER", "HOLD": "LOITER", "AUTO.RTL": "RTL",
    "RETURN": "RTL", "AUTO.LAND": "LAND", "AUTO.TAKEOFF": "TAKEOFF", "AUTO.READY": "READY",
    "POSITION": "POSCTL", "ALTITUDE": "ALTCTL", "STABILIZE": "STABILIZED",
    "AUTO.FOLLOW_TARGET": "FOLLOWME", "AUTO.PRECLAND": "PRECLAND",
}
_INTENT_MODES = {
    FlightIntent.MISSION: "MISSION", FlightIntent.HOLD: "LOITER", FlightIntent.RETURN: "RTL",
    FlightIntent.LAND: "LAND", FlightIntent.TAKEOFF: "TAKEOFF",
    # PX4 has no GUIDED; position setpoints from a GCS are accepted while holding.
    FlightIntent.GUIDED: "LOITER", FlightIntent.MANUAL: "POSCTL",
}


# PX4 streams most of these by default on a GCS link (src/modules/mavlink/mavlink_main.cpp:
# configure_streams_to_default), but a ground station that needs them asks anyway:
# MAV_CMD_SET_MESSAGE_INTERVAL works for every stream it knows (no REQUEST_DATA_STREAM).
_STREAMS: tuple[StreamRequest, ...] = (*COMMON_STREAMS, StreamRequest("ESTIMATOR_STATUS", 1.0))

# MAV_CMD numbers the stored-form rules name.
_WAYPOINT, _LOITER_UNLIM, _LOITER_TIME, _LAND, _TAKEOFF, _LOITER_TO_ALT = 16, 17, 19, 21, 22, 31
_VTOL_TAKEOFF, _VTOL_LAND = 84, 85
_FRAME_MISSION = 2
_GLOBAL_FRAMES = frozenset({0, 3, 5, 6})
_RELATIVE_FRAMES = frozenset({3, 6})
_TWO_PI_F = f32(2.0 * math.pi)


def _yaw_deg(param4: float) -> float:
    """PX4 keeps a yaw as ``wrap_2pi(radians(p4))`` (float) and sends ``degrees()`` of it.

    Emulated in single precision step by step (lib/matrix: wrap, math::radians/degrees);
    NaN stays NaN.
    """
    if math.isnan(param4):
        return math.nan
    rad = f32(f32(param4) * f32(math.pi / 180.0))
    if not 0.0 <= rad < _TWO_PI_F:
        wraps = math.floor(f32(rad * f32(1.0 / _TWO_PI_F)))
        rad = f32(rad - f32(_TWO_PI_F * wraps))
    return f32(rad * f32(180.0 / math.pi))


def pack_custom_mode(main_mode: int, sub_mode: int) -> int:
    """PX4's custom_mode word: ``main << 16 | sub << 24``."""
    return (main_mode & 0xFF) << 16 | (sub_mode & 0xFF) << 24


def unpack_custom_mode(custom_mode: int) -> tuple[int, int]:
    """``(main mode, sub mode)`` from PX4's custom_mode word."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class PX4(Autopilot):
    name = "px4"
    mav_autopilot = MAV_AUTOPILOT_PX4
    mission_home_at_seq0 = False
    final_item_resend_ok = True
    default_mission_capacity = 2000  # dataman on SD holds far more; a safe common default

    estimator_message = "ESTIMATOR_STATUS"
    # PX4's commander refuses with "Preflight Fail: ..." / "Arming denied: ... not ready"
    # while its health and arming checks still fail (src/modules/commander/HealthAndArmingChecks).
    temporary_refusal_texts = ("preflight fail", "not ready", "arming denied")

    def telemetry_streams(self, vehicle_type: int) -> tuple[StreamRequest, ...]:
        return _STREAMS

    def start_sequence(self, vehicle_type: int) -> StartSequence:
        # PX4 accepts arming in AUTO.MISSION and then flies the loaded mission; this very
        # sequence (AUTO.MISSION, arm, MAV_CMD_MISSION_START, which commander takes as
        # "switch to mission") started a stock PX4 SIH in issue 12. The PX4 user guide's
        # "Mission Mode" page speaks of arming first; that order was not tried here.
        return StartSequence("MISSION", True, True,
                             "PX4: AUTO.MISSION, arm, MAV_CMD_MISSION_START (as flown on PX4 "
                             "SIH, issue 12)")

    def stored_form(self, item: MissionItem, vehicle_type: int) -> MissionItem:
        """What PX4 keeps of a mission item and sends back.

        From src/modules/mavlink/mavlink_mission.cpp: parse_mavlink_mission_item (upload)
        and format_mavlink_mission_item (download). Items in a global frame keep their
        lat/lon/alt, with the frame re-derived as relative or absolute (the *_INT twin
        in int mode: compared equal); param1..4 start from 0 and each command puts back
        only what mission_item_s holds:

        - NAV_WAYPOINT: param1 (hold time), param2 (acceptance radius), param4 (yaw);
          param3 (pass radius) is dropped.
        - NAV_TAKEOFF: only param4 (yaw); param1 (pitch) is dropped.
        - NAV_LAND: param2 (precision land), param4 (yaw); param1 dropped.
        - NAV_LOITER_UNLIM: param3 (radius), param4 (yaw).
        - NAV_LOITER_TIME: param1, param2 as 0/1, param3, param4 as 0/1 (exit xtrack).
        - NAV_LOITER_TO_ALT: param1 as 0/1, param2, param4 as 0/1.
        - the yaw comes back as degrees(wrap_2pi(radians(p4))), NaN kept.

        Items in MAV_FRAME_MISSION (DO_CHANGE_SPEED, RTL, camera...) keep all seven
        params as sent (x and y rounded to integers, which they are already). A fence
        item is kept as a mission_fence_point_s (send_mission_item, the FENCE case) and
        sent from a zeroed mission_item_s: its position, its altitude (a float32), param1
        (a polygon vertex's vertex count, a circle's radius), the frame re-derived as
        absolute (MAV_FRAME_GLOBAL_INT: the twin of GLOBAL) and autocontinue 0. Rally
        lists are compared as sent.
        """
        if item.mission_type is MissionType.FENCE:
            return _fence_form(item)
        if item.mission_type is not MissionType.MISSION or item.frame not in _GLOBAL_FRAMES:
            return item
        cmd = item.command
        p = [0.0, 0.0, 0.0, 0.0]
        if cmd == _WAYPOINT:
            p[0], p[1], p[3] = f32(item.param1), f32(item.param2), _yaw_deg(item.param4)
        elif cmd in (_TAKEOFF, _VTOL_TAKEOFF, _VTOL_LAND):
            p[3] = _yaw_deg(item.param4)
        elif cmd == _LAND:
            p[1], p[3] = f32(item.param2), _yaw_deg(item.param4)
        elif cmd == _LOITER_UNLIM:
            p[2], p[3] = f32(item.param3), _yaw_deg(item.param4)
        elif cmd == _LOITER_TIME:
            p = [f32(item.param1), 1.0 if item.param2 > 0 else 0.0, f32(item.param3),
                 1.0 if item.param4 > 0 else 0.0]
        elif cmd == _LOITER_TO_ALT:
            p = [1.0 if item.param1 > 0 else 0.0, f32(item.param2), 0.0,
                 1.0 if item.param4 > 0 else 0.0]
        else:
            return item  # fence/rally/ROI commands in a mission: compared as sent
        frame = 6 if item.frame in _RELATIVE_FRAMES else 5
        return replace(item, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3])

    def mode_names(self, vehicle_type: int) -> list[str]:
        return list(_MODES)

    def _lookup(self, name: str) -> tuple[int, int, int]:
        key = name.strip().upper()
        key = _ALIASES.get(key, key)
        if key not in _MODES:
            raise UnknownModeError(f"PX4 has no mode {name!r}; use one of {', '.join(_MODES)}")
        return _MODES[key]

    def encode_mode(self, name: str, vehicle_type: int) -> tuple[int, int]:
        flags, main, sub = self._lookup(name)
        return flags, pack_custom_mode(main, sub)

    def decode_mode(self, base_mode: int, custom_mode: int, vehicle_type: int) -> str:
        if not base_mode & MODE_FLAG_CUSTOM_MODE_ENABLED:
            return f"Mode(0x{base_mode:02x})"
        main, sub = unpack_custom_mode(custom_mode)
        for name, (_flags, m, s) in _MODES.items():
            # Non-AUTO main modes ignore the sub-mode byte (POSCTL.ORBIT is still POSCTL).
            if m == main and (s == sub or main != MAIN_AUTO):
                return name
        return f"Mode(0x{custom_mode:08x})"

    def set_mode_command(self, name: str, vehicle_type: int) -> ModeCommand:
        # PX4 (and MAVSDK) put main and sub mode in separate params, not the packed word.
        _flags, main, sub = self._lookup(name)
        return ModeCommand(float(MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub))

    def mode_from_command(self, param1: float, param2: float, param3: float,
                          vehicle_type: int) -> str:
        if not int(param1) & MODE_FLAG_CUSTOM_MODE_ENABLED:
            raise UnknownModeError("DO_SET_MODE without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED is "
                                   "not supported; set param1 to 1")
        name = self.decode_mode(MODE_FLAG_CUSTOM_MODE_ENABLED,
                                pack_custom_mode(int(param2), int(param3)), vehicle_type)
        if name.startswith("Mode("):
            raise UnknownModeError(f"PX4 has no main mode {int(param2)} / sub mode {int(param3)}")
        return name

    def mode_name_for(self, intent: FlightIntent, vehicle_type: int) -> str:
        return _INTENT_MODES[intent]

    def takeoff_altitude_param_m(self, relative_altitude_m: float,
                                 home_amsl_m: float | None) -> float:
        # PX4 reads NAV_TAKEOFF param7 as AMSL; NaN means "its own default height".
        if home_amsl_m is None:
            return math.nan
        return home_amsl_m + relative_altitude_m


AUTOPILOT = PX4()
"""The PX4 conventions (an immutable singleton)."""

__all__ = ["AUTOPILOT", "MAV_AUTOPILOT_PX4", "PX4", "pack_custom_mode", "unpack_custom_mode"]


_FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})  # MAV_CMD_NAV_FENCE_*


def _fence_form(item: MissionItem) -> MissionItem:
    """A fence item as PX4 reads it back (:meth:`PX4.stored_form`)."""
    if item.command not in _FENCE_COMMANDS or item.frame not in _GLOBAL_FRAMES:
        return item
    vertex = item.command in (5001, 5002)
    param1 = float(c_uint(item.param1, 16)) if vertex else (
        0.0 if item.command == 5000 else f32(item.param1))
    return replace(item, frame=5, param1=param1, param2=0.0, param3=0.0,
                   param4=0.0, altitude_m=f32(item.altitude_m), autocontinue=False)
