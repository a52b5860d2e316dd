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
    UnknownModeError,
)
from mavlink_io.wire import mode_mapping_ardupilot

MAV_AUTOPILOT_ARDUPILOTMEGA = 3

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

__all__ = ["AUTOPILOT", "COPTER_TYPES", "MAV_AUTOPILOT_ARDUPILOTMEGA", "ArduPilot"]
