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

from mavlink_io.autopilots.base import (
    MODE_FLAG_AUTO_ENABLED,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_GUIDED_ENABLED,
    MODE_FLAG_MANUAL_INPUT_ENABLED,
    MODE_FLAG_STABILIZE_ENABLED,
    Autopilot,
    FlightIntent,
    ModeCommand,
    UnknownModeError,
)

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
