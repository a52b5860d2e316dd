"""What every survey/mission file reader and writer shares: errors naming the file,
area validation, frame conventions, the capacity check and the loaded-mission value.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from missions.errors import (
    BrokenFileError,
    MissionFileError,
    MissionsError,
    MissionTooLongError,
)
from missions.geodesy import GeoPoint, GeoPolygon, LocalFrame
from missions.items import MavFrame, MissionItem

PathLike = str | os.PathLike[str]

# Files hold float degrees, so they carry the plain global frames (what QGroundControl
# and Mission Planner write); our items carry degrees × 1e7 like MISSION_ITEM_INT and
# so use the *_INT frames. Writers map one way, readers the other.
_GLOBAL_TERRAIN_ALT = 10
_GLOBAL_TERRAIN_ALT_INT = 11
_INT_TO_FILE_FRAME = {
    int(MavFrame.GLOBAL_INT): int(MavFrame.GLOBAL),
    int(MavFrame.GLOBAL_RELATIVE_ALT_INT): int(MavFrame.GLOBAL_RELATIVE_ALT),
    _GLOBAL_TERRAIN_ALT_INT: _GLOBAL_TERRAIN_ALT,
}
_FILE_TO_INT_FRAME = {plain: integer for integer, plain in _INT_TO_FILE_FRAME.items()}


def frame_for_file(frame: int) -> int:
    """The frame number a mission file stores for an item's frame (``6`` → ``3``)."""
    return _INT_TO_FILE_FRAME.get(int(frame), int(frame))


def frame_from_file(frame: int) -> int:
    """The item frame for a frame number read from a mission file (``3`` → ``6``)."""
    return _FILE_TO_INT_FRAME.get(int(frame), int(frame))


@dataclass(frozen=True)
class LoadedMission:
    """A mission read back from a file: items in flight order, seq 0..N-1, home apart.

    The numbering is :class:`missions.mission.SurveyMission`'s (no home item); the
    files themselves number the items 1..N after home (row 0 / ``plannedHomePosition``).

    ``fence_polygons`` holds a ``.plan``'s geofence (inclusion polygons, exclusion
    polygons inside them as holes); waypoint text files have none.
    """

    items: tuple[MissionItem, ...]
    home: GeoPoint
    home_altitude_amsl_m: float = 0.0
    fence_polygons: tuple[GeoPolygon, ...] = ()


@contextmanager
def naming(prefix: str) -> Iterator[None]:
    """Prefix any :class:`MissionsError` raised inside with ``prefix: `` (file, feature...)."""
    try:
        yield
    except MissionsError as error:
        raise type(error)(f"{prefix}: {error}") from None


def read_text(path: PathLike) -> str:
    """A file's UTF-8 text; errors do not name the file (wrap the caller in :func:`naming`)."""
    return decode_text(read_bytes(path))


def read_bytes(path: PathLike) -> bytes:
    """A file's bytes, or a one-line :class:`MissionFileError` (without the path) saying why not."""
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise MissionFileError("no such file; check the path") from None
    except IsADirectoryError:
        raise MissionFileError("is a folder, not a file; give the file inside it") from None
    except OSError as error:
        raise MissionFileError(f"cannot read ({error.strerror or error})") from None


def decode_text(data: bytes) -> str:
    """UTF-8 (with or without BOM) to text, or a :class:`BrokenFileError`."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise BrokenFileError(
            f"not UTF-8 text (bad byte at offset {error.start}); is it a binary or zipped file?"
        ) from None


def parse_json(text: str, what: str) -> Any:
    """Parse JSON; a syntax error becomes a :class:`BrokenFileError` with line and column."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise BrokenFileError(
            f"not valid JSON ({error.msg} at line {error.lineno} column {error.colno}); "
            f"repair the {what} or export it again"
        ) from None


def as_number(value: Any, where: str) -> float:
    """A JSON/XML value that must be a finite number (bool is not)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BrokenFileError(f"{where} is {value!r}, not a number")
    number = float(value)
    if not np.isfinite(number):
        raise BrokenFileError(f"{where} is {value!r}, not a finite number")
    return number


def validated_area(polygons: Sequence[GeoPolygon]) -> list[GeoPolygon]:
    """Check the polygons read from a file make one valid area; return them as a list.

    Raises :class:`BrokenFileError` when there is none, the geodesy errors for swapped or
    out-of-range coordinates, and :class:`InvalidPolygonError` for self-intersections.
    """
    polygons = list(polygons)
    if not polygons:
        raise BrokenFileError("holds no polygon; give the survey area as a polygon")
    frame = LocalFrame.for_polygons(polygons)
    for index, polygon in enumerate(polygons):
        with naming(f"polygon {index}"):
            frame.polygon_to_local(polygon)
    return polygons


def signed_area_deg2(ring: Sequence[GeoPoint]) -> float:
    """Shoelace area in (longitude, latitude) degrees: > 0 when counter-clockwise.

    Only the sign is used (ring orientation), which the plate carrée keeps for any area
    small enough for one local frame.
    """
    longitudes = np.array([p.longitude_deg for p in ring])
    latitudes = np.array([p.latitude_deg for p in ring])
    return 0.5 * float(
        np.dot(longitudes, np.roll(latitudes, -1)) - np.dot(latitudes, np.roll(longitudes, -1))
    )


def oriented(ring: Sequence[GeoPoint], counterclockwise: bool) -> tuple[GeoPoint, ...]:
    """The ring in the asked orientation (reversed if needed)."""
    is_counterclockwise = signed_area_deg2(ring) > 0
    return tuple(ring) if is_counterclockwise == counterclockwise else tuple(reversed(ring))


def check_capacity(items: Sequence[MissionItem], capacity_items: int | None) -> None:
    """Refuse a mission longer than the vehicle's stated capacity, before any file is touched."""
    if capacity_items is None:
        return
    if capacity_items < 1:
        raise ValueError(f"capacity_items must be at least 1, got {capacity_items}")
    if len(items) > capacity_items:
        raise MissionTooLongError(
            f"the mission has {len(items)} items but the vehicle holds at most {capacity_items}; "
            "split the area, widen the spacing or use a vehicle with more mission storage"
        )


def check_items(items: Sequence[MissionItem]) -> None:
    """A mission to write must have items (a file with none is refused by ground stations)."""
    if not items:
        raise MissionsError("the mission has no items; plan the mission before writing it")
    for index, item in enumerate(items):
        if not isinstance(item, MissionItem):
            raise TypeError(f"item {index} is a {type(item).__name__}, not a MissionItem")
