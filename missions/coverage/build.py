"""Mission stage: the route as MAVLink mission items (plain values, no MAVLink library).

Layout, the way QGroundControl's survey item lays it out:

1. ``NAV_TAKEOFF`` at the start to ``altitude_m`` (param1: minimum pitch for a
   fixed-wing, 15°; yaw NaN = keep the autopilot's heading mode);
2. ``DO_CHANGE_SPEED`` (param1: 1 = ground speed for a multicopter, 0 = airspeed for a
   fixed-wing; param2 the speed; param3 −1 = throttle unchanged);
3. ``NAV_WAYPOINT`` for every corner of the route (param2: the acceptance radius the
   flight model gives it, :meth:`missions.flight_model.MultirotorModel.acceptance_radii_m`;
   0 = the autopilot's own, all but a PX4 multicopter); at each cell's first waypoint
   ``DO_SET_CAM_TRIGG_DIST`` (distance, 0, trigger once now = 1) starts the camera, at
   its last waypoint ``DO_SET_CAM_TRIGG_DIST`` 0 stops it, so that transits between
   cells take no pictures;
4. the end (:class:`MissionEnd`, :func:`mission_end_for`):

   * ``rtl``: ``NAV_RETURN_TO_LAUNCH``. A multicopter lands at home; ArduPlane's RTL
     loiters over home for good (``ArduPlane/mode_rtl.cpp``), so a fixed wing should
     end with ``land`` or ``loiter``.
   * ``land``: a multicopter's ``NAV_LAND`` at the start. A fixed wing's landing
     sequence: a ``NAV_WAYPOINT`` at the start of the approach ``approach_m`` before
     home at the survey altitude, then ``NAV_LAND`` at home; with ``land_start`` a
     ``DO_LAND_START`` marker first (ArduPlane jumps there on RTL,
     ``AP_Mission::jump_to_landing_sequence``). The marker is off by default: with the
     stock ``RTL_AUTOLAND`` 0 a mission holding it fails ArduPlane's arming checks
     (``ArduPlane/AP_Arming_Plane.cpp``: ``AP_Arming_Plane::mission_checks``); set it
     only on a vehicle with ``RTL_AUTOLAND`` 1 or 2. With no wind known the approach runs along the last leg home (the
     vehicle arrives lined up, no turn), ``approach_m`` defaults to
     :data:`DEFAULT_GLIDE_RATIO` × the altitude (≈ 7° of glide slope).
   * ``loiter``: ``NAV_LOITER_UNLIM`` over home at the survey altitude (radius 0 = the
     autopilot's ``WP_LOITER_RAD``): the mission's last item, reached when home is.

Positions are degrees × 1e7 rounded (``missions.items.deg_to_e7``) in
``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT`` (altitude relative to home); DO commands and RTL use
``MAV_FRAME_MISSION``. Waypoints that round to the position of the previous one are
dropped. Sequence numbers run 0..n-1 without a home item.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from missions.coverage.route import Route
from missions.items import MavCmd, MavFrame, MissionItem, deg_to_e7

if TYPE_CHECKING:
    from missions.flight_model import FlightModel
    from missions.geodesy import LocalFrame

FIXED_WING_TAKEOFF_PITCH_DEG = 15.0
DEFAULT_GLIDE_RATIO = 8.0
"""A fixed wing's default approach: 8 m along per metre of altitude (about 7°)."""


class MissionEnd(StrEnum):
    """How the mission ends once the survey is flown."""

    RTL = "rtl"
    LAND = "land"
    LOITER = "loiter"


@dataclass(frozen=True)
class MissionEnding:
    """The end sequence in local metres: its kind and, for a fixed wing's landing, where
    the approach starts and how much longer than the last leg home it is."""

    end: MissionEnd
    fixed_wing: bool
    home_m: tuple[float, float]
    approach_start_m: tuple[float, float] | None = None
    approach_m: float = 0.0
    approach_beyond_last_leg_m: float = 0.0
    land_start: bool = False

    @property
    def item_count(self) -> int:
        return 1 + (self.approach_start_m is not None) + self.land_start


