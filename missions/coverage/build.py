"""Mission stage: the route as MAVLink mission items (plain values, no MAVLink library).

Layout, the way QGroundControl's survey item lays it out:

1. ``NAV_TAKEOFF`` at the start to ``altitude_m`` (param1: minimum pitch for a
   fixed-wing, 15°; yaw NaN = keep the autopilot's heading mode);
2. ``DO_CHANGE_SPEED`` (param1: 1 = ground speed for a multicopter, 0 = airspeed for a
   fixed-wing; param2 the speed; param3 −1 = throttle unchanged);
3. ``NAV_WAYPOINT`` for every corner of the route; at each cell's first waypoint
   ``DO_SET_CAM_TRIGG_DIST`` (distance, 0, trigger once now = 1) starts the camera, at
   its last waypoint ``DO_SET_CAM_TRIGG_DIST`` 0 stops it, so that transits between
   cells take no pictures;
4. ``NAV_RETURN_TO_LAUNCH``, or ``NAV_LAND`` at the start.

Positions are degrees × 1e7 rounded (``missions.items.deg_to_e7``) in
``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT`` (altitude relative to home); DO commands and RTL use
``MAV_FRAME_MISSION``. Waypoints that round to the position of the previous one are
dropped. Sequence numbers run 0..n-1 without a home item.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from missions.coverage.route import Route
from missions.items import MavCmd, MavFrame, MissionItem, deg_to_e7

if TYPE_CHECKING:
    from missions.geodesy import LocalFrame

FIXED_WING_TAKEOFF_PITCH_DEG = 15.0


class MissionEnd(StrEnum):
    """How the mission ends once the survey is flown."""

    RTL = "rtl"
    LAND = "land"


def build_items(
    route: Route,
    frame: LocalFrame,
    *,
    altitude_m: float,
    speed_m_s: float,
    trigger_distance_m: float | None,
    end: MissionEnd,
    fixed_wing: bool,
) -> tuple[MissionItem, ...]:
    """The mission items for ``route``; positions via ``frame`` (local metres → WGS84)."""
    latitudes, longitudes = frame.to_geodetic(route.points_m[:, 0], route.points_m[:, 1])
    lat_e7 = [deg_to_e7(float(value)) for value in np.atleast_1d(latitudes)]
    lon_e7 = [deg_to_e7(float(value)) for value in np.atleast_1d(longitudes)]
    items: list[MissionItem] = []

    def add(**fields: object) -> None:
        items.append(MissionItem(seq=len(items), **fields))  # type: ignore[arg-type]

    add(
        command=MavCmd.NAV_TAKEOFF,
        frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
        param1=FIXED_WING_TAKEOFF_PITCH_DEG if fixed_wing else 0.0,
        param4=math.nan,
        latitude_e7=lat_e7[0],
        longitude_e7=lon_e7[0],
        altitude_m=altitude_m,
    )
    add(
        command=MavCmd.DO_CHANGE_SPEED,
        frame=MavFrame.MISSION,
        param1=0.0 if fixed_wing else 1.0,
        param2=speed_m_s,
        param3=-1.0,
    )
    camera_on = {first for first, _ in route.cell_spans}
    camera_off = {last for _, last in route.cell_spans}
    previous = (lat_e7[0], lon_e7[0])
    last_index = len(route.points_m) - 1
    for index in range(1, last_index):
        position = (lat_e7[index], lon_e7[index])
        if position != previous:
            add(
                command=MavCmd.NAV_WAYPOINT,
                frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
                param4=math.nan,
                latitude_e7=position[0],
                longitude_e7=position[1],
                altitude_m=altitude_m,
            )
            previous = position
        if trigger_distance_m is not None and index in camera_on:
            add(
                command=MavCmd.DO_SET_CAM_TRIGG_DIST,
                frame=MavFrame.MISSION,
                param1=float(trigger_distance_m),
                param3=1.0,
            )
        if trigger_distance_m is not None and index in camera_off:
            add(command=MavCmd.DO_SET_CAM_TRIGG_DIST, frame=MavFrame.MISSION)
    if end == MissionEnd.LAND:
        add(
            command=MavCmd.NAV_LAND,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            param4=math.nan,
            latitude_e7=lat_e7[last_index],
            longitude_e7=lon_e7[last_index],
            altitude_m=0.0,
        )
    else:
        add(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION)
    return tuple(items)


def count_items(route: Route, trigger_distance_m: float | None) -> int:
    """How many items :func:`build_items` makes (before position rounding merges any)."""
    points = route.points_m
    steps = np.hypot(*np.diff(points[: len(points) - 1], axis=0).T)
    waypoints = int(np.count_nonzero(steps > 1e-3))
    camera = 2 * len(route.cell_spans) if trigger_distance_m is not None else 0
    return 2 + waypoints + camera + 1
