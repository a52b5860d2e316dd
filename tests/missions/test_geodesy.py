"""missions.geodesy: round trips, area error, and the errors for unusable coordinates.

Reference values come from pyproj.Geod (Karney's geodesics), independent of the
projection under test.
"""

from __future__ import annotations

import doctest

import numpy as np
import pyproj
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPolygon, Polygon

import missions.geodesy
from missions.errors import (
    AntimeridianError,
    AreaTooLargeError,
    CoordinateRangeError,
    InvalidPolygonError,
    LatLonSwapError,
    MissionsError,
    PoleError,
)
from missions.geodesy import (
    GeoPoint,
    GeoPolygon,
    LocalFrame,
    geodesic_area_m2,
    geodesic_distance_m,
    geodesic_length_m,
)

WGS84 = pyproj.Geod(ellps="WGS84")

# Both hemispheres, both sides of Greenwich, equator and high latitudes.
CENTRES = [
    pytest.param(47.3977, 8.5456, id="zurich"),
    pytest.param(-33.8688, 151.2093, id="sydney"),
    pytest.param(64.1466, -21.9426, id="reykjavik"),
    pytest.param(-54.8019, -68.3030, id="ushuaia"),
    pytest.param(0.0, -78.4678, id="equator-quito"),
    pytest.param(-77.8419, 166.6863, id="mcmurdo"),
    pytest.param(71.2906, -156.7886, id="utqiagvik"),
]


