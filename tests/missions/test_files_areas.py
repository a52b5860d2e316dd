"""Reading survey areas: GeoJSON, KML/KMZ, QGroundControl .plan, and the errors for bad files.

The sample files in ``data/`` describe the same two fields in GeoJSON and KML (a
400 m × 300 m block with a 100 m × 80 m pond, and a 200 m × 200 m block near Zurich)
and a QGroundControl plan near Canberra (a 300 m × 200 m survey with an exclusion
polygon and an exclusion circle).
"""

from __future__ import annotations

import doctest
import json
import math
import zipfile
from pathlib import Path

import pytest

import missions.files
import missions.files.atomic
import missions.files.geojson
import missions.files.kml
import missions.files.qgc_plan
import missions.files.qgc_plan_reader
import missions.files.waypoints
from missions.errors import (
    AntimeridianError,
    BrokenFileError,
    InvalidPolygonError,
    LatLonSwapError,
    MissionFileError,
    MissionsError,
    UnknownFormatError,
)
from missions.files import (
    VehicleShapes,
    read_area,
    read_geojson_area,
    read_kml_area,
    read_qgc_plan_area,
    write_geojson,
)
from missions.files.common import signed_area_deg2
from missions.geodesy import GeoPoint, GeoPolygon, geodesic_area_m2

DATA = Path(__file__).parent / "data"
NORTH_BLOCK_M2 = 400 * 300 - 100 * 80
EAST_BLOCK_M2 = 200 * 200


