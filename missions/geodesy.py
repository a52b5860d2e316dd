"""WGS84 latitude/longitude to local east/north metres and back: the only pyproj user.

Projection: an ellipsoidal *azimuthal equidistant* projection centred on the area
(PROJ ``aeqd``, Karney's geodesics on WGS84). Why not UTM: UTM's scale factor is 0.9996
on its central meridian and grows to ~1.0010 at a zone's edge, so an area error of up to
0.08-0.2 % is built in, and an area that straddles a zone boundary needs a choice of
zone. The azimuthal equidistant frame is exact in distance and bearing from its centre;
its only distortion is the tangential scale ``(r/R)/sin(r/R) ≈ 1 + r²/6R²``, which is
2.6e-6 at 25 km from the centre (a 50 km wide area): 400 times below the 0.1 % area
budget, at any latitude, with no zones. The frame refuses areas more than
``max_radius_m`` (200 km by default, area error ≲ 2e-4) from its centre.

Checks made when a frame is built for some points (each a :class:`GeodesyError`):
latitude/longitude out of range or not finite; a point far from the others that falls
among them once its latitude and longitude are swapped; an area crossing the
antimeridian; an area around or touching a pole; an area too large.

The value types :class:`GeoPoint` and :class:`GeoPolygon` live in
:mod:`missions.geo_types` (no projection there) and are re-exported here.

Example:
    >>> area = GeoPolygon.from_lat_lon([(47.397, 8.545), (47.397, 8.555), (47.403, 8.550)])
    >>> frame = LocalFrame.for_polygons([area])
    >>> x_east_m, y_north_m = frame.to_local(47.397, 8.545)
    >>> latitude_deg, longitude_deg = frame.to_geodetic(x_east_m, y_north_m)
    >>> abs(latitude_deg - 47.397) < 1e-11 and abs(longitude_deg - 8.545) < 1e-11
    True
    >>> round(frame.polygon_to_local(area).area / geodesic_area_m2(area), 6)
    1.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pyproj
import shapely
from shapely.geometry import GeometryCollection, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from missions.errors import (
    AntimeridianError,
    AreaTooLargeError,
    CoordinateRangeError,
    InvalidPolygonError,
    LatLonSwapError,
    PoleError,
)
from missions.geo_types import (
    _POLE_TOUCH_DEG,
    GeoPoint,
    GeoPolygon,
    _raise_for_ranges,
)

DEFAULT_MAX_RADIUS_M = 200_000.0
"""Largest distance from the frame's centre to any point of the area (area error ≲ 2e-4)."""

def _wgs84() -> pyproj.Geod:
    return pyproj.Geod(ellps="WGS84")


def geodesic_distance_m(a: GeoPoint, b: GeoPoint) -> float:
    """Length of the WGS84 geodesic between two points, in metres.

    >>> round(geodesic_distance_m(GeoPoint(0, 0), GeoPoint(0, 1)), 3)
    111319.491
    """
    _, _, distance_m = _wgs84().inv(
        a.longitude_deg, a.latitude_deg, b.longitude_deg, b.latitude_deg
    )
    return float(distance_m)


def geodesic_length_m(points: Sequence[GeoPoint]) -> float:
    """Length of the polyline through the points along WGS84 geodesics, in metres.

    >>> round(geodesic_length_m([GeoPoint(0, 0), GeoPoint(0, 0.5), GeoPoint(0, 1)]), 3)
    111319.491
    """
    if len(points) < 2:
        return 0.0
    latitudes = np.array([p.latitude_deg for p in points])
    longitudes = np.array([p.longitude_deg for p in points])
    _, _, distances_m = _wgs84().inv(longitudes[:-1], latitudes[:-1], longitudes[1:], latitudes[1:])
    return float(np.sum(distances_m))


def _ring_area_m2(geod: pyproj.Geod, ring: Sequence[GeoPoint]) -> float:
    area_m2, _ = geod.polygon_area_perimeter(
        [p.longitude_deg for p in ring], [p.latitude_deg for p in ring]
    )
    return abs(float(area_m2))


def geodesic_area_m2(polygon: GeoPolygon) -> float:
    """Area on the WGS84 ellipsoid (edges as geodesics), holes subtracted, in m².

    >>> side = GeoPolygon.from_lat_lon([(0, 0), (0, 0.01), (0.01, 0.01), (0.01, 0)])
    >>> round(geodesic_area_m2(side) / 1e6, 4)
    1.2309
    """
    geod = _wgs84()
    return _ring_area_m2(geod, polygon.exterior) - sum(
        _ring_area_m2(geod, hole) for hole in polygon.holes
    )


