"""Mission items as plain values: MAVLink command and frame numbers, no MAVLink library.

Coordinates are stored the way MISSION_ITEM_INT carries them, degrees × 1e7 as
integers, rounded to nearest (truncation would shift every waypoint south-west by up
to 1.1 cm).

Example:
    >>> item = MissionItem.waypoint(seq=1, latitude_deg=47.3977419, longitude_deg=8.5455939,
    ...                             relative_altitude_m=40.0)
    >>> item.latitude_e7, item.longitude_e7, item.frame == MavFrame.GLOBAL_RELATIVE_ALT_INT
    (473977419, 85455939, True)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import IntEnum


class MavCmd(IntEnum):
    """The MAV_CMD numbers a survey mission uses (values from MAVLink common.xml)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_CHANGE_SPEED = 178
    DO_LAND_START = 189
    DO_SET_HOME = 179
    DO_SET_CAM_TRIGG_DIST = 206
    DO_FENCE_ENABLE = 207
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_RALLY_POINT = 5100


class MavFrame(IntEnum):
    """The MAV_FRAME numbers (MAVLink common.xml)."""

    GLOBAL = 0
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6


def deg_to_e7(value_deg: float) -> int:
    """Degrees to the integer degrees × 1e7 of MISSION_ITEM_INT, rounded to nearest."""
    return round(value_deg * 1e7)


def e7_to_deg(value_e7: int) -> float:
    """Integer degrees × 1e7 back to degrees."""
    return value_e7 / 1e7


@dataclass(frozen=True)
class MissionItem:
    """One mission item, field for field what MISSION_ITEM_INT carries.

    ``param1``..``param4`` keep the command's own meaning (see MAVLink's MAV_CMD docs);
    ``altitude_m`` is relative to home when ``frame`` is a RELATIVE_ALT frame.
    """

    seq: int
    command: int
    frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    latitude_e7: int = 0
    longitude_e7: int = 0
    altitude_m: float = 0.0
    autocontinue: bool = True
    current: bool = False

    @property
    def latitude_deg(self) -> float:
        return e7_to_deg(self.latitude_e7)

    @property
    def longitude_deg(self) -> float:
        return e7_to_deg(self.longitude_e7)

    @property
    def has_position(self) -> bool:
        """Whether the item's x/y are a position (a NAV command in a global frame)."""
        return self.frame != MavFrame.MISSION and (self.latitude_e7 != 0 or self.longitude_e7 != 0)

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    @classmethod
    def waypoint(
        cls,
        seq: int,
        latitude_deg: float,
        longitude_deg: float,
        relative_altitude_m: float,
        hold_s: float = 0.0,
        acceptance_radius_m: float = 0.0,
    ) -> MissionItem:
        return cls(
            seq=seq,
            command=MavCmd.NAV_WAYPOINT,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            param1=hold_s,
            param2=acceptance_radius_m,
            latitude_e7=deg_to_e7(latitude_deg),
            longitude_e7=deg_to_e7(longitude_deg),
            altitude_m=relative_altitude_m,
        )