@pytest.mark.parametrize(
    "module",
    [
        missions.files,
        missions.files.atomic,
        missions.files.geojson,
        missions.files.kml,
        missions.files.qgc_plan,
        missions.files.qgc_plan_reader,
        missions.files.waypoints,
    ],
)
def test_module_examples_hold(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def same_ring(a: tuple[GeoPoint, ...], b: tuple[GeoPoint, ...]) -> bool:
    """The same closed ring, whatever its starting vertex and orientation."""
    if len(a) != len(b) or set(a) != set(b):
        return False
    doubled = list(a) * 2
    for candidate in (list(b), list(reversed(b))):
        start = doubled.index(candidate[0])
        if doubled[start : start + len(b)] == candidate:
            return True
    return False


def same_polygon(a: GeoPolygon, b: GeoPolygon) -> bool:
    return (
        same_ring(a.exterior, b.exterior)
        and len(a.holes) == len(b.holes)
        and all(any(same_ring(h, k) for k in b.holes) for h in a.holes)
    )


# --- the sample files ----------------------------------------------------------------------


def check_zurich_fields(polygons: list[GeoPolygon]) -> None:
    assert len(polygons) == 2
    north, east = polygons
    assert len(north.exterior) == 4 and len(north.holes) == 1 and len(north.holes[0]) == 4
    assert not east.holes
    assert geodesic_area_m2(north) == pytest.approx(NORTH_BLOCK_M2, rel=1e-3)
    assert geodesic_area_m2(east) == pytest.approx(EAST_BLOCK_M2, rel=1e-3)


def test_geojson_sample_gives_both_fields_with_the_pond_as_a_hole():
    polygons = read_area(DATA / "field_with_hole.geojson")
    check_zurich_fields(polygons)
    assert polygons[0].exterior[0] == GeoPoint(47.396, 8.545)  # [lon, lat] order honoured


def test_kml_sample_reads_the_same_polygons_as_the_geojson_sample():
    from_kml = read_area(DATA / "field_with_hole.kml")
    check_zurich_fields(from_kml)
    assert from_kml == read_area(DATA / "field_with_hole.geojson")


@pytest.mark.parametrize(
    "namespace",
    ['xmlns="http://earth.google.com/kml/2.1"', 'xmlns="http://www.opengis.net/kml/2.2"', ""],
    ids=["google-earth-2.1", "kml-2.2", "no-namespace"],
)
def test_kml_reads_any_namespace_and_spaced_coordinates(tmp_path, namespace):
    text = (DATA / "field_with_hole.kml").read_text()
    text = text.replace('xmlns="http://www.opengis.net/kml/2.2"', namespace)
    text = text.replace("8.5516232,47.3959998 ", "8.5516232, 47.3959998 ")  # a sloppy exporter
    path = tmp_path / "field.kml"
    path.write_text(text)
    assert read_kml_area(path) == read_area(DATA / "field_with_hole.geojson")


def test_kmz_archive_is_read_like_its_kml(tmp_path):
    path = tmp_path / "field.kmz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("images/readme.txt", "not the kml")
        archive.writestr("doc.kml", (DATA / "field_with_hole.kml").read_bytes())
    assert read_area(path) == read_area(DATA / "field_with_hole.kml")


def test_plan_survey_polygon_minus_exclusion_fences():
    (polygon,) = read_area(DATA / "survey_qgc.plan")
    survey = [(-35.362, 149.165), (-35.3601973, 149.165), (-35.3601973, 149.1683008)]
    assert {(p.latitude_deg, p.longitude_deg) for p in polygon.exterior} >= set(survey)
    assert len(polygon.holes) == 2  # the exclusion polygon, exactly, and the circle's 64-gon
    assert sorted(len(hole) for hole in polygon.holes) == [4, 64]
    assert GeoPoint(-35.3614592, 149.1661003) in polygon.holes[0]
    circle_m2 = 0.5 * 64 * 20.0**2 * math.sin(2 * math.pi / 64)
    expected_m2 = 300 * 200 - 60 * 60 - circle_m2
    assert geodesic_area_m2(polygon) == pytest.approx(expected_m2, rel=2e-3)


def test_plan_without_survey_uses_its_inclusion_fence(tmp_path):
    plan = json.loads((DATA / "survey_qgc.plan").read_text())
    plan["mission"]["items"] = [plan["mission"]["items"][0]]  # drop the survey
    plan["geoFence"]["circles"] = []
    path = tmp_path / "fence_only.plan"
    path.write_text(json.dumps(plan))
    (polygon,) = read_qgc_plan_area(path)
    assert len(polygon.exterior) == 4 and len(polygon.holes) == 1
    assert geodesic_area_m2(polygon) == pytest.approx(400 * 300 - 60 * 60, rel=2e-3)


def test_exclusion_fence_across_the_edge_is_cut_out(tmp_path):
    plan = json.loads((DATA / "survey_qgc.plan").read_text())
    plan["geoFence"]["circles"] = []
    # Move the exclusion polygon so that it straddles the survey's west edge (x = 0).
    plan["geoFence"]["polygons"][1]["polygon"] = [
        [-35.3614592, 149.1644], [-35.3609184, 149.1644],
        [-35.3609184, 149.1655], [-35.3614592, 149.1655],
    ]  # fmt: skip
    path = tmp_path / "edge.plan"
    path.write_text(json.dumps(plan))
    (polygon,) = read_area(path)
    assert not polygon.holes  # a notch, not a hole
    notch_m2 = 60.0 * (149.1655 - 149.165) * 111_320 * math.cos(math.radians(35.361))
    assert geodesic_area_m2(polygon) == pytest.approx(300 * 200 - notch_m2, rel=5e-3)


@pytest.mark.parametrize(
    "document",
    [
        {"type": "Polygon", "coordinates": [[[8.545, 47.396], [8.55, 47.396], [8.55, 47.398]]]},
        {
            "type": "MultiPolygon",
            "coordinates": [[[[8.545, 47.396], [8.55, 47.396], [8.55, 47.398], [8.545, 47.396]]]],
        },
        {
            "type": "Feature",
            "properties": None,
            "geometry": {
                "type": "GeometryCollection",
                "geometries": [
                    {"type": "Point", "coordinates": [8.545, 47.396]},
                    {
                        "type": "Polygon",
                        "coordinates": [[[8.545, 47.396, 410.0], [8.55, 47.396], [8.55, 47.398]]],
                    },
                ],
            },
        },
        {
            "type": "FeatureCollection",
            "features": [
                {"type": "Feature", "properties": {}, "geometry": None},
                {
                    "type": "Feature",
                    "properties": {},
                    "geometry": {
                        "type": "Polygon",
                        "coordinates": [[[8.545, 47.396], [8.55, 47.396], [8.55, 47.398]]],
                    },
                },
            ],
        },
    ],
    ids=["Polygon", "MultiPolygon", "Feature-GeometryCollection", "FeatureCollection-null"],
)
def test_every_geojson_container_is_read(tmp_path, document):
    path = tmp_path / "area.geojson"
    path.write_text(json.dumps(document))
    (polygon,) = read_geojson_area(path)
    assert polygon.exterior == (
        GeoPoint(47.396, 8.545),
        GeoPoint(47.396, 8.55),
        GeoPoint(47.398, 8.55),
    )


def test_unknown_extension_is_sniffed(tmp_path):
    for source, name in [("field_with_hole.geojson", "a"), ("field_with_hole.kml", "b")]:
        path = tmp_path / name
        path.write_bytes((DATA / source).read_bytes())
        check_zurich_fields(read_area(path))
    for name in ("c.txt", "d.json"):  # a plan saved under another extension
        path = tmp_path / name
        path.write_bytes((DATA / "survey_qgc.plan").read_bytes())
        assert len(read_area(path)[0].holes) == 2


# --- GeoJSON output ------------------------------------------------------------------------


def test_geojson_output_follows_rfc_7946_and_reads_back(tmp_path):
    north, east = read_area(DATA / "field_with_hole.geojson")
    path_points = (GeoPoint(47.3961, 8.5451), GeoPoint(47.3985, 8.5451), GeoPoint(47.3985, 8.5455))
    target = tmp_path / "split.geojson"
    write_geojson(
        target,
        [
            VehicleShapes("copter-1", areas=(north,), path=path_points, properties={"speed": 8}),
            VehicleShapes("plane-2", areas=(east, north)),
        ],
    )
    document = json.loads(target.read_text())
    assert document["type"] == "FeatureCollection"
    roles = [(f["properties"]["vehicle"], f["properties"]["role"]) for f in document["features"]]
    assert roles == [("copter-1", "sub_area"), ("copter-1", "path"), ("plane-2", "sub_area")]
    first = document["features"][0]
    assert first["properties"]["speed"] == 8
    assert first["properties"]["area_m2"] == pytest.approx(NORTH_BLOCK_M2, rel=1e-3)
    assert document["features"][1]["properties"]["length_m"] == pytest.approx(300, rel=0.02)
    assert document["features"][2]["geometry"]["type"] == "MultiPolygon"
    exterior, hole = first["geometry"]["coordinates"]
    assert exterior[0] == exterior[-1] and hole[0] == hole[-1]  # closed rings
    as_points = [[GeoPoint(lat, lon) for lon, lat in ring[:-1]] for ring in (exterior, hole)]
    assert signed_area_deg2(as_points[0]) > 0 > signed_area_deg2(as_points[1])  # right-hand rule

    back = read_area(target)
    assert len(back) == 3
    assert all(same_polygon(a, b) for a, b in zip(back, [north, east, north], strict=True))


# --- bad input -----------------------------------------------------------------------------

SQUARE = [[8.545, 47.396], [8.55, 47.396], [8.55, 47.398], [8.545, 47.398], [8.545, 47.396]]


def polygon_document(ring: list) -> str:
    return json.dumps({"type": "Polygon", "coordinates": [ring]})


BAD_FILES = [
    ("broken.geojson", '{"type": "Polygon", "coordinates": [[', BrokenFileError, "line 1 column"),
    ("list.geojson", "[1, 2]", BrokenFileError, "not a GeoJSON object"),
    ("nofeatures.geojson", '{"type": "FeatureCollection"}', BrokenFileError, "'features'"),
    ("circle.geojson", '{"type": "Circle"}', BrokenFileError, "not a GeoJSON type"),
    (
        "line.geojson",
        '{"type": "LineString", "coordinates": [[8.5, 47.3], [8.6, 47.3]]}',
        BrokenFileError,
        "no Polygon or MultiPolygon \\(only LineString\\)",
    ),
    ("two.geojson", polygon_document(SQUARE[:2]), InvalidPolygonError, "at least 3"),
    ("text.geojson", polygon_document([[8.5, "47.3"], *SQUARE]), BrokenFileError, "not a number"),
    (
        "sydney-latlon.geojson",
        polygon_document([[-33.87, 151.21], [-33.87, 151.22], [-33.86, 151.22]]),
        LatLonSwapError,
        "GeoJSON positions are \\[longitude, latitude\\]",
    ),
    (
        "bowtie.geojson",
        polygon_document([[8.545, 47.396], [8.55, 47.398], [8.55, 47.396], [8.545, 47.398]]),
        InvalidPolygonError,
        "polygon 0: invalid polygon: Self-intersection near lat",
    ),
    (
        "fiji.geojson",
        polygon_document([[179.9, -17.0], [-179.9, -17.0], [-179.9, -16.9], [179.9, -16.9]]),
        AntimeridianError,
        "antimeridian",
    ),
    (
        "utm.geojson",
        json.dumps(
            {
                "type": "Polygon",
                "crs": {"type": "name", "properties": {"name": "EPSG:32632"}},
                "coordinates": [SQUARE],
            }
        ),
        BrokenFileError,
        "EPSG:32632",
    ),
    ("broken.kml", "<kml><Placemark>", BrokenFileError, "not well-formed XML \\(line 1"),
    ("empty.kml", "<kml><Document/></kml>", BrokenFileError, "no <Polygon>"),
    (
        "bomb.kml",
        '<?xml version="1.0"?><!DOCTYPE kml [<!ENTITY a "aaaa">]><kml>&a;</kml>',
        BrokenFileError,
        "entities",
    ),
    (
        "badcoords.kml",
        "<kml><Polygon><outerBoundaryIs><LinearRing><coordinates>8.5;47.3 8.6,47.3 8.6,47.4"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon></kml>",
        BrokenFileError,
        "coordinate 0 is '8.5;47.3'",
    ),
    (
        "noouter.kml",
        "<kml><Polygon><innerBoundaryIs/></Polygon></kml>",
        BrokenFileError,
        "0 outerBoundaryIs",
    ),
    ("html.kml", "<html><body/></html>", BrokenFileError, "not <kml>"),
    ("broken.kmz", "PK\x03\x04 not really a zip", BrokenFileError, "KMZ"),
    ("mission.plan", '{"fileType": "Mission", "version": 1}', UnknownFormatError, "not 'Plan'"),
    ("new.plan", '{"fileType": "Plan", "version": 7}', BrokenFileError, "version 7"),
    (
        "nothing.plan",
        '{"fileType": "Plan", "version": 1, "mission": {"items": []}}',
        BrokenFileError,
        "no Survey polygon and no inclusion geofence",
    ),
    ("notes.txt", "just some notes", UnknownFormatError, "unknown survey-area format"),
    ("mission.waypoints", "QGC WPL 110\n", UnknownFormatError, "read_waypoints"),
    ("latin1.geojson", b'{"name": "\xe9t\xe9"}', BrokenFileError, "not UTF-8"),
]


@pytest.mark.parametrize(
    ("name", "content", "error_type", "match"), BAD_FILES, ids=[b[0] for b in BAD_FILES]
)
def test_bad_file_gives_one_line_naming_the_file(tmp_path, name, content, error_type, match):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(error_type, match=match) as info:
        read_area(path)
    message = str(info.value)
    assert isinstance(info.value, MissionsError) and isinstance(info.value, ValueError)
    assert message.startswith(f"{path}: ") and "\n" not in message


def test_kmz_without_kml_and_missing_files(tmp_path):
    path = tmp_path / "pictures.kmz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("a.png", b"\x89PNG")
    with pytest.raises(BrokenFileError, match="no .kml file"):
        read_area(path)
    with pytest.raises(MissionFileError, match="no such file"):
        read_area(tmp_path / "absent.geojson")
    with pytest.raises(MissionFileError, match="no such file"):
        read_area(tmp_path / "absent")
    with pytest.raises(MissionFileError, match="is a folder"):
        read_area(tmp_path)
