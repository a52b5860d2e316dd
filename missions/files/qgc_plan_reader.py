"""QGroundControl ``.plan`` files: read a mission back, or a survey area.

The mission's SimpleItems are read as they are; Survey / corridor-scan complex items are
expanded into the items QGroundControl generated for them (``TransectStyleComplexItem``
``Items``). The survey area is the plan's Survey polygons, or else its inclusion
geofence polygons; exclusion fence polygons and circles are cut out of it (as holes,
with the file's own vertices, when they sit inside).

Example:
    >>> import json
    >>> from missions.files.qgc_plan import plan_document
    >>> from missions.items import MissionItem
    >>> item = MissionItem.waypoint(seq=0, latitude_deg=47.3977419, longitude_deg=8.5455939,
    ...                             relative_altitude_m=40.0)
    >>> text = json.dumps(plan_document([item], home=GeoPoint(47.3977, 8.5456)))
    >>> parse_plan_mission(text).items == (item,)
    True
"""

from __future__ import annotations

import math
from typing import Any

from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from missions.errors import BrokenFileError, InvalidPolygonError, UnknownFormatError
from missions.files.common import (
    LoadedMission,
    PathLike,
    as_number,
    frame_from_file,
    naming,
    parse_json,
    read_text,
    validated_area,
)
from missions.files.qgc_plan import (
    GEOFENCE_VERSION,
    MISSION_VERSION,
    PLAN_FILE_VERSION,
)
from missions.geodesy import GeoPoint, GeoPolygon, LocalFrame
from missions.items import MavFrame, MissionItem, deg_to_e7

_CIRCLE_QUADRANT_SEGMENTS = 16  # a fence circle becomes a 64-gon