def _ring_longitude_winding_deg(ring: Sequence[GeoPoint]) -> float:
    """Sum of the (shorter-way) longitude steps round a ring: ±360 when it circles a pole."""
    longitudes = np.array([p.longitude_deg for p in ring] + [ring[0].longitude_deg])
    steps = (np.diff(longitudes) + 180.0) % 360.0 - 180.0
    return float(steps.sum())


def _check_no_swapped_outlier(
    latitudes_deg: np.ndarray,
    longitudes_deg: np.ndarray,
    label: Callable[[int], str],
    max_radius_m: float,
) -> None:
    """Catch one point among others whose latitude and longitude were given swapped.

    The component-wise median is the reference: it stays among the others while fewer
    than half of the points are wrong. A point farther than the frame may reach that
    lands within reach once swapped is taken as swapped.
    """
    if latitudes_deg.size < 3:
        return
    geod = _wgs84()
    median_lat = np.full(latitudes_deg.shape, float(np.median(latitudes_deg)))
    median_lon = np.full(latitudes_deg.shape, float(np.median(longitudes_deg)))
    _, _, distance_m = geod.inv(median_lon, median_lat, longitudes_deg, latitudes_deg)
    # A longitude within 1° of ±90 would swap to a latitude by a pole, where every
    # longitude is "among the others": no evidence of a swap there.
    swappable = (distance_m > max_radius_m) & (np.abs(longitudes_deg) < 89.0)
    if not swappable.any():
        return
    _, _, swapped_distance_m = geod.inv(
        median_lon[swappable],
        median_lat[swappable],
        latitudes_deg[swappable],
        longitudes_deg[swappable],
    )
    fits = np.flatnonzero(swappable)[swapped_distance_m <= max_radius_m]
    if fits.size:
        index = int(fits[0])
        lat, lon = float(latitudes_deg[index]), float(longitudes_deg[index])
        raise LatLonSwapError(
            f"{label(index)} (lat {lat}, lon {lon}) lies {distance_m[index] / 1000:.0f} km from "
            f"the others but among them once swapped: latitude and longitude look swapped, "
            f"give (lat {lon}, lon {lat})"
        )


def _area_centre(
    latitudes_deg: np.ndarray,
    longitudes_deg: np.ndarray,
    label: Callable[[int], str],
    max_radius_m: float,
) -> GeoPoint:
    """Validate a point set as one local area and return its bounding-box centre."""
    if latitudes_deg.size == 0:
        raise InvalidPolygonError("no points given: a local frame needs at least one point")
    _raise_for_ranges(latitudes_deg, longitudes_deg, label)
    _check_no_swapped_outlier(latitudes_deg, longitudes_deg, label, max_radius_m)

    west_deg, east_deg = float(longitudes_deg.min()), float(longitudes_deg.max())
    if east_deg - west_deg > 180.0:
        wrapped = longitudes_deg % 360.0
        if float(wrapped.max() - wrapped.min()) <= 180.0:
            raise AntimeridianError(
                f"the area crosses the antimeridian (longitudes {east_deg}° and {west_deg}°); "
                "split it at ±180° into one area per side"
            )
        raise PoleError(
            f"the points span {east_deg - west_deg:.1f}° of longitude: the area goes round a "
            "pole or is far too large for one local frame; split it"
        )
    on_pole = np.flatnonzero(np.abs(latitudes_deg) >= 90.0 - _POLE_TOUCH_DEG)
    if on_pole.size:
        raise PoleError(
            f"{label(int(on_pole[0]))} is on a pole, where longitude is undefined; "
            "move it off the pole or plan polar areas in a polar projection"
        )

    south_deg, north_deg = float(latitudes_deg.min()), float(latitudes_deg.max())
    centre = GeoPoint((south_deg + north_deg) / 2.0, (west_deg + east_deg) / 2.0)
    geod = _wgs84()
    _, _, distance_m = geod.inv(
        np.full(longitudes_deg.shape, centre.longitude_deg),
        np.full(latitudes_deg.shape, centre.latitude_deg),
        longitudes_deg,
        latitudes_deg,
    )
    farthest_m = float(np.max(distance_m))
    if farthest_m > max_radius_m:
        raise AreaTooLargeError(
            f"the area reaches {farthest_m / 1000:.1f} km from its centre, beyond the "
            f"{max_radius_m / 1000:.0f} km one local frame keeps accurate; split it"
        )
    # An area whose centre is nearer a pole than its own farthest point may contain it.
    pole_distance_m = geodesic_distance_m(
        centre, GeoPoint(math.copysign(90.0, centre.latitude_deg), 0.0)
    )
    if pole_distance_m < farthest_m:
        raise PoleError(
            f"the area reaches {farthest_m / 1000:.1f} km from its centre, which is only "
            f"{pole_distance_m / 1000:.1f} km from the pole, so it may enclose the pole; "
            "split it so that no part comes near the pole"
        )
    return centre


