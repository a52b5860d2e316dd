"""Small-distance geodesy for the simulated vehicle, without pyproj.

The simulator moves a vehicle a few metres per step, so a local tangent plane at the
current latitude (WGS-84 meridian and prime-vertical radii of curvature) is accurate to
millimetres over a step and to well under a metre over a survey leg. Every pyproj call
of the project lives in ``missions.geodesy``; ``mavlink_io`` must not import it.

Example:
    >>> north_m, east_m = offset_m(47.0, 8.0, 47.001, 8.0)
    >>> round(north_m, 1), round(east_m, 1)
    (111.2, 0.0)
    >>> lat, lon = moved_deg(47.0, 8.0, north_m=111.2, east_m=0.0)
    >>> round(lat, 4), lon
    (47.001, 8.0)
"""

from __future__ import annotations

import math

_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def radii_m(latitude_deg: float) -> tuple[float, float]:
    """(meridian, prime-vertical) radii of curvature in metres at a latitude."""
    s = math.sin(math.radians(latitude_deg))
    w = 1.0 - _WGS84_E2 * s * s
    prime_vertical = _WGS84_A_M / math.sqrt(w)
    meridian = _WGS84_A_M * (1.0 - _WGS84_E2) / (w * math.sqrt(w))
    return meridian, prime_vertical


def offset_m(from_lat_deg: float, from_lon_deg: float,
             to_lat_deg: float, to_lon_deg: float) -> tuple[float, float]:
    """(north, east) metres from one point to another, on the tangent plane at the
    midpoint (good for the few-kilometre distances a survey vehicle flies)."""
    mid_lat = 0.5 * (from_lat_deg + to_lat_deg)
    meridian, prime_vertical = radii_m(mid_lat)
    dlon = (to_lon_deg - from_lon_deg + 180.0) % 360.0 - 180.0  # across the antimeridian
    north = math.radians(to_lat_deg - from_lat_deg) * meridian
    east = math.radians(dlon) * prime_vertical * math.cos(math.radians(mid_lat))
    return north, east


def moved_deg(lat_deg: float, lon_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """The point ``north_m``/``east_m`` metres away, as (latitude, longitude) degrees."""
    meridian, prime_vertical = radii_m(lat_deg)
    new_lat = lat_deg + math.degrees(north_m / meridian)
    cos_lat = max(math.cos(math.radians(0.5 * (lat_deg + new_lat))), 1e-9)
    new_lon = lon_deg + math.degrees(east_m / (prime_vertical * cos_lat))
    new_lon = (new_lon + 180.0) % 360.0 - 180.0
    return new_lat, new_lon


def heading_deg(north_m: float, east_m: float) -> float:
    """Compass heading (0 = north, clockwise, 0..360) of a displacement."""
    return math.degrees(math.atan2(east_m, north_m)) % 360.0