def _object(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise BrokenFileError(f"{where} is {type(value).__name__}, not a JSON object")
    return value


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise BrokenFileError(f"{where} is {type(value).__name__}, not a JSON list")
    return value


def _check_version(container: dict[str, Any], expected: int, where: str) -> None:
    version = container.get("version")
    if version != expected:
        raise BrokenFileError(
            f"{where} has version {version!r}; only version {expected} is read "
            "(open and save it in a current QGroundControl)"
        )


def _plan_root(text: str) -> dict[str, Any]:
    root = _object(parse_json(text, "plan file"), "top level")
    if root.get("fileType") != "Plan":
        raise UnknownFormatError(
            f"fileType is {root.get('fileType')!r}, not 'Plan'; is it a QGroundControl plan?"
        )
    _check_version(root, PLAN_FILE_VERSION, "the plan")
    return root


def _param(value: Any, where: str) -> float:
    return math.nan if value is None else as_number(value, where)


def _mission_item(saved: Any, seq: int, where: str) -> MissionItem:
    saved = _object(saved, where)
    if saved.get("type") != "SimpleItem":
        raise BrokenFileError(f"{where} has type {saved.get('type')!r}, not 'SimpleItem'")
    params = _list(saved.get("params"), f"{where} params")
    if len(params) != 7:
        raise BrokenFileError(f"{where} has {len(params)} params; QGroundControl writes 7")
    values = [_param(value, f"{where} param {k + 1}") for k, value in enumerate(params)]
    latitude_deg, longitude_deg = (0.0 if math.isnan(v) else v for v in values[4:6])
    frame = int(as_number(saved.get("frame"), f"{where} frame"))
    if frame != MavFrame.MISSION:
        with naming(where):
            GeoPoint(latitude_deg, longitude_deg)  # range and lat/lon-swap check
    auto_continue = saved.get("autoContinue")
    if not isinstance(auto_continue, bool):
        raise BrokenFileError(f"{where} autoContinue is {auto_continue!r}, not true/false")
    return MissionItem(
        seq=seq,
        command=int(as_number(saved.get("command"), f"{where} command")),
        frame=frame_from_file(frame),
        param1=values[0],
        param2=values[1],
        param3=values[2],
        param4=values[3],
        latitude_e7=deg_to_e7(latitude_deg),
        longitude_e7=deg_to_e7(longitude_deg),
        altitude_m=values[6],
        autocontinue=auto_continue,
    )


def _mission_items(mission: dict[str, Any]) -> list[MissionItem]:
    items: list[MissionItem] = []
    for index, saved in enumerate(_list(mission.get("items"), "mission items")):
        where = f"mission item {index}"
        saved = _object(saved, where)
        if saved.get("type") == "ComplexItem":
            # Survey and corridor scans keep the items QGC generated; other complex
            # items (landing patterns, structure scans) only keep their settings.
            transect = saved.get("TransectStyleComplexItem")
            if not isinstance(transect, dict) or not isinstance(transect.get("Items"), list):
                raise BrokenFileError(
                    f"{where} is a {saved.get('complexItemType')!r} complex item without "
                    "generated items; in QGroundControl convert it to waypoints and save again"
                )
            for k, generated in enumerate(transect["Items"]):
                items.append(_mission_item(generated, len(items), f"{where} generated {k}"))
        else:
            items.append(_mission_item(saved, len(items), where))
    return items


def _lat_lon_ring(value: Any, where: str) -> tuple[GeoPoint, ...]:
    points = []
    for k, pair in enumerate(_list(value, where)):
        if not isinstance(pair, list) or len(pair) < 2:
            raise BrokenFileError(f"{where} vertex {k} is {pair!r}, not [latitude, longitude]")
        with naming(f"{where} vertex {k}"):
            points.append(GeoPoint(as_number(pair[0], "latitude"), as_number(pair[1], "longitude")))
    return tuple(points)


def _fence(root: dict[str, Any]) -> tuple[list[GeoPolygon], list[GeoPolygon]]:
    """The geofence's (inclusion, exclusion) polygons; circles become 64-gons."""
    fence = root.get("geoFence")
    if fence is None:
        return [], []
    fence = _object(fence, "geoFence")
    _check_version(fence, GEOFENCE_VERSION, "geoFence")
    inclusions: list[GeoPolygon] = []
    exclusions: list[GeoPolygon] = []
    for index, saved in enumerate(_list(fence.get("polygons", []), "geoFence polygons")):
        where = f"geoFence polygon {index}"
        saved = _object(saved, where)
        with naming(where):
            polygon = GeoPolygon(exterior=_lat_lon_ring(saved.get("polygon"), "polygon"))
        (inclusions if saved.get("inclusion", True) else exclusions).append(polygon)
    for index, saved in enumerate(_list(fence.get("circles", []), "geoFence circles")):
        where = f"geoFence circle {index}"
        circle = _object(_object(saved, where).get("circle"), f"{where} circle")
        centre = _lat_lon_ring([circle.get("center")], f"{where} center")[0]
        radius_m = as_number(circle.get("radius"), f"{where} radius")
        if radius_m <= 0:
            raise BrokenFileError(f"{where} radius is {radius_m} m; it must be positive")
        frame = LocalFrame(centre)
        disc = Point(0.0, 0.0).buffer(radius_m, quad_segs=_CIRCLE_QUADRANT_SEGMENTS)
        (inclusions if saved.get("inclusion", True) else exclusions).extend(
            frame.geometry_to_geodetic(disc)
        )
    return inclusions, exclusions


def _without(areas: list[GeoPolygon], exclusions: list[GeoPolygon]) -> list[GeoPolygon]:
    """The areas minus the exclusion zones: exactly as holes when they nest cleanly."""
    if not exclusions or not areas:
        return areas
    frame = LocalFrame.for_polygons(areas + exclusions)
    excluded = [frame.polygon_to_local(zone) for zone in exclusions]
    result: list[GeoPolygon] = []
    for area in areas:
        shape = frame.polygon_to_local(area)
        touching = [k for k, zone in enumerate(excluded) if shape.intersects(zone)]
        if not touching:
            result.append(area)
            continue
        candidate = GeoPolygon(
            exterior=area.exterior,
            holes=(*area.holes, *(exclusions[k].exterior for k in touching)),
        )
        try:
            # Keeps the file's own vertices when every zone sits inside, apart.
            frame.polygon_to_local(candidate)
            result.append(candidate)
        except InvalidPolygonError:
            cut: BaseGeometry = shape
            for k in touching:
                cut = cut.difference(excluded[k])
            result.extend(frame.geometry_to_geodetic(cut))
    return result


def _survey_polygons(mission: dict[str, Any]) -> list[GeoPolygon]:
    polygons = []
    for index, saved in enumerate(_list(mission.get("items", []), "mission items")):
        if isinstance(saved, dict) and str(saved.get("complexItemType", "")).lower() == "survey":
            where = f"mission item {index} (survey)"
            with naming(where):
                polygons.append(GeoPolygon(exterior=_lat_lon_ring(saved.get("polygon"), "polygon")))
    return polygons


def parse_plan_area(text: str) -> list[GeoPolygon]:
    """Survey polygons of a plan (else its inclusion fences), minus exclusion fences."""
    root = _plan_root(text)
    mission = _object(root.get("mission", {}), "mission")
    inclusions, exclusions = _fence(root)
    areas = _survey_polygons(mission) or inclusions
    if not areas:
        raise BrokenFileError(
            "holds no Survey polygon and no inclusion geofence; draw the survey area in "
            "QGroundControl as a Survey or a fence polygon"
        )
    return validated_area(_without(areas, exclusions))


def read_qgc_plan_area(path: PathLike) -> list[GeoPolygon]:
    """The survey area of a ``.plan`` file (see :func:`parse_plan_area`), validated."""
    with naming(str(path)):
        return parse_plan_area(read_text(path))


def parse_plan_mission(text: str) -> LoadedMission:
    """The mission of a ``.plan`` (items seq 0..N-1, home, geofence)."""
    root = _plan_root(text)
    mission = _object(root.get("mission"), "mission")
    _check_version(mission, MISSION_VERSION, "mission")
    home = _list(mission.get("plannedHomePosition"), "mission plannedHomePosition")
    if len(home) != 3:
        raise BrokenFileError("plannedHomePosition must be [latitude, longitude, altitude]")
    with naming("plannedHomePosition"):
        home_point = GeoPoint(as_number(home[0], "latitude"), as_number(home[1], "longitude"))
    inclusions, exclusions = _fence(root)
    return LoadedMission(
        items=tuple(_mission_items(mission)),
        home=home_point,
        home_altitude_amsl_m=as_number(home[2], "plannedHomePosition altitude"),
        fence_polygons=tuple(_without(inclusions, exclusions)),
    )


def read_qgc_plan_mission(path: PathLike) -> LoadedMission:
    """Read the mission of a QGroundControl ``.plan`` file; errors name the file."""
    with naming(str(path)):
        return parse_plan_mission(read_text(path))
