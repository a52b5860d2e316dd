"""Protocol-free value types shared by the client and the simulated vehicle.

Units sit in the field names; coordinates travel as MISSION_ITEM_INT carries them
(degrees × 1e7 integers). Results are an enum plus one exception type, MAVSDK-style.

Example:
    >>> item = MissionItem(seq=0, command=16, latitude_e7=473977419, longitude_e7=85455939,
    ...                    altitude_m=40.0)
    >>> item.mission_type is MissionType.MISSION
    True
    >>> str(MissionError(MissionResult.NO_SPACE, "uploading 900 items to vehicle 1"))
    'uploading 900 items to vehicle 1: the vehicle has no space for that many items (MAV_MISSION_NO_SPACE); split the mission or raise the vehicle limit'
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: which of a vehicle's lists a transfer is about."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT codes, plus transfer outcomes that never reach the wire."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15
    # Local outcomes (not MAV_MISSION_RESULT values on the wire).
    TIMEOUT = 1000
    VERIFY_MISMATCH = 1001
    PROTOCOL_ERROR = 1002
    VEHICLE_REBOOTED = 1003


_RESULT_TEXT: dict[MissionResult, str] = {
    MissionResult.ERROR: "the vehicle reported a generic mission error (MAV_MISSION_ERROR); retry, "
    "then check the vehicle's status text",
    MissionResult.UNSUPPORTED_FRAME: "the vehicle does not support an item's coordinate frame "
    "(MAV_MISSION_UNSUPPORTED_FRAME); use relative-altitude global frames",
    MissionResult.UNSUPPORTED: "the vehicle does not support an item's command "
    "(MAV_MISSION_UNSUPPORTED); remove it or pick a command the autopilot knows",
    MissionResult.NO_SPACE: "the vehicle has no space for that many items (MAV_MISSION_NO_SPACE); "
    "split the mission or raise the vehicle limit",
    MissionResult.INVALID: "the vehicle rejected an item's parameters (MAV_MISSION_INVALID); "
    "check the item values",
    MissionResult.INVALID_SEQUENCE: "the vehicle received an item out of sequence "
    "(MAV_MISSION_INVALID_SEQUENCE); retry the upload",
    MissionResult.DENIED: "the vehicle denied the transfer (MAV_MISSION_DENIED); it may be busy "
    "or flying the mission: stop it or wait, then retry",
    MissionResult.OPERATION_CANCELLED: "the transfer was cancelled (MAV_MISSION_OPERATION_CANCELLED)",
    MissionResult.TIMEOUT: "the vehicle stopped answering during the transfer (timeout); check the "
    "link and retry",
    MissionResult.VERIFY_MISMATCH: "the mission read back differs from the one uploaded; retry the "
    "upload",
    MissionResult.PROTOCOL_ERROR: "the vehicle broke the mission protocol; retry, or report the "
    "autopilot and version",
    MissionResult.VEHICLE_REBOOTED: "the vehicle rebooted during the transfer; retry the upload",
}
for _code in range(6, 13):
    _RESULT_TEXT[MissionResult(_code)] = (
        f"the vehicle rejected an item's {MissionResult(_code).name.removeprefix('INVALID_').lower()} "
        f"(MAV_MISSION_{MissionResult(_code).name}); check the item values"
    )
del _code


def describe_mission_result(result: MissionResult) -> str:
    """A plain sentence for a mission result: what happened and what to do."""
    if result is MissionResult.ACCEPTED:
        return "accepted"
    return _RESULT_TEXT.get(result, f"mission transfer failed ({result.name})")


class MavlinkIoError(Exception):
    """Base of every error mavlink_io raises on purpose (one line: what, and what to do)."""


class TunnelFormatError(MavlinkIoError, ValueError):
    """Bytes that are not a tunnel frame or session message this code understands."""


class TunnelSetupError(MavlinkIoError, ValueError):
    """A tunnel endpoint or its retransmit policy that cannot work as asked."""


class MissionError(MavlinkIoError):
    """A mission, fence or rally transfer that did not succeed."""

    def __init__(self, result: MissionResult, context: str = "") -> None:
        self.result = result
        self.context = context
        text = describe_mission_result(result)
        super().__init__(f"{context}: {text}" if context else text)


@dataclass(frozen=True)
class MissionItem:
    """One item of a mission, fence or rally list, as MISSION_ITEM_INT carries it."""

    seq: int
    command: int
    frame: int = 6  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    latitude_e7: int = 0
    longitude_e7: int = 0
    altitude_m: float = 0.0
    autocontinue: bool = True
    current: bool = False
    mission_type: MissionType = MissionType.MISSION
