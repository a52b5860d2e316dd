"""When each flavour refuses to arm, with the answer and the text the firmware sends.

ArduPilot (Copter and Plane) runs its pre-arm checks, then its arm checks
(libraries/AP_Arming/AP_Arming.cpp: AP_Arming::arm); a failure is answered
MAV_RESULT_FAILED (GCS_Common.cpp: handle_command_component_arm_disarm) after a
STATUSTEXT at CRITICAL severity tagged "PreArm: " or "Arm: " (AP_Arming::check_failed):

- no 3D fix: "PreArm: GPS 1: Bad fix" (AP_Arming::gps_checks);
- ArduCopter in a mode that does not allow arming: "Arm: AUTO mode not armable"
  (ArduCopter/AP_Arming_Copter.cpp: arm_checks, ``flightmode->allows_arming``). AUTO
  allows it only with AUTO_OPTIONS bit 0 (ArduCopter/mode_auto.cpp:
  ModeAuto::allows_arming, Option::AllowArming); RTL, LAND, SMART_RTL, AVOID_ADSB,
  FOLLOW, THROW and AUTOROTATE never do (ArduCopter/mode.h).
- ArduPlane arms in AUTO (ArduPlane/mode.cpp: Mode::_pre_arm_checks refuses only
  non-VTOL modes on a quadplane; AP_Arming_Plane.cpp has no mode rule).

PX4 answers a denied arm with MAV_RESULT_TEMPORARILY_REJECTED
(src/modules/commander/Commander.cpp: handle_command, ``arming_res == TRANSITION_DENIED``),
with "Arming denied: ..." as the reason, until its health and arming checks pass
(no position estimate before the fix).

Example:
    >>> arm_refusal("ardupilot", 2, "AUTO", gps_fixed=True, auto_options=0)
    ArmRefusal(result=4, text='Arm: AUTO mode not armable')
    >>> arm_refusal("ardupilot", 2, "AUTO", gps_fixed=True, auto_options=1) is None
    True
    >>> arm_refusal("px4", 2, "MISSION", gps_fixed=False, auto_options=0).result
    1
"""

from __future__ import annotations

from dataclasses import dataclass

from mavlink_io.wire import const

FAILED = const("MAV_RESULT_FAILED")
TEMPORARILY_REJECTED = const("MAV_RESULT_TEMPORARILY_REJECTED")
AUTO_OPTIONS_ALLOW_ARMING = 1  # ArduCopter/mode.h: ModeAuto::Option::AllowArming
_COPTER_NEVER_ARMABLE = frozenset({"RTL", "LAND", "SMART_RTL", "AVOID_ADSB", "FOLLOW",
                                   "THROW", "AUTOROTATE"})
_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})


@dataclass(frozen=True)
class ArmRefusal:
    """The COMMAND_ACK result and the STATUSTEXT that explains it."""

    result: int
    text: str


def arm_refusal(autopilot: str, vehicle_type: int, mode_name: str, *, gps_fixed: bool,
                auto_options: int) -> ArmRefusal | None:
    """Why the vehicle refuses to arm now, or None when it arms."""
    if autopilot == "px4":
        if not gps_fixed:
            return ArmRefusal(TEMPORARILY_REJECTED,
                              "Arming denied: Resolve system health failures first")
        return None
    if not gps_fixed:
        return ArmRefusal(FAILED, "PreArm: GPS 1: Bad fix")
    if vehicle_type in _FIXED_WING_TYPES:
        return None
    if mode_name in _COPTER_NEVER_ARMABLE or (
            mode_name == "AUTO" and not auto_options & AUTO_OPTIONS_ALLOW_ARMING):
        return ArmRefusal(FAILED, f"Arm: {mode_name} mode not armable")
    return None
