"""The one exception family of :mod:`missions`: every bad input ends up here.

All errors derive from :class:`MissionsError`, itself a :class:`ValueError`, so callers
can catch either. Messages are one line: what is wrong, where, and what to do.

Example:
    >>> try:
    ...     raise LatLonSwapError("point 3 (lat 8.5, lon 47.4) looks swapped; give (47.4, 8.5)")
    ... except MissionsError as error:
    ...     print(type(error).__name__, isinstance(error, ValueError))
    LatLonSwapError True

Other engineers may add subclasses by appending at the end of this file.
"""

from __future__ import annotations


class MissionsError(ValueError):
    """Base class: bad input to :mod:`missions` (coordinates, polygons, files, plans)."""


# --- geodesy -------------------------------------------------------------------------------


class GeodesyError(MissionsError):
    """Coordinates that cannot be put in one local metric frame."""


class CoordinateRangeError(GeodesyError):
    """A latitude outside [-90, 90], a longitude outside [-180, 180], or a NaN/inf."""


class LatLonSwapError(GeodesyError):
    """Latitude and longitude look given in the wrong order (lon/lat for lat/lon)."""


class AntimeridianError(GeodesyError):
    """The area crosses the ±180° meridian, which one lon/lat polygon cannot express."""


class PoleError(GeodesyError):
    """The area contains or touches a geographic pole."""


class AreaTooLargeError(GeodesyError):
    """The area is too large for one local frame to keep the stated accuracy."""


# --- polygons ------------------------------------------------------------------------------


class InvalidPolygonError(MissionsError):
    """A polygon with too few vertices, a self-intersection, or a hole outside it."""


# --- files ---------------------------------------------------------------------------------


class MissionFileError(MissionsError):
    """A survey or mission file that cannot be read or written."""


class UnknownFormatError(MissionFileError):
    """A file whose extension and content match no format we read or write."""


class BrokenFileError(MissionFileError):
    """A file in a known format whose content is malformed or holds no usable area."""


class FileWriteError(MissionFileError):
    """A file that could not be written (the target is left as it was)."""


# --- missions ------------------------------------------------------------------------------


class MissionTooLongError(MissionsError):
    """A mission with more items than the vehicle's stated capacity (nothing is written)."""
