"""QGroundControl ``.plan`` files: write a vehicle's mission (reading: :mod:`.qgc_plan_reader`).

The layout follows QGroundControl's own writer (``PlanMasterController``,
``MissionController``, ``SimpleMissionItem``/``MissionItem::save``, ``GeoFenceController``,
``RallyPointController``): top level ``fileType: "Plan"``, ``version: 1``,
``groundStation``, ``mission`` (``version: 2``, ``firmwareType``, ``vehicleType``,
``cruiseSpeed``, ``hoverSpeed``, ``globalPlanAltitudeMode``, ``plannedHomePosition``
``[lat, lon, alt AMSL]``, ``items``), ``geoFence`` (``version: 2``, ``polygons`` with
``inclusion``/``polygon``/``version: 1``, ``circles``) and ``rallyPoints`` (``version: 2``,
``points``). Each item is a ``SimpleItem`` with ``command``, ``frame``, seven ``params``
(param1-4, latitude, longitude, altitude; NaN as ``null``), ``autoContinue``,
``doJumpId`` (1..N) and, for items with a position, ``Altitude``, ``AltitudeMode``
and ``AMSLAltAboveTerrain``. Keys are sorted, as Qt's QJsonObject writes them.

Example:
    >>> import pathlib, tempfile
    >>> from missions.items import MissionItem
    >>> item = MissionItem.waypoint(seq=0, latitude_deg=47.3977419, longitude_deg=8.5455939,
    ...                             relative_altitude_m=40.0)
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "copter-1.plan"
    >>> write_qgc_plan(target, [item], home=GeoPoint(47.3977, 8.5456))
    >>> json.loads(target.read_text())["mission"]["items"][0]["params"][4:]
    [47.3977419, 8.5455939, 40.0]
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from missions.files.atomic import write_text_atomically
from missions.files.common import (
    PathLike,
    check_capacity,
    check_items,
    frame_for_file,
    naming,
    oriented,
)
from missions.geodesy import GeoPoint, GeoPolygon
from missions.items import MavCmd, MavFrame, MissionItem

PLAN_FILE_VERSION = 1
MISSION_VERSION = 2
GEOFENCE_VERSION = 2
FENCE_POLYGON_VERSION = 1
RALLY_POINTS_VERSION = 2
MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_QUADROTOR = 2

# QGroundControlQmlGlobal::AltMode values.
_ALTITUDE_MODE_MIXED = 0
_ALTITUDE_MODE_RELATIVE = 1
_ALTITUDE_MODE_ABSOLUTE = 2
_ALTITUDE_MODE_TERRAIN_FRAME = 4
_ALTITUDE_MODE_BY_FILE_FRAME = {
    int(MavFrame.GLOBAL_RELATIVE_ALT): _ALTITUDE_MODE_RELATIVE,
    int(MavFrame.GLOBAL): _ALTITUDE_MODE_ABSOLUTE,
    10: _ALTITUDE_MODE_TERRAIN_FRAME,  # MAV_FRAME_GLOBAL_TERRAIN_ALT
}
# NAV commands whose x/y/z are a position with an altitude (QGC's "specifiesAltitude").
_COMMANDS_WITH_ALTITUDE = {
    int(MavCmd.NAV_WAYPOINT),
    int(MavCmd.NAV_LOITER_UNLIM),
    18,  # NAV_LOITER_TURNS
    19,  # NAV_LOITER_TIME
    int(MavCmd.NAV_LAND),
    int(MavCmd.NAV_TAKEOFF),
    31,  # NAV_LOITER_TO_ALT
    82,  # NAV_SPLINE_WAYPOINT
    84,  # NAV_VTOL_TAKEOFF
    85,  # NAV_VTOL_LAND
}


# --- writing -------------------------------------------------------------------------------


def _json_number(value: float) -> float | None:
    """QGroundControl stores NaN params (``use the current value``) as JSON null."""
    return None if math.isnan(value) else float(value)


def _simple_item(item: MissionItem, do_jump_id: int) -> dict[str, Any]:
    frame = frame_for_file(item.frame)
    saved: dict[str, Any] = {
        "autoContinue": bool(item.autocontinue),
        "command": int(item.command),
        "doJumpId": do_jump_id,
        "frame": frame,
        "params": [
            _json_number(item.param1),
            _json_number(item.param2),
            _json_number(item.param3),
            _json_number(item.param4),
            item.latitude_deg,
            item.longitude_deg,
            _json_number(item.altitude_m),
        ],
        "type": "SimpleItem",
    }
    if int(item.command) in _COMMANDS_WITH_ALTITUDE and frame in _ALTITUDE_MODE_BY_FILE_FRAME:
        saved["AMSLAltAboveTerrain"] = None  # QGC fills this in from terrain data itself
        saved["Altitude"] = _json_number(item.altitude_m)
        saved["AltitudeMode"] = _ALTITUDE_MODE_BY_FILE_FRAME[frame]
    return saved


def _fence_polygons(polygons: Sequence[GeoPolygon]) -> list[dict[str, Any]]:
    """Each polygon's exterior as an inclusion fence, each hole as an exclusion fence."""
    fences = []
    for polygon in polygons:
        for index, ring in enumerate(polygon.rings):
            fences.append(
                {
                    "inclusion": index == 0,
                    # QGC documents fence polygons as clockwise.
                    "polygon": [
                        [p.latitude_deg, p.longitude_deg]
                        for p in oriented(ring, counterclockwise=False)
                    ],
                    "version": FENCE_POLYGON_VERSION,
                }
            )
    return fences


