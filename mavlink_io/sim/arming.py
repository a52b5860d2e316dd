"""When each flavour refuses to arm or to change mode, with the answer and the text the
firmware sends.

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
(no position estimate before the fix, and for a while after it while the estimator
takes the GPS in: ``SimVehicleConfig.arming_delay_after_fix_s``).

Before the fix, modes that need a position are refused too. ArduCopter: "Mode change
to AUTO failed: requires position" (ArduCopter/mode.cpp: Copter::set_mode, for modes
whose ``requires_GPS()`` is true in ArduCopter/mode.h), answered MAV_RESULT_FAILED
(GCS_Common.cpp: _set_mode_common). PX4 answers TEMPORARILY_REJECTED
(Commander.cpp: a denied mode change). ArduPlane has no such check.

Example:
    >>> arm_refusal("ardupilot", 2, "AUTO", gps_fixed=True, auto_options=0)
    ArmRefusal(result=4, text='Arm: AUTO mode not armable')
    >>> arm_refusal("ardupilot", 2, "AUTO", gps_fixed=True, auto_options=1) is None
    True
    >>> arm_refusal("px4", 2, "MISSION", gps_fixed=False, auto_options=0).result
    1
    >>> mode_refusal("ardupilot", 2, "AUTO", gps_fixed=False)
    ModeRefused('requires position')
    >>> mode_refusal("ardupilot", 2, "STABILIZE", gps_fixed=False) is None
    True
"""

from __future__ import annotations

from dataclasses import dataclass

from mavlink_io.sim.vehicle_model import VehicleRefused
from mavlink_io.wire import const

FAILED = const("MAV_RESULT_FAILED")
TEMPORARILY_REJECTED = const("MAV_RESULT_TEMPORARILY_REJECTED")
AUTO_OPTIONS_ALLOW_ARMING = 1  # ArduCopter/mode.h: ModeAuto::Option::AllowArming
_COPTER_NEVER_ARMABLE = frozenset({"RTL", "LAND", "SMART_RTL", "AVOID_ADSB", "FOLLOW",
                                   "THROW", "AUTOROTATE"})
_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})
# ArduCopter/mode.h: the modes whose requires_GPS() is true (AUTO's depends on its
# current command; a mission of waypoints needs it).
_COPTER_NEEDS_POSITION = frozenset({"AUTO", "BRAKE", "CIRCLE", "DRIFT", "GUIDED", "LOITER",
                                    "POSHOLD", "RTL", "SMART_RTL", "THROW", "AVOID_ADSB",
                                    "FOLLOW", "ZIGZAG"})
_PX4_NEEDS_POSITION = frozenset({"MISSION", "LOITER", "RTL", "TAKEOFF"})


class ModeRefused(VehicleRefused):
    """A mode change the firmware refuses; ``result`` is its MAV_RESULT."""

    def __init__(self, reason: str, result: int) -> None:
        super().__init__(reason)
        self.result = result

    def __repr__(self) -> str:
        return f"ModeRefused({str(self)!r})"


@dataclass(frozen=True)
class ArmRefusal:
    """The COMMAND_ACK result and the STATUSTEXT that explains it."""

    result: int
    text: str


def arm_refusal(autopilot: str, vehicle_type: int, mode_name: str, *, gps_fixed: bool,
                auto_options: int, ready: bool | None = None) -> ArmRefusal | None:
    """Why the vehicle refuses to arm now, or None when it arms. ``ready``: the
    estimator has taken the GPS in (defaults to ``gps_fixed``)."""
    ready = gps_fixed if ready is None else ready
    if autopilot == "px4":
        if not ready:
            return ArmRefusal(TEMPORARILY_REJECTED,
                              "Arming denied: Resolve system health failures first")
        return None
    if not gps_fixed:
        return ArmRefusal(FAILED, "PreArm: GPS 1: Bad fix")
    fixed_wing = vehicle_type in _FIXED_WING_TYPES
    if not ready:
        # Copter: AP_Arming_Copter.cpp mandatory_gps_checks; Plane: AP_Arming.cpp
        # gps_checks, home not yet set by the EKF.
        return ArmRefusal(FAILED, "PreArm: AHRS: waiting for home" if fixed_wing
                          else "PreArm: Need Position Estimate")
    if fixed_wing:
        return None
    if mode_name in _COPTER_NEVER_ARMABLE or (
            mode_name == "AUTO" and not auto_options & AUTO_OPTIONS_ALLOW_ARMING):
        return ArmRefusal(FAILED, f"Arm: {mode_name} mode not armable")
    return None


def mode_refusal(autopilot: str, vehicle_type: int, mode_name: str, *,
                 gps_fixed: bool) -> ModeRefused | None:
    """Why the firmware refuses to switch to ``mode_name`` now, or None."""
    if gps_fixed:
        return None
    if autopilot == "px4":
        if mode_name in _PX4_NEEDS_POSITION:
            return ModeRefused("no global position", TEMPORARILY_REJECTED)
        return None
    if vehicle_type not in _FIXED_WING_TYPES and mode_name in _COPTER_NEEDS_POSITION:
        return ModeRefused("requires position", FAILED)
    return None