def points_around(
    latitude_deg: float, longitude_deg: float, radius_m: float, count: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Random points within radius_m of a centre, placed along true geodesics."""
    rng = np.random.default_rng(seed)
    azimuth_deg = rng.uniform(0.0, 360.0, count)
    distance_m = radius_m * np.sqrt(rng.uniform(0.0, 1.0, count))
    longitudes, latitudes, _ = WGS84.fwd(
        np.full(count, longitude_deg), np.full(count, latitude_deg), azimuth_deg, distance_m
    )
    return np.asarray(latitudes), np.asarray(longitudes)


def geodesic_polygon(
    latitude_deg: float, longitude_deg: float, offsets_m: list[tuple[float, float]]
) -> GeoPolygon:
    """A polygon whose vertices sit at (east, north) offsets measured along geodesics."""
    offsets = np.array(offsets_m, dtype=float)
    distance_m = np.hypot(offsets[:, 0], offsets[:, 1])
    azimuth_deg = np.degrees(np.arctan2(offsets[:, 0], offsets[:, 1]))
    longitudes, latitudes, _ = WGS84.fwd(
        np.full(len(offsets), longitude_deg),
        np.full(len(offsets), latitude_deg),
        azimuth_deg,
        distance_m,
    )
    return GeoPolygon.from_lat_lon(zip(latitudes, longitudes, strict=True))


def densified(polygon: GeoPolygon, spacing_m: float) -> GeoPolygon:
    """Vertices added along each geodesic edge, so that straight local edges follow it."""

    def ring(points: tuple[GeoPoint, ...]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for a, b in zip(points, points[1:] + points[:1], strict=True):
            out.append((a.latitude_deg, a.longitude_deg))
            steps = int(geodesic_distance_m(a, b) // spacing_m)
            if steps > 1:
                inner = WGS84.npts(
                    a.longitude_deg, a.latitude_deg, b.longitude_deg, b.latitude_deg, steps - 1
                )
                out.extend((lat, lon) for lon, lat in inner)
        return out

    return GeoPolygon.from_lat_lon(ring(polygon.exterior), [ring(h) for h in polygon.holes])


def test_module_examples_hold():
    result = doctest.testmod(missions.geodesy, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 5 and result.failed == 0


@pytest.mark.parametrize(("latitude_deg", "longitude_deg"), CENTRES)
def test_round_trip_is_under_a_millimetre_across_50_km(latitude_deg, longitude_deg):
    latitudes, longitudes = points_around(latitude_deg, longitude_deg, 25_000.0, 2000, seed=7)
    frame = LocalFrame.for_points(
        [GeoPoint(la, lo) for la, lo in zip(latitudes, longitudes, strict=True)]
    )

    x_east_m, y_north_m = frame.to_local(latitudes, longitudes)
    back_lat, back_lon = frame.to_geodetic(x_east_m, y_north_m)
    _, _, geodetic_error_m = WGS84.inv(longitudes, latitudes, back_lon, back_lat)
    assert np.max(geodetic_error_m) < 1e-3

    again_x, again_y = frame.to_local(back_lat, back_lon)
    assert np.max(np.hypot(again_x - x_east_m, again_y - y_north_m)) < 1e-3


@pytest.mark.parametrize(("latitude_deg", "longitude_deg"), CENTRES)
def test_local_distances_from_the_centre_are_geodesic(latitude_deg, longitude_deg):
    # Azimuthal equidistant: the distance from the origin is the geodesic one, exactly.
    frame = LocalFrame(GeoPoint(latitude_deg, longitude_deg))
    latitudes, longitudes = points_around(latitude_deg, longitude_deg, 25_000.0, 200, seed=3)
    x_east_m, y_north_m = frame.to_local(latitudes, longitudes)
    _, _, geodesic_m = WGS84.inv(
        np.full(200, longitude_deg), np.full(200, latitude_deg), longitudes, latitudes
    )
    assert np.max(np.abs(np.hypot(x_east_m, y_north_m) - geodesic_m)) < 1e-3


@settings(max_examples=60, deadline=None)
@given(
    latitude_deg=st.floats(-84.0, 84.0),
    longitude_deg=st.floats(-179.0, 179.0),
    east_m=st.floats(-25_000.0, 25_000.0),
    north_m=st.floats(-25_000.0, 25_000.0),
)
def test_local_to_geodetic_to_local_round_trip(latitude_deg, longitude_deg, east_m, north_m):
    frame = LocalFrame(GeoPoint(latitude_deg, longitude_deg))
    back_lat, back_lon = frame.to_geodetic(east_m, north_m)
    assert isinstance(back_lat, float) and isinstance(back_lon, float)
    x_east_m, y_north_m = frame.to_local(back_lat, back_lon)
    assert abs(x_east_m - east_m) < 1e-3 and abs(y_north_m - north_m) < 1e-3


SHAPES_M = {
    "square-50km": [(-25e3, -25e3), (25e3, -25e3), (25e3, 25e3), (-25e3, 25e3)],
    "l-shape-50km": [(-25e3, -25e3), (25e3, -25e3), (25e3, 0), (0, 0), (0, 25e3), (-25e3, 25e3)],
    "sliver-50km": [(-25e3, -500), (25e3, -500), (25e3, 500), (-25e3, 500)],
}


@pytest.mark.parametrize(("latitude_deg", "longitude_deg"), CENTRES)
@pytest.mark.parametrize("shape", sorted(SHAPES_M))
def test_area_error_is_under_a_tenth_of_a_percent(latitude_deg, longitude_deg, shape):
    # Densified so that both areas describe the same curve (geodesic edges).
    polygon = densified(geodesic_polygon(latitude_deg, longitude_deg, SHAPES_M[shape]), 500.0)
    frame = LocalFrame.for_polygons([polygon])
    local_m2 = frame.polygon_to_local(polygon).area
    geodesic_m2 = geodesic_area_m2(polygon)
    assert abs(local_m2 - geodesic_m2) / geodesic_m2 < 1e-3


def test_area_error_with_holes_and_off_centre_origin():
    outer = geodesic_polygon(-33.87, 151.21, SHAPES_M["square-50km"])
    hole = geodesic_polygon(-33.87, 151.21, [(5e3, 5e3), (5e3, 15e3), (15e3, 15e3), (15e3, 5e3)])
    polygon = densified(GeoPolygon(outer.exterior, (hole.exterior,)), 500.0)
    frame = LocalFrame.for_polygons([polygon])
    assert frame.polygon_to_local(polygon).interiors  # the hole survives the projection
    geodesic_m2 = geodesic_area_m2(polygon)
    assert geodesic_m2 == pytest.approx(50e3 * 50e3 - 10e3 * 10e3, rel=2e-3)
    assert frame.polygon_to_local(polygon).area == pytest.approx(geodesic_m2, rel=1e-3)


def test_frame_centre_is_the_bounding_box_centre_and_lengths_are_geodesic():
    a, b = GeoPoint(-35.0, 149.0), GeoPoint(-35.2, 149.4)
    assert LocalFrame.for_points([a, b]).origin == GeoPoint(-35.1, 149.2)
    _, _, expected_m = WGS84.inv(149.0, -35.0, 149.4, -35.2)
    assert geodesic_distance_m(a, b) == pytest.approx(expected_m, abs=1e-6)
    assert geodesic_length_m([a, b, a]) == pytest.approx(2 * expected_m, abs=1e-6)


def test_arrays_keep_their_shape_and_scalars_stay_floats():
    frame = LocalFrame(GeoPoint(47.0, 8.0))
    latitudes = np.full((2, 3), 47.01)
    longitudes = np.full((2, 3), 8.01)
    x_east_m, y_north_m = frame.to_local(latitudes, longitudes)
    assert x_east_m.shape == (2, 3) and y_north_m.shape == (2, 3)
    assert x_east_m[0, 0] > 0 and y_north_m[0, 0] > 0
    x, y = frame.to_local(47.0, 8.0)
    assert isinstance(x, float) and abs(x) < 1e-9 and abs(y) < 1e-9
    lists = frame.to_local([47.0, 47.01], [8.0, 8.01])
    assert isinstance(lists[0], np.ndarray)


def test_polygon_with_hole_survives_local_and_back():
    outer = geodesic_polygon(-54.8, -68.3, [(0, 0), (800, 0), (800, 500), (0, 500)])
    hole = geodesic_polygon(-54.8, -68.3, [(300, 200), (300, 300), (400, 300), (400, 200)])
    polygon = GeoPolygon(outer.exterior, (hole.exterior,))
    frame = LocalFrame.for_polygons([polygon])
    (back,) = frame.geometry_to_geodetic(frame.polygon_to_local(polygon))
    for original_ring, back_ring in zip(polygon.rings, back.rings, strict=True):
        for p, q in zip(original_ring, back_ring, strict=True):
            assert geodesic_distance_m(p, q) < 1e-6


def test_geometry_to_geodetic_splits_multipolygons_and_ignores_empties():
    frame = LocalFrame(GeoPoint(47.0, 8.0))
    two = MultiPolygon([shapely.box(0, 0, 10, 10), shapely.box(20, 0, 30, 10)])
    assert len(frame.geometry_to_geodetic(two)) == 2
    assert frame.geometry_to_geodetic(Polygon()) == []
    with pytest.raises(InvalidPolygonError, match="LineString"):
        frame.geometry_to_geodetic(shapely.LineString([(0, 0), (1, 1)]))


def test_polygon_rings_are_stored_open_and_need_three_vertices():
    closed = GeoPolygon.from_lat_lon([(0, 0), (0, 0.001), (0.001, 0.001), (0, 0)])
    assert len(closed.exterior) == 3
    with pytest.raises(InvalidPolygonError, match="at least 3"):
        GeoPolygon.from_lat_lon([(0, 0), (0, 0.001), (0, 0)])


def test_self_intersecting_polygon_is_refused_with_its_location_in_degrees():
    bowtie = GeoPolygon.from_lat_lon([(47.0, 8.0), (47.001, 8.001), (47.0, 8.001), (47.001, 8.0)])
    frame = LocalFrame.for_polygons([bowtie])
    with pytest.raises(InvalidPolygonError, match=r"Self-intersection near lat 47\.000") as info:
        frame.polygon_to_local(bowtie)
    assert "\n" not in str(info.value)


# --- errors --------------------------------------------------------------------------------


def assert_one_line(error: pytest.ExceptionInfo) -> None:
    assert isinstance(error.value, MissionsError) and isinstance(error.value, ValueError)
    assert "\n" not in str(error.value)


def test_latitude_beyond_90_that_fits_as_longitude_is_called_a_swap():
    with pytest.raises(LatLonSwapError, match=r"give \(lat 47.4, lon 151.2\)") as info:
        GeoPoint(151.2, 47.4)
    assert_one_line(info)


@pytest.mark.parametrize(
    ("latitude_deg", "longitude_deg", "match"),
    [
        (95.0, 120.0, "outside \\[-90, 90\\]"),
        (47.0, 181.0, "outside \\[-180, 180\\]"),
        (47.0, -200.0, "0-360"),
        (float("nan"), 8.0, "not a finite number"),
        (47.0, float("inf"), "not a finite number"),
    ],
)
def test_out_of_range_coordinates_are_refused(latitude_deg, longitude_deg, match):
    with pytest.raises(CoordinateRangeError, match=match) as info:
        GeoPoint(latitude_deg, longitude_deg)
    assert_one_line(info)


def test_to_local_checks_its_arrays_too():
    frame = LocalFrame(GeoPoint(47.0, 8.0))
    with pytest.raises(CoordinateRangeError, match="coordinate 1:"):
        frame.to_local(np.array([47.0, 47.0]), np.array([8.0, 190.0]))
    with pytest.raises(CoordinateRangeError, match="finite"):
        frame.to_geodetic(np.array([0.0, np.nan]), np.array([0.0, 0.0]))


@pytest.mark.parametrize(
    ("ring", "swapped_index"),
    [
        # Zurich field, vertex 2 typed lon/lat: it would sit in the Indian Ocean.
        ([(47.396, 8.545), (47.396, 8.5503), (8.5503, 47.3987), (47.3987, 8.545)], 2),
        # Buenos Aires field, southern and western hemispheres.
        ([(-34.60, -58.40), (-34.60, -58.39), (-34.59, -58.39), (-58.40, -34.59)], 3),
    ],
    ids=["zurich", "buenos-aires"],
)
def test_one_vertex_with_latitude_and_longitude_swapped_is_named(ring, swapped_index):
    polygon = GeoPolygon.from_lat_lon(ring)
    with pytest.raises(LatLonSwapError, match=f"vertex {swapped_index} .*look swapped") as info:
        LocalFrame.for_polygons([polygon])
    assert_one_line(info)
    points = [GeoPoint(lat, lon) for lat, lon in ring]
    with pytest.raises(LatLonSwapError, match=f"point {swapped_index} "):
        LocalFrame.for_points(points)


def test_far_point_that_a_swap_does_not_explain_is_too_large_not_swapped():
    ring = [(47.396, 8.545), (47.396, 8.5503), (47.3987, 8.5503), (40.0, 8.545)]
    with pytest.raises(AreaTooLargeError, match="split it") as info:
        LocalFrame.for_polygons([GeoPolygon.from_lat_lon(ring)])
    assert_one_line(info)


@pytest.mark.parametrize(
    "ring",
    [
        [(-17.0, 179.9), (-17.0, -179.9), (-16.9, -179.9), (-16.9, 179.9)],  # Fiji
        [(65.0, -179.95), (65.0, 179.95), (65.1, 179.95)],  # Chukotka / Bering Strait
    ],
)
def test_area_across_the_antimeridian_is_refused(ring):
    with pytest.raises(AntimeridianError, match="antimeridian.*split it at ±180°") as info:
        LocalFrame.for_polygons([GeoPolygon.from_lat_lon(ring)])
    assert_one_line(info)
    with pytest.raises(AntimeridianError):
        LocalFrame.for_points([GeoPoint(lat, lon) for lat, lon in ring])


def test_area_hugging_but_not_crossing_the_antimeridian_is_fine():
    ring = [(-17.0, 179.8), (-17.0, 180.0), (-16.9, 180.0), (-16.9, 179.8)]
    frame = LocalFrame.for_polygons([GeoPolygon.from_lat_lon(ring)])
    assert frame.origin.longitude_deg == pytest.approx(179.9)


@pytest.mark.parametrize("hemisphere", [1.0, -1.0], ids=["north", "south"])
def test_area_around_a_pole_is_refused(hemisphere):
    ring = [(hemisphere * 89.0, lon) for lon in (0.0, 90.0, 180.0, -90.0)]
    with pytest.raises(PoleError, match="north" if hemisphere > 0 else "south") as info:
        LocalFrame.for_polygons([GeoPolygon.from_lat_lon(ring)])
    assert_one_line(info)
    with pytest.raises(PoleError):
        LocalFrame.for_points([GeoPoint(lat, lon) for lat, lon in ring])


def test_area_reaching_farther_than_the_pole_is_refused():
    # Within 180° of longitude (no winding, an ordinary span), but the area reaches
    # farther from its centre than the pole is: it may contain it, so it is refused.
    ring = [(89.1, 0.0), (89.1, 100.0), (89.1, 170.0), (89.6, 120.0)]
    with pytest.raises(PoleError):
        LocalFrame.for_points([GeoPoint(lat, lon) for lat, lon in ring])


def test_point_on_the_pole_is_refused():
    with pytest.raises(PoleError, match="on a pole"):
        LocalFrame.for_points([GeoPoint(90.0, 0.0), GeoPoint(89.99, 0.0), GeoPoint(89.99, 1.0)])


def test_area_larger_than_the_frame_keeps_accurate_is_refused():
    with pytest.raises(AreaTooLargeError, match="km from its centre"):
        LocalFrame.for_points([GeoPoint(47.0, 8.0), GeoPoint(51.0, 8.0)])
    # ... unless the caller accepts a larger radius explicitly.
    LocalFrame.for_points([GeoPoint(47.0, 8.0), GeoPoint(51.0, 8.0)], max_radius_m=300_000.0)


def test_no_points_is_refused():
    with pytest.raises(InvalidPolygonError, match="at least one point"):
        LocalFrame.for_points([])
