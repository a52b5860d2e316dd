"""One module per autopilot firmware, each the one place for that firmware's quirks.

Example:
    >>> autopilot_for(12).name, autopilot_for(12).mission_home_at_seq0
    ('px4', False)
    >>> autopilot_for(3).mission_home_at_seq0
    True
"""

from __future__ import annotations

from mavlink_io.autopilots import ardupilot, px4
from mavlink_io.autopilots.base import (
    Autopilot,
    FlightIntent,
    ModeCommand,
    StartSequence,
    StreamRequest,
    UnknownModeError,
)
from mavlink_io.types import MavlinkIoError


class UnknownAutopilotError(MavlinkIoError, ValueError):
    """An autopilot name we have no module for."""

_BY_ID: dict[int, Autopilot] = {
    ardupilot.MAV_AUTOPILOT_ARDUPILOTMEGA: ardupilot.AUTOPILOT,
    px4.MAV_AUTOPILOT_PX4: px4.AUTOPILOT,
}
_BY_NAME = {ap.name: ap for ap in _BY_ID.values()}


def autopilot_for(mav_autopilot: int) -> Autopilot:
    """The conventions for a heartbeat's MAV_AUTOPILOT value.

    Firmware we have no module for (MAV_AUTOPILOT_GENERIC = 0 from MAVSDK's autopilot
    server, say) follows the plain MAVLink spec, which is what PX4 does: no home slot,
    and PX4's mode encoding is the one generic tools expect.
    """
    return _BY_ID.get(int(mav_autopilot), px4.AUTOPILOT)


def autopilot_named(name: str) -> Autopilot:
    """The conventions by name (``"ardupilot"`` or ``"px4"``), e.g. from a config file."""
    try:
        return _BY_NAME[name.strip().lower()]
    except KeyError:
        raise UnknownAutopilotError(
            f"unknown autopilot {name!r}; use one of {', '.join(sorted(_BY_NAME))}"
        ) from None


__all__ = ["Autopilot", "FlightIntent", "ModeCommand", "StartSequence", "StreamRequest",
           "UnknownAutopilotError", "UnknownModeError",
           "autopilot_for", "autopilot_named"]
