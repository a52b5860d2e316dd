"""Firmware mode names <-> the simulator's behaviours, through the autopilot modules.

The names and their encoding come from :mod:`mavlink_io.autopilots` (the same module a
ground station uses), so the simulated ArduPilot says ``AUTO`` and the simulated PX4
says ``MISSION`` for the same behaviour. Modes that are no intent of ours (``ALT_HOLD``,
``ALTCTL``, ...) fly as :attr:`Behaviour.MANUAL`: hover in place.

Example:
    >>> from mavlink_io.autopilots import autopilot_named
    >>> behaviour_for_mode(autopilot_named("px4"), "MISSION", 2)
    <Behaviour.MISSION: 'mission'>
    >>> mode_for_behaviour(autopilot_named("ardupilot"), Behaviour.RETURN, 2)
    'RTL'
"""

from __future__ import annotations

from mavlink_io.autopilots import Autopilot, FlightIntent, UnknownModeError
from mavlink_io.sim.vehicle_model import Behaviour

# Search order matters where a firmware uses one mode for two intents: ArduPilot's
# GUIDED is both GUIDED and TAKEOFF, PX4's LOITER both HOLD and GUIDED.
_INTENTS: tuple[tuple[FlightIntent, Behaviour], ...] = (
    (FlightIntent.MISSION, Behaviour.MISSION),
    (FlightIntent.HOLD, Behaviour.HOLD),
    (FlightIntent.RETURN, Behaviour.RETURN),
    (FlightIntent.LAND, Behaviour.LAND),
    (FlightIntent.GUIDED, Behaviour.GUIDED),
    (FlightIntent.TAKEOFF, Behaviour.TAKEOFF),
    (FlightIntent.MANUAL, Behaviour.MANUAL),
)


def behaviour_for_mode(autopilot: Autopilot, mode_name: str, vehicle_type: int) -> Behaviour:
    for intent, behaviour in _INTENTS:
        try:
            if autopilot.mode_name_for(intent, vehicle_type) == mode_name:
                return behaviour
        except UnknownModeError:
            continue
    return Behaviour.MANUAL


def mode_for_behaviour(autopilot: Autopilot, behaviour: Behaviour, vehicle_type: int) -> str:
    for intent, b in _INTENTS:
        if b is behaviour:
            try:
                return autopilot.mode_name_for(intent, vehicle_type)
            except UnknownModeError:
                break
    return autopilot.mode_name_for(FlightIntent.MANUAL, vehicle_type)


def takeoff_is_own_mode(autopilot: Autopilot, vehicle_type: int) -> bool:
    """PX4 takes off in a TAKEOFF mode; ArduPilot Copter takes off from GUIDED."""
    try:
        return (autopilot.mode_name_for(FlightIntent.TAKEOFF, vehicle_type)
                != autopilot.mode_name_for(FlightIntent.GUIDED, vehicle_type))
    except UnknownModeError:
        return False
