"""GeoJSON (RFC 7946): read a survey area, write each vehicle's sub-areas and path.

Reading accepts Polygon, MultiPolygon, GeometryCollection, Feature and
FeatureCollection, with holes; other geometries (the paths we write ourselves, points)
are skipped. Positions are ``[longitude, latitude(, altitude)]`` as the RFC says.

Writing gives one FeatureCollection: per vehicle a (Multi)Polygon feature for its
sub-areas and a LineString feature for its path, both with a ``vehicle`` property.
Rings are written closed and in the RFC's right-hand orientation (exteriors
counter-clockwise, holes clockwise).

Example:
    >>> import pathlib, tempfile
    >>> area = GeoPolygon.from_lat_lon([(47.397, 8.545), (47.397, 8.555), (47.403, 8.55)])
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "split.geojson"
    >>> write_geojson(target, [VehicleShapes("copter-1", areas=(area,))])
    >>> read_geojson_area(target)[0].exterior == area.exterior
    True
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from missions.errors import BrokenFileError, LatLonSwapError, MissionFileError, MissionsError
from missions.files.atomic import write_text_atomically
from missions.files.common import (
    PathLike,
    as_number,
    naming,
    oriented,
    parse_json,
    read_text,
    validated_area,
)
from missions.geodesy import (
    GeoPoint,
    GeoPolygon,
    geodesic_area_m2,
    geodesic_length_m,
)

_WGS84_CRS_NAMES = {
    "urn:ogc:def:crs:OGC:1.3:CRS84",
    "urn:ogc:def:crs:OGC::CRS84",
    "urn:ogc:def:crs:EPSG::4326",
    "EPSG:4326",
}
_SKIPPED_TYPES = {"Point", "MultiPoint", "LineString", "MultiLineString"}


# --- reading -------------------------------------------------------------------------------


def _point(position: Any, where: str) -> GeoPoint:
    if not isinstance(position, list) or len(position) < 2:
        raise BrokenFileError(f"{where} is {position!r}, not a [longitude, latitude] position")
    longitude_deg = as_number(position[0], f"{where} longitude")
    latitude_deg = as_number(position[1], f"{where} latitude")
    try:
        return GeoPoint(latitude_deg, longitude_deg)
    except LatLonSwapError:
        raise LatLonSwapError(
            f"{where} [{position[0]}, {position[1]}] has latitude {latitude_deg}° outside "
            "[-90, 90]: it looks written [latitude, longitude]; GeoJSON positions are "
            "[longitude, latitude]"
        ) from None


def _ring(coordinates: Any, where: str) -> tuple[GeoPoint, ...]:
    if not isinstance(coordinates, list):
        raise BrokenFileError(f"{where} is {type(coordinates).__name__}, not a list of positions")
    return tuple(
        _point(position, f"{where} position {k}") for k, position in enumerate(coordinates)
    )


def _polygon(coordinates: Any, where: str) -> GeoPolygon:
    if not isinstance(coordinates, list) or not coordinates:
        raise BrokenFileError(f"{where} has no rings; a Polygon needs an exterior ring")
    rings = [_ring(ring, f"{where} ring {r}") for r, ring in enumerate(coordinates)]
    with naming(where):
        return GeoPolygon(exterior=rings[0], holes=tuple(rings[1:]))


def _check_crs(document: Mapping[str, Any]) -> None:
    """GeoJSON 2008 files may name a CRS; RFC 7946 allows only WGS84 lon/lat."""
    crs = document.get("crs")
    if crs is None:
        return
    name = crs.get("properties", {}).get("name") if isinstance(crs, dict) else None
    if name not in _WGS84_CRS_NAMES:
        raise BrokenFileError(
            f"uses coordinate reference system {name or crs!r}; give WGS84 longitude/latitude "
            "(RFC 7946), e.g. reproject with ogr2ogr -t_srs EPSG:4326"
        )


def _collect(node: Any, where: str, polygons: list[GeoPolygon], skipped: set[str]) -> None:
    if not isinstance(node, dict):
        raise BrokenFileError(f"{where} is {type(node).__name__}, not a GeoJSON object")
    _check_crs(node)
    kind = node.get("type")
    if kind == "FeatureCollection":
        features = node.get("features")
        if not isinstance(features, list):
            raise BrokenFileError(f"{where} FeatureCollection has no 'features' list")
        for index, feature in enumerate(features):
            _collect(feature, f"feature {index}", polygons, skipped)
    elif kind == "Feature":
        if node.get("geometry") is not None:  # a null geometry is legal: nothing to read
            _collect(node["geometry"], f"{where} geometry", polygons, skipped)
    elif kind == "GeometryCollection":
        geometries = node.get("geometries")
        if not isinstance(geometries, list):
            raise BrokenFileError(f"{where} GeometryCollection has no 'geometries' list")
        for index, geometry in enumerate(geometries):
            _collect(geometry, f"{where} geometry {index}", polygons, skipped)
    elif kind == "Polygon":
        polygons.append(_polygon(node.get("coordinates"), f"{where} Polygon"))
    elif kind == "MultiPolygon":
        parts = node.get("coordinates")
        if not isinstance(parts, list):
            raise BrokenFileError(f"{where} MultiPolygon has no coordinates list")
        for index, part in enumerate(parts):
            polygons.append(_polygon(part, f"{where} MultiPolygon part {index}"))
    elif kind in _SKIPPED_TYPES:
        skipped.add(kind)
    else:
        raise BrokenFileError(
            f"{where} has type {kind!r}, not a GeoJSON type; give a Polygon, MultiPolygon, "
            "Feature or FeatureCollection"
        )


def polygons_from_geojson(document: Any) -> list[GeoPolygon]:
    """The polygons of a parsed GeoJSON document, in file order (not yet validated)."""
    polygons: list[GeoPolygon] = []
    skipped: set[str] = set()
    _collect(document, "top level", polygons, skipped)
    if not polygons:
        found = f" (only {', '.join(sorted(skipped))})" if skipped else ""
        raise BrokenFileError(
            f"holds no Polygon or MultiPolygon{found}; give the survey area as a polygon"
        )
    return polygons


def read_geojson_area(path: PathLike) -> list[GeoPolygon]:
    """The survey area polygons of a GeoJSON file, validated as one area.

    Errors are :class:`missions.errors.MissionsError` subclasses naming the file.
    """
    with naming(str(path)):
        document = parse_json(read_text(path), "GeoJSON file")
        return validated_area(polygons_from_geojson(document))


# --- writing -------------------------------------------------------------------------------


@dataclass(frozen=True)
class VehicleShapes:
    """What one vehicle gets in the GeoJSON output: its sub-areas and its path.

    ``properties`` (JSON values) are copied onto both features, e.g. speed or model.
    """

    vehicle: str
    areas: tuple[GeoPolygon, ...] = ()
    path: tuple[GeoPoint, ...] = ()
    properties: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "areas", tuple(self.areas))
        object.__setattr__(self, "path", tuple(self.path))
        if len(self.path) == 1:
            raise MissionsError(
                f"vehicle {self.vehicle!r}: a path needs 0 or at least 2 points, got 1"
            )


def _positions(ring: Sequence[GeoPoint]) -> list[list[float]]:
    return [[p.longitude_deg, p.latitude_deg] for p in ring]


def _closed(ring: Sequence[GeoPoint]) -> list[list[float]]:
    positions = _positions(ring)
    return [*positions, positions[0]]


def _polygon_coordinates(polygon: GeoPolygon) -> list[list[list[float]]]:
    return [
        _closed(oriented(polygon.exterior, counterclockwise=True)),
        *(_closed(oriented(hole, counterclockwise=False)) for hole in polygon.holes),
    ]


def geojson_document(vehicles: Sequence[VehicleShapes]) -> dict[str, Any]:
    """The FeatureCollection :func:`write_geojson` writes, as a dict."""
    features: list[dict[str, Any]] = []
    for shapes in vehicles:
        common = {"vehicle": shapes.vehicle, **shapes.properties}
        if shapes.areas:
            if len(shapes.areas) == 1:
                geometry = {"type": "Polygon", "coordinates": _polygon_coordinates(shapes.areas[0])}
            else:
                geometry = {
                    "type": "MultiPolygon",
                    "coordinates": [_polygon_coordinates(area) for area in shapes.areas],
                }
            area_m2 = sum(geodesic_area_m2(area) for area in shapes.areas)
            features.append(
                {
                    "type": "Feature",
                    "properties": {**common, "role": "sub_area", "area_m2": round(area_m2, 3)},
                    "geometry": geometry,
                }
            )
        if shapes.path:
            features.append(
                {
                    "type": "Feature",
                    "properties": {
                        **common,
                        "role": "path",
                        "length_m": round(geodesic_length_m(shapes.path), 3),
                    },
                    "geometry": {"type": "LineString", "coordinates": _positions(shapes.path)},
                }
            )
    return {"type": "FeatureCollection", "features": features}


def write_geojson(path: PathLike, vehicles: Sequence[VehicleShapes]) -> None:
    """Write the vehicles' sub-areas and paths as one GeoJSON FeatureCollection, atomically."""
    try:
        text = json.dumps(geojson_document(vehicles), indent=1, allow_nan=False) + "\n"
    except (TypeError, ValueError) as error:
        raise MissionFileError(
            f"{path}: a vehicle property is not a JSON value ({error}); give numbers, "
            "strings, booleans, lists or dicts"
        ) from None
    write_text_atomically(path, text)
