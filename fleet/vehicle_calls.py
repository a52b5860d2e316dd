"""Every call the run makes to get a vehicle ready, start it, bring it back, and set its
signing key: one function each, so each has one place to change.

Today they use what :mod:`mavlink_io` offers (a heartbeat and a position wait; set mode,
arm, MISSION_START; SETUP_SIGNING sent as a message). The client's richer calls
(``Vehicle.wait_ready``, ``vehicle.action.start_survey``, ``vehicle.signing.provision``)
replace the bodies here, and only here.
"""

from __future__ import annotations

import time
from enum import StrEnum

from mavlink_io.autopilots import FlightIntent
from mavlink_io.vehicle import Vehicle
from mavlink_io.wire import signing_timestamp_now
from missions.geodesy import GeoPoint

#: HEARTBEAT.system_status values meaning the autopilot is in a failsafe (MAV_STATE).
MAV_STATE_CRITICAL = 5
MAV_STATE_EMERGENCY = 6
#: SETUP_SIGNING carries no acknowledgement (MAVLink common.xml), so it is sent a few
#: times; ArduPilot saves and applies each copy (GCS_Signing.cpp: handle_setup_signing).
SETUP_SIGNING_COPIES = 3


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
    """Wait until ``vehicle`` can take part; its position. Raises :class:`NotReady`.

    Switch to ``vehicle.wait_ready(timeout_s)`` (3D fix, healthy estimator, home set,
    no (0, 0)) once the client has it.
    """
    if not vehicle.telemetry.wait_for(lambda t: t.position is not None, timeout_s):
        raise NotReady("no position within the connect timeout")
    pos = vehicle.telemetry.position
    assert pos is not None
    return GeoPoint(pos.latitude_deg, pos.longitude_deg)


def start_survey(vehicle: Vehicle, deadline_s: float) -> None:
    """Arm and fly the uploaded mission from its first item.

    Switch to ``vehicle.action.start_survey(deadline_s)`` (the per-autopilot start
    sequence that retries temporary refusals and reports STATUSTEXT) once it exists.
    """
    del deadline_s  # the present sequence does not retry
    vehicle.action.set_intent(FlightIntent.MISSION)
    vehicle.action.arm()
    vehicle.action.start_mission()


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
    """Give the vehicle a signing key over SETUP_SIGNING (32 zero bytes and a zero
    timestamp clear it: ArduPilot's GCS_Signing.cpp, load_signing_key).

    Switch to ``vehicle.signing.provision(key)`` / ``.clear()`` once the client has them.
    """
    if len(key) != 32:
        raise ValueError(f"a signing key is 32 bytes, got {len(key)}")
    clearing = key == bytes(32)
    timestamp = 0 if clearing else signing_timestamp_now()
    for _ in range(SETUP_SIGNING_COPIES):
        vehicle.send("SETUP_SIGNING", target_system=vehicle.system_id,
                     target_component=vehicle.component_id, secret_key=list(key),
                     initial_timestamp=timestamp)
        time.sleep(0.05)
