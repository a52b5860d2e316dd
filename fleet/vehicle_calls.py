"""Every call the run makes to get a vehicle ready, start it, bring it back, and set its
signing key: one function each, so each has one place to change.

Each is the client's own call (``Vehicle.wait_ready``, ``vehicle.action.start_survey``,
``vehicle.signing.provision``), wrapped here so the run has one place per call.
"""

from __future__ import annotations

from enum import StrEnum

from mavlink_io.autopilots import FlightIntent
from mavlink_io.vehicle import Vehicle, VehicleNotReadyError
from missions.geodesy import GeoPoint

#: HEARTBEAT.system_status values meaning the autopilot is in a failsafe (MAV_STATE).
MAV_STATE_CRITICAL = 5
MAV_STATE_EMERGENCY = 6


class OnExit(StrEnum):
    """What a run that gives up (timeout, interrupt, error, stall) does with a vehicle
    still in the air."""

    RTL = "rtl"
    HOLD = "hold"
    LAND = "land"
    NONE = "none"


_INTENT_FOR = {OnExit.RTL: FlightIntent.RETURN, OnExit.HOLD: FlightIntent.HOLD,
               OnExit.LAND: FlightIntent.LAND}


class NotReady(Exception):
    """A vehicle that answered but is not usable yet (the reason says what is missing)."""


def make_ready(vehicle: Vehicle, timeout_s: float) -> GeoPoint:
    """Wait until ``vehicle`` can take part (a 3D fix, a healthy estimator, home set, a
    position that is not (0, 0): :meth:`mavlink_io.vehicle.Vehicle.wait_ready`); its
    position. Raises :class:`NotReady` with the vehicle's first problem."""
    try:
        vehicle.wait_ready(timeout_s)
    except VehicleNotReadyError as exc:
        raise NotReady(str(exc)) from None
    pos = vehicle.telemetry.position
    if pos is None:  # ready implies a position; a reboot in between takes it away again
        raise NotReady(f"vehicle {vehicle.system_id}: its position went away")
    return GeoPoint(pos.latitude_deg, pos.longitude_deg)


def start_survey(vehicle: Vehicle, deadline_s: float) -> None:
    """Arm and fly the uploaded mission from its first item, with the autopilot's own
    start sequence (ArduCopter GUIDED, arm, MISSION_START; ArduPlane AUTO, arm; PX4
    MISSION, arm, MISSION_START), temporary refusals retried until ``deadline_s`` from
    now; a final refusal raises a CommandError quoting the vehicle's status text."""
    vehicle.action.start_survey(timeout_s=deadline_s)


def resume_survey(vehicle: Vehicle) -> None:
    """Go on with a replaced mission in the air: from user item 1 (past the takeoff)."""
    vehicle.action.set_current_item(1)
    vehicle.action.start_mission()


def mode_for(vehicle: Vehicle, intent: FlightIntent) -> str:
    return vehicle.autopilot.mode_name_for(intent, vehicle.vehicle_type)


def recall(vehicle: Vehicle, how: OnExit) -> str | None:
    """Take ``vehicle`` off its mission as ``how`` says; the mode asked for (None: none)."""
    intent = _INTENT_FOR.get(how)
    if intent is None:
        return None
    return vehicle.action.set_intent(intent)


def wait_mode(vehicle: Vehicle, mode: str, timeout_s: float) -> bool:
    """Whether the vehicle's heartbeat reports ``mode`` within ``timeout_s``."""
    return vehicle.telemetry.wait_for(lambda t: t.mode == mode, timeout_s)


def in_failsafe(vehicle: Vehicle) -> str | None:
    """Why the vehicle's own heartbeat says it is in a failsafe, or None.

    A failsafe shows as the autopilot's CRITICAL/EMERGENCY system status, or as its
    return or land mode; the caller decides whether that mode was asked for.
    """
    state = vehicle.telemetry.flight_state
    if state is None:
        return None
    if state.system_status in (MAV_STATE_CRITICAL, MAV_STATE_EMERGENCY):
        return f"system status {'CRITICAL' if state.system_status == 5 else 'EMERGENCY'}"
    if state.mode in (mode_for(vehicle, FlightIntent.RETURN), mode_for(vehicle, FlightIntent.LAND)):
        return f"mode {state.mode}"
    return None


def send_signing_key(vehicle: Vehicle, key: bytes) -> None:
    """Give the vehicle a signing key over SETUP_SIGNING, or clear it with 32 zero bytes
    (ArduPilot's GCS_Signing.cpp: handle_setup_signing); confirmed by the vehicle's next
    heartbeat (signed, or unsigned after a clear). Raises SigningSetupError."""
    if len(key) != 32:
        raise ValueError(f"a signing key is 32 bytes, got {len(key)}")
    if key == bytes(32):
        vehicle.signing.clear()
    else:
        vehicle.signing.provision(key)
