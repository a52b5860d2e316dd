"""Geodetic value types: a WGS84 point and polygon, with their range checks.

No projection here (that is :mod:`missions.geodesy`, the only pyproj user); these are the
values every file reader and writer exchanges.

    >>> GeoPoint(47.397742, 8.545594).latitude_deg
    47.397742
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from missions.errors import CoordinateRangeError, InvalidPolygonError, LatLonSwapError

_POLE_TOUCH_DEG = 1e-9
"""A latitude this close to ±90° counts as on the pole, where longitude is undefined."""


def _range_message(latitude_deg: float, longitude_deg: float, where: str) -> str | None:
    """The one-line problem with one coordinate pair, or None when it is usable."""
    if not (math.isfinite(latitude_deg) and math.isfinite(longitude_deg)):
        return (
            f"{where}: latitude {latitude_deg} / longitude {longitude_deg} is not a finite number"
        )
    if abs(latitude_deg) > 90.0:
        hint = (
            f"; latitude and longitude look swapped: give (lat {longitude_deg}, lon {latitude_deg})"
            if abs(longitude_deg) <= 90.0
            else "; give latitude in [-90, 90] degrees"
        )
        return f"{where}: latitude {latitude_deg}° is outside [-90, 90]{hint}"
    if abs(longitude_deg) > 180.0:
        return (
            f"{where}: longitude {longitude_deg}° is outside [-180, 180]; if it uses the 0-360 "
            "convention subtract 360 (areas across the antimeridian must be split at ±180°)"
        )
    return None


def _raise_for_range(latitude_deg: float, longitude_deg: float, where: str) -> None:
    message = _range_message(latitude_deg, longitude_deg, where)
    if message is None:
        return
    if "swapped" in message:
        raise LatLonSwapError(message)
    raise CoordinateRangeError(message)


def _raise_for_ranges(
    latitudes_deg: np.ndarray, longitudes_deg: np.ndarray, label: Callable[[int], str]
) -> None:
    """:func:`_raise_for_range` for arrays: the first bad pair, by its flat index."""
    latitudes, longitudes = np.broadcast_arrays(latitudes_deg, longitudes_deg)
    bad = ~np.isfinite(latitudes) | ~np.isfinite(longitudes)
    bad |= (np.abs(latitudes) > 90.0) | (np.abs(longitudes) > 180.0)
    if bad.any():
        index = int(np.flatnonzero(bad)[0])
        _raise_for_range(float(latitudes.flat[index]), float(longitudes.flat[index]), label(index))


@dataclass(frozen=True)
class GeoPoint:
    """A WGS84 position in degrees, latitude first.

    >>> GeoPoint(47.3977419, 8.5455939)
    GeoPoint(latitude_deg=47.3977419, longitude_deg=8.5455939)
    >>> GeoPoint(147.4, 8.5)
    Traceback (most recent call last):
    missions.errors.LatLonSwapError: point: latitude 147.4° is outside [-90, 90]; latitude and longitude look swapped: give (lat 8.5, lon 147.4)
    """

    latitude_deg: float
    longitude_deg: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "latitude_deg", float(self.latitude_deg))
        object.__setattr__(self, "longitude_deg", float(self.longitude_deg))
        _raise_for_range(self.latitude_deg, self.longitude_deg, "point")


def _normalise_ring(ring: Iterable[GeoPoint], name: str) -> tuple[GeoPoint, ...]:
    points = tuple(ring)
    for point in points:
        if not isinstance(point, GeoPoint):
            raise InvalidPolygonError(f"{name}: vertex {point!r} is not a GeoPoint")
    # Rings are stored open: a repeated closing vertex (GeoJSON/KML style) is dropped.
    if len(points) > 1 and points[0] == points[-1]:
        points = points[:-1]
    if len(set(points)) < 3:
        raise InvalidPolygonError(
            f"{name} has {len(set(points))} distinct vertices; a polygon needs at least 3"
        )
    return points


@dataclass(frozen=True)
class GeoPolygon:
    """A polygon in WGS84 degrees: an exterior ring and optional holes, stored open.

    A closing vertex equal to the first is dropped, so rings read from GeoJSON or KML
    compare equal to the same rings written without it.

    >>> square = GeoPolygon.from_lat_lon([(0, 0), (0, 0.001), (0.001, 0.001), (0.001, 0), (0, 0)])
    >>> len(square.exterior), square.holes
    (4, ())
    """

    exterior: tuple[GeoPoint, ...]
    holes: tuple[tuple[GeoPoint, ...], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "exterior", _normalise_ring(self.exterior, "polygon exterior"))
        holes = tuple(
            _normalise_ring(hole, f"polygon hole {index}") for index, hole in enumerate(self.holes)
        )
        object.__setattr__(self, "holes", holes)

    @classmethod
    def from_lat_lon(
        cls,
        exterior: Iterable[tuple[float, float]],
        holes: Iterable[Iterable[tuple[float, float]]] = (),
    ) -> GeoPolygon:
        """Build from ``(latitude_deg, longitude_deg)`` pairs (note: latitude first)."""
        return cls(
            exterior=tuple(GeoPoint(lat, lon) for lat, lon in exterior),
            holes=tuple(tuple(GeoPoint(lat, lon) for lat, lon in hole) for hole in holes),
        )

    @property
    def rings(self) -> tuple[tuple[GeoPoint, ...], ...]:
        """The exterior followed by the holes."""
        return (self.exterior, *self.holes)

    def points(self) -> list[GeoPoint]:
        """Every vertex, exterior first then holes."""
        return [point for ring in self.rings for point in ring]