ArrayOrFloat = Any
"""A float, or a numpy array of floats (anything numpy turns into one)."""


class LocalFrame:
    """East/north metres in an azimuthal equidistant projection centred at ``origin``.

    Build it with :meth:`for_points` or :meth:`for_polygons`, which validate the area and
    pick its centre; ``LocalFrame(origin)`` trusts the caller.

    >>> frame = LocalFrame(GeoPoint(-33.86, 151.21))
    >>> x_east_m, y_north_m = frame.to_local(np.array([-33.86, -33.85]), np.array([151.21, 151.21]))
    >>> [round(float(v), 1) for v in y_north_m]
    [0.0, 1109.2]
    """

    __slots__ = ("_transformer", "origin")

    def __init__(self, origin: GeoPoint) -> None:
        self.origin = origin
        projection = pyproj.CRS.from_proj4(
            f"+proj=aeqd +lat_0={origin.latitude_deg!r} +lon_0={origin.longitude_deg!r} "
            "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs +type=crs"
        )
        # always_xy: pyproj then takes (longitude, latitude) whatever EPSG:4326's axis order.
        self._transformer = pyproj.Transformer.from_crs("EPSG:4326", projection, always_xy=True)

    def __repr__(self) -> str:
        return f"LocalFrame(origin={self.origin!r})"

    @classmethod
    def for_points(
        cls, points: Sequence[GeoPoint], max_radius_m: float = DEFAULT_MAX_RADIUS_M
    ) -> LocalFrame:
        """A frame centred on the points' bounding box, after checking they make one area.

        Raises :class:`LatLonSwapError`, :class:`AntimeridianError`, :class:`PoleError`,
        :class:`AreaTooLargeError` (all :class:`missions.errors.GeodesyError`).

        >>> LocalFrame.for_points([GeoPoint(47.0, 8.0), GeoPoint(47.2, 8.4)]).origin
        GeoPoint(latitude_deg=47.1, longitude_deg=8.2)
        """
        points = list(points)
        latitudes = np.array([p.latitude_deg for p in points], dtype=float)
        longitudes = np.array([p.longitude_deg for p in points], dtype=float)
        return cls(_area_centre(latitudes, longitudes, lambda i: f"point {i}", max_radius_m))

    @classmethod
    def for_polygons(
        cls, polygons: Sequence[GeoPolygon], max_radius_m: float = DEFAULT_MAX_RADIUS_M
    ) -> LocalFrame:
        """A frame for all the polygons together (checks as :meth:`for_points`, and poles).

        >>> ring = [(80.0, lon) for lon in (0.0, 120.0, -120.0)]
        >>> LocalFrame.for_polygons([GeoPolygon.from_lat_lon(ring)])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        missions.errors.PoleError: polygon 0 exterior goes round the north pole; ...
        """
        labels: list[str] = []
        points: list[GeoPoint] = []
        for polygon_index, polygon in enumerate(polygons):
            for ring_index, ring in enumerate(polygon.rings):
                ring_name = "exterior" if ring_index == 0 else f"hole {ring_index - 1}"
                winding_deg = _ring_longitude_winding_deg(ring)
                if abs(winding_deg) > 180.0:
                    pole = "north" if np.mean([p.latitude_deg for p in ring]) > 0 else "south"
                    raise PoleError(
                        f"polygon {polygon_index} {ring_name} goes round the {pole} pole; "
                        "split the area so that no part contains a pole"
                    )
                for vertex_index, point in enumerate(ring):
                    labels.append(f"polygon {polygon_index} {ring_name} vertex {vertex_index}")
                    points.append(point)
        latitudes = np.array([p.latitude_deg for p in points], dtype=float)
        longitudes = np.array([p.longitude_deg for p in points], dtype=float)
        return cls(_area_centre(latitudes, longitudes, labels.__getitem__, max_radius_m))

    def to_local(
        self, latitude_deg: ArrayOrFloat, longitude_deg: ArrayOrFloat
    ) -> tuple[ArrayOrFloat, ArrayOrFloat]:
        """Degrees to ``(x_east_m, y_north_m)``; floats in, floats out; arrays in, arrays out."""
        scalar = np.ndim(latitude_deg) == 0 and np.ndim(longitude_deg) == 0
        latitudes = np.asarray(latitude_deg, dtype=float)
        longitudes = np.asarray(longitude_deg, dtype=float)
        _raise_for_ranges(latitudes, longitudes, lambda index: f"coordinate {index}")
        x_east_m, y_north_m = self._transformer.transform(longitudes, latitudes)
        if scalar:
            return float(x_east_m), float(y_north_m)
        return np.asarray(x_east_m), np.asarray(y_north_m)

    def to_geodetic(
        self, x_east_m: ArrayOrFloat, y_north_m: ArrayOrFloat
    ) -> tuple[ArrayOrFloat, ArrayOrFloat]:
        """``(x_east_m, y_north_m)`` back to ``(latitude_deg, longitude_deg)``."""
        scalar = np.ndim(x_east_m) == 0 and np.ndim(y_north_m) == 0
        xs = np.asarray(x_east_m, dtype=float)
        ys = np.asarray(y_north_m, dtype=float)
        if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
            raise CoordinateRangeError("local coordinates contain NaN or inf; give finite metres")
        longitudes, latitudes = self._transformer.transform(xs, ys, direction="INVERSE")
        if scalar:
            return float(latitudes), float(longitudes)
        return np.asarray(latitudes), np.asarray(longitudes)

    def point_to_local(self, point: GeoPoint) -> tuple[float, float]:
        """One point to ``(x_east_m, y_north_m)``."""
        return self.to_local(point.latitude_deg, point.longitude_deg)

    def point_to_geodetic(self, x_east_m: float, y_north_m: float) -> GeoPoint:
        """One local position to a :class:`GeoPoint`."""
        latitude_deg, longitude_deg = self.to_geodetic(x_east_m, y_north_m)
        return GeoPoint(latitude_deg, longitude_deg)

    def points_to_geodetic(self, xy_m: ArrayOrFloat) -> list[GeoPoint]:
        """An ``(N, 2)`` array (or sequence) of east/north metres to N :class:`GeoPoint`."""
        array = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        latitudes, longitudes = self.to_geodetic(array[:, 0], array[:, 1])
        return [
            GeoPoint(lat, lon)
            for lat, lon in zip(latitudes.tolist(), longitudes.tolist(), strict=True)
        ]

    def _ring_to_local(self, ring: Sequence[GeoPoint]) -> np.ndarray:
        latitudes = np.array([p.latitude_deg for p in ring])
        longitudes = np.array([p.longitude_deg for p in ring])
        x_east_m, y_north_m = self.to_local(latitudes, longitudes)
        return np.column_stack([x_east_m, y_north_m])

    def polygon_to_local(self, polygon: GeoPolygon) -> Polygon:
        """A :class:`GeoPolygon` as a shapely polygon in this frame's metres.

        Raises :class:`InvalidPolygonError` when the result is not a valid polygon (a
        self-intersection, a hole crossing the exterior...), naming where in degrees.
        """
        shape = Polygon(
            self._ring_to_local(polygon.exterior),
            [self._ring_to_local(hole) for hole in polygon.holes],
        )
        if not shape.is_valid:
            reason = shapely.is_valid_reason(shape)
            raise InvalidPolygonError(
                f"invalid polygon: {self._describe_reason(reason)}; fix it so that its edges "
                "do not cross and its holes lie inside it"
            )
        return shape

    def _describe_reason(self, reason: str) -> str:
        """Shapely's reason, with its ``[x y]`` location given in degrees instead."""
        head, bracket, tail = reason.partition("[")
        if not bracket:
            return reason
        try:
            x_text, y_text = tail.rstrip("]").split()[:2]
            latitude_deg, longitude_deg = self.to_geodetic(float(x_text), float(y_text))
        except (ValueError, CoordinateRangeError):
            return reason
        return f"{head.strip()} near lat {latitude_deg:.7f}, lon {longitude_deg:.7f}"

    def geometry_to_geodetic(self, geometry: BaseGeometry) -> list[GeoPolygon]:
        """A shapely Polygon / MultiPolygon (or collection of them) in metres to GeoPolygons.

        Empty geometries give ``[]``; lines and points inside a collection are ignored.
        """
        if geometry.is_empty:
            return []
        if isinstance(geometry, Polygon):
            return [self._polygon_to_geodetic(geometry)]
        if isinstance(geometry, MultiPolygon | GeometryCollection):
            return [
                polygon
                for part in geometry.geoms
                if isinstance(part, Polygon | MultiPolygon | GeometryCollection)
                for polygon in self.geometry_to_geodetic(part)
            ]
        raise InvalidPolygonError(f"expected a Polygon or MultiPolygon, got a {geometry.geom_type}")

    def _polygon_to_geodetic(self, polygon: Polygon) -> GeoPolygon:
        def ring(coords: Any) -> tuple[GeoPoint, ...]:
            return tuple(self.points_to_geodetic(np.asarray(coords)[:, :2]))

        return GeoPolygon(
            exterior=ring(polygon.exterior.coords),
            holes=tuple(ring(interior.coords) for interior in polygon.interiors),
        )
