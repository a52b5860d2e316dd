"""Survey-area and mission files: GeoJSON, KML/KMZ, QGroundControl ``.plan``, ``QGC WPL 110``.

Read a survey area with :func:`read_area` (the format from the extension, else from
the content); write each vehicle's mission with :func:`write_qgc_plan` or
:func:`write_waypoints`, and the split with :func:`write_geojson`. Every writer goes
through a temporary file and a rename, so no partial file is ever left; every error is
a one-line :class:`missions.errors.MissionsError` naming the file.

Example:
    >>> import pathlib, tempfile
    >>> area = GeoPolygon.from_lat_lon([(47.397, 8.545), (47.397, 8.555), (47.403, 8.55)])
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "area.geojson"
    >>> write_geojson(target, [VehicleShapes("copter-1", areas=(area,))])
    >>> [len(polygon.exterior) for polygon in read_area(target)]
    [3]
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from missions.errors import UnknownFormatError
from missions.files.atomic import write_text_atomically
from missions.files.common import LoadedMission, PathLike, naming, read_bytes
from missions.files.geojson import (
    VehicleShapes,
    geojson_document,
    read_geojson_area,
    write_geojson,
)
from missions.files.kml import read_kml_area
from missions.files.qgc_plan import plan_document, write_qgc_plan
from missions.files.qgc_plan_reader import read_qgc_plan_area, read_qgc_plan_mission
from missions.files.waypoints import read_waypoints, waypoints_text, write_waypoints
from missions.geodesy import GeoPolygon

_READERS_BY_SUFFIX: dict[str, Callable[[PathLike], list[GeoPolygon]]] = {
    ".geojson": read_geojson_area,
    ".kml": read_kml_area,
    ".kmz": read_kml_area,
    ".plan": read_qgc_plan_area,
}


def _sniff(path: PathLike) -> Callable[[PathLike], list[GeoPolygon]]:
    """The area reader for a file without a known extension, from its first bytes."""
    data = read_bytes(path)
    head = data[:512].lstrip(b"\xef\xbb\xbf \t\r\n")
    if head.startswith(b"PK\x03\x04") or head.startswith(b"<"):
        return read_kml_area
    if head.startswith(b"{"):
        return read_qgc_plan_area if b'"fileType"' in data else read_geojson_area
    if head.startswith(b"QGC WPL"):
        raise UnknownFormatError(
            "is a waypoint mission, not a survey area; read it with read_waypoints()"
        )
    raise UnknownFormatError(
        f"unknown survey-area format (extension {Path(path).suffix or 'none'!r}); give a "
        ".geojson, .kml, .kmz or QGroundControl .plan file"
    )


def read_area(path: PathLike) -> list[GeoPolygon]:
    """The survey area polygons in a GeoJSON, KML/KMZ or ``.plan`` file, validated.

    The reader is chosen by extension, else by sniffing the content. Raises
    :class:`missions.errors.UnknownFormatError`, ``BrokenFileError``,
    ``InvalidPolygonError`` or a geodesy error, each one line naming the file.
    """
    reader = _READERS_BY_SUFFIX.get(Path(path).suffix.lower())
    if reader is None:
        with naming(str(path)):
            reader = _sniff(path)
    return reader(path)


__all__ = [
    "LoadedMission",
    "VehicleShapes",
    "geojson_document",
    "plan_document",
    "read_area",
    "read_geojson_area",
    "read_kml_area",
    "read_qgc_plan_area",
    "read_qgc_plan_mission",
    "read_waypoints",
    "waypoints_text",
    "write_geojson",
    "write_qgc_plan",
    "write_text_atomically",
    "write_waypoints",
]