def mission_end_for(route: Route, end: MissionEnd, *, fixed_wing: bool, altitude_m: float,
                    approach_m: float | None = None, land_start: bool = False) -> MissionEnding:
    """Where the end sequence of ``route`` goes (see the module docstring)."""
    points = route.points_m
    home = (float(points[-1, 0]), float(points[-1, 1]))
    if not (fixed_wing and end == MissionEnd.LAND):
        return MissionEnding(end, fixed_wing, home)
    length = DEFAULT_GLIDE_RATIO * altitude_m if approach_m is None else approach_m
    # The last leg that is not zero long gives the direction home.
    steps = np.hypot(*np.diff(points, axis=0).T)
    index = int(np.nonzero(steps > 1e-6)[0][-1]) if np.any(steps > 1e-6) else None
    if index is None:
        direction, last_leg = np.array([1.0, 0.0]), 0.0
    else:
        direction = (points[index + 1] - points[index]) / steps[index]
        last_leg = float(steps[index])
    start = np.asarray(home) - length * direction
    return MissionEnding(end, fixed_wing, home, (float(start[0]), float(start[1])), length,
                         max(0.0, length - last_leg), land_start)


def end_time_s(ending: MissionEnding, model: FlightModel, altitude_m: float) -> float:
    """Seconds the end adds once the vehicle is back over home.

    A multicopter descends and lands (RTL or LAND; a loiter is done on arrival). A
    fixed wing descends along its approach, which lies on the way home; an approach
    longer than the last leg costs the run back out, a turn and the run in again.
    """
    if not ending.fixed_wing:
        if ending.end == MissionEnd.LOITER:
            return 0.0
        if ending.end == MissionEnd.RTL:
            return model.return_time_s(altitude_m)
        return model.descent_time_s(altitude_m)
    if ending.approach_start_m is None:
        return 0.0
    extra = ending.approach_beyond_last_leg_m
    turn = math.pi * model.turn_radius_m if extra > 0.0 else 0.0
    return (2.0 * extra + turn) / model.speed_m_s


def build_items(
    route: Route,
    frame: LocalFrame,
    *,
    altitude_m: float,
    speed_m_s: float,
    trigger_distance_m: float | None,
    ending: MissionEnding,
    fixed_wing: bool,
    acceptance_radii_m: np.ndarray | None = None,
) -> tuple[MissionItem, ...]:
    """The mission items for ``route``; positions via ``frame`` (local metres → WGS84).

    ``acceptance_radii_m`` (one per route point, metres; None: all 0) goes into each
    waypoint's param2."""
    radii = np.zeros(len(route.points_m)) if acceptance_radii_m is None else \
        np.asarray(acceptance_radii_m, dtype=float)
    if radii.shape != (len(route.points_m),):
        raise ValueError(f"acceptance_radii_m needs one radius per route point "
                         f"({len(route.points_m)}), got shape {radii.shape}")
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
                param2=float(radii[index]),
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
    if ending.end == MissionEnd.LAND and ending.approach_start_m is not None:
        approach_lat, approach_lon = frame.to_geodetic(*ending.approach_start_m)
        approach = (deg_to_e7(float(approach_lat)), deg_to_e7(float(approach_lon)))
        if ending.land_start:
            add(command=MavCmd.DO_LAND_START, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
                latitude_e7=approach[0], longitude_e7=approach[1], altitude_m=0.0)
        add(command=MavCmd.NAV_WAYPOINT, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            param4=math.nan, latitude_e7=approach[0], longitude_e7=approach[1],
            altitude_m=altitude_m)
    if ending.end == MissionEnd.LAND:
        add(
            command=MavCmd.NAV_LAND,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            param4=math.nan,
            latitude_e7=lat_e7[last_index],
            longitude_e7=lon_e7[last_index],
            altitude_m=0.0,
        )
    elif ending.end == MissionEnd.LOITER:
        add(
            command=MavCmd.NAV_LOITER_UNLIM,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            param4=math.nan,
            latitude_e7=lat_e7[last_index],
            longitude_e7=lon_e7[last_index],
            altitude_m=altitude_m,
        )
    else:
        add(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION)
    return tuple(items)


def count_items(route: Route, trigger_distance_m: float | None,
                ending: MissionEnding | None = None) -> int:
    """How many items :func:`build_items` makes (before position rounding merges any)."""
    points = route.points_m
    steps = np.hypot(*np.diff(points[: len(points) - 1], axis=0).T)
    waypoints = int(np.count_nonzero(steps > 1e-3))
    camera = 2 * len(route.cell_spans) if trigger_distance_m is not None else 0
    return 2 + waypoints + camera + (1 if ending is None else ending.item_count)
