"""KML / KMZ: read a survey area (Google Earth, QGroundControl and GIS exports).

Every ``Polygon`` in the document is read, wherever it sits (Placemark, MultiGeometry,
Folder), with its ``outerBoundaryIs`` ring and ``innerBoundaryIs`` holes. Any namespace
(KML 2.2, the older Google Earth ones, none) is accepted. A ``.kmz`` is a zip holding a
KML (``doc.kml`` or the first ``.kml`` in it). Coordinates are ``lon,lat[,alt]``
tuples; altitude is ignored.

Example:
    >>> kml = (b'<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><Polygon>'
    ...        b'<outerBoundaryIs><LinearRing><coordinates>8.545,47.397 8.555,47.397 '
    ...        b'8.55,47.403 8.545,47.397</coordinates></LinearRing></outerBoundaryIs>'
    ...        b'</Polygon></Placemark></kml>')
    >>> [len(polygon.exterior) for polygon in polygons_from_kml(kml)]
    [3]
"""

from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from missions.errors import BrokenFileError
from missions.files.common import PathLike, naming, read_bytes, validated_area
from missions.geodesy import GeoPoint, GeoPolygon

_SPACES_AROUND_COMMAS = re.compile(r"\s*,\s*")


def _local_name(element: ElementTree.Element) -> str:
    """The tag without its ``{namespace}``, so that every KML namespace reads the same."""
    return element.tag.rsplit("}", 1)[-1] if isinstance(element.tag, str) else ""


def _children(element: ElementTree.Element, name: str) -> list[ElementTree.Element]:
    return [child for child in element if _local_name(child) == name]


def _descendants(element: ElementTree.Element, name: str) -> list[ElementTree.Element]:
    return [node for node in element.iter() if _local_name(node) == name]


def _ring(linear_ring: ElementTree.Element, where: str) -> tuple[GeoPoint, ...]:
    coordinates = _children(linear_ring, "coordinates")
    if not coordinates or not (coordinates[0].text or "").strip():
        raise BrokenFileError(f"{where} LinearRing has no <coordinates>")
    # Some exporters write "lon, lat"; the standard has no spaces inside a tuple.
    tuples = _SPACES_AROUND_COMMAS.sub(",", coordinates[0].text or "").split()
    points = []
    for index, text in enumerate(tuples):
        fields = text.split(",")
        try:
            longitude_deg, latitude_deg = float(fields[0]), float(fields[1])
        except (ValueError, IndexError):
            raise BrokenFileError(
                f"{where} coordinate {index} is {text!r}, not 'longitude,latitude[,altitude]'"
            ) from None
        with naming(f"{where} coordinate {index} ({text})"):
            points.append(GeoPoint(latitude_deg, longitude_deg))
    return tuple(points)


def _boundary_rings(
    polygon: ElementTree.Element, boundary: str, where: str
) -> list[tuple[GeoPoint, ...]]:
    rings = []
    for element in _children(polygon, boundary):
        for linear_ring in _children(element, "LinearRing"):
            rings.append(_ring(linear_ring, f"{where} {boundary}"))
    return rings


def _placemark_names(root: ElementTree.Element) -> dict[ElementTree.Element, str]:
    """Each Polygon's Placemark name, for error messages that a person can find."""
    names: dict[ElementTree.Element, str] = {}
    for placemark in _descendants(root, "Placemark"):
        name_elements = _children(placemark, "name")
        name = (name_elements[0].text or "").strip() if name_elements else ""
        if name:
            for polygon in _descendants(placemark, "Polygon"):
                names[polygon] = name
    return names


def _parse_xml(data: bytes) -> ElementTree.Element:
    # KML never needs entity declarations; refusing them rules out entity-expansion bombs.
    if b"<!ENTITY" in data:
        raise BrokenFileError("declares XML entities, which KML does not use; remove the DOCTYPE")
    try:
        return ElementTree.fromstring(data)
    except ElementTree.ParseError as error:
        line, column = error.position
        raise BrokenFileError(
            f"not well-formed XML (line {line} column {column + 1}); repair or re-export the KML"
        ) from None


def polygons_from_kml(data: bytes) -> list[GeoPolygon]:
    """Every Polygon of a KML document (bytes), in document order (not yet validated)."""
    root = _parse_xml(data)
    if _local_name(root) != "kml" and not _descendants(root, "Document"):
        raise BrokenFileError(
            f"root element is <{_local_name(root)}>, not <kml>; is it a KML file?"
        )
    names = _placemark_names(root)
    polygons = []
    for index, element in enumerate(_descendants(root, "Polygon")):
        where = f"Polygon {index}" + (
            f" (Placemark {names[element]!r})" if element in names else ""
        )
        outer = _boundary_rings(element, "outerBoundaryIs", where)
        if len(outer) != 1:
            raise BrokenFileError(
                f"{where} has {len(outer)} outerBoundaryIs rings; a Polygon needs exactly one"
            )
        holes = _boundary_rings(element, "innerBoundaryIs", where)
        with naming(where):
            polygons.append(GeoPolygon(exterior=outer[0], holes=tuple(holes)))
    if not polygons:
        raise BrokenFileError("holds no <Polygon>; draw the survey area as a polygon")
    return polygons


def _kml_bytes_from_kmz(data: bytes) -> bytes:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            names = [name for name in archive.namelist() if name.lower().endswith(".kml")]
            if not names:
                raise BrokenFileError("KMZ archive holds no .kml file")
            chosen = "doc.kml" if "doc.kml" in names else names[0]
            return archive.read(chosen)
    except zipfile.BadZipFile:
        raise BrokenFileError("not a valid KMZ (zip) archive; re-export it") from None


def read_kml_area(path: PathLike) -> list[GeoPolygon]:
    """The survey area polygons of a ``.kml`` or ``.kmz`` file, validated as one area."""
    with naming(str(path)):
        data = read_bytes(path)
        if Path(path).suffix.lower() == ".kmz" or data.startswith(b"PK\x03\x04"):
            data = _kml_bytes_from_kmz(data)
        return validated_area(polygons_from_kml(data))