def plan_document(
    items: Sequence[MissionItem],
    home: GeoPoint,
    *,
    home_altitude_amsl_m: float = 0.0,
    fence_polygons: Sequence[GeoPolygon] = (),
    rally_points: Sequence[tuple[GeoPoint, float]] = (),
    firmware_type: int = MAV_AUTOPILOT_PX4,
    vehicle_type: int = MAV_TYPE_QUADROTOR,
    cruise_speed_m_s: float = 15.0,
    hover_speed_m_s: float = 5.0,
    ground_station: str = "fleet-bridge",
) -> dict[str, Any]:
    """The ``.plan`` JSON object for a mission (items in flight order, home excluded).

    ``firmware_type`` / ``vehicle_type`` are MAV_AUTOPILOT / MAV_TYPE numbers;
    ``rally_points`` are (point, altitude above home in m).
    """
    check_items(items)
    saved_items = [_simple_item(item, index) for index, item in enumerate(items, start=1)]
    modes = {saved["AltitudeMode"] for saved in saved_items if "AltitudeMode" in saved}
    return {
        "fileType": "Plan",
        "geoFence": {
            "circles": [],
            "polygons": _fence_polygons(fence_polygons),
            "version": GEOFENCE_VERSION,
        },
        "groundStation": ground_station,
        "mission": {
            "cruiseSpeed": float(cruise_speed_m_s),
            "firmwareType": int(firmware_type),
            "globalPlanAltitudeMode": modes.pop() if len(modes) == 1 else _ALTITUDE_MODE_MIXED,
            "hoverSpeed": float(hover_speed_m_s),
            "items": saved_items,
            "plannedHomePosition": [
                home.latitude_deg,
                home.longitude_deg,
                float(home_altitude_amsl_m),
            ],
            "vehicleType": int(vehicle_type),
            "version": MISSION_VERSION,
        },
        "rallyPoints": {
            "points": [
                [point.latitude_deg, point.longitude_deg, float(altitude_m)]
                for point, altitude_m in rally_points
            ],
            "version": RALLY_POINTS_VERSION,
        },
        "version": PLAN_FILE_VERSION,
    }


def write_qgc_plan(
    path: PathLike,
    items: Sequence[MissionItem],
    home: GeoPoint,
    *,
    capacity_items: int | None = None,
    **plan_options: Any,
) -> None:
    """Write a QGroundControl ``.plan`` atomically; options as :func:`plan_document`.

    Raises :class:`missions.errors.MissionTooLongError` (nothing written) when
    ``len(items)`` exceeds ``capacity_items``.
    """
    with naming(str(path)):
        check_capacity(items, capacity_items)
        document = plan_document(items, home, **plan_options)
    text = json.dumps(document, indent=4, sort_keys=True, allow_nan=False) + "\n"
    write_text_atomically(path, text)
