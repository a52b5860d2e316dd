"""What the flown tracks covered, and what a lost vehicle left unflown (local metres)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

# A track point counts as surveying once the vehicle is this close to survey altitude.
SURVEY_ALTITUDE_FRACTION = 0.8


def footprint(track_m: Sequence[tuple[float, float]], swath_m: float) -> BaseGeometry:
    """The ground a sensor of ``swath_m`` swept along ``track_m`` (x, y points)."""
    if len(track_m) == 0:
        return Polygon()
    if len(track_m) == 1:
        return Point(track_m[0]).buffer(swath_m / 2.0)
    return LineString(track_m).buffer(swath_m / 2.0, cap_style="flat", join_style="round")


def covered_fraction(area_m: BaseGeometry, footprints: Iterable[BaseGeometry]) -> float:
    """Share of ``area_m`` inside the union of ``footprints``."""
    parts = [f for f in footprints if not f.is_empty]
    if not parts or area_m.area <= 0:
        return 0.0
    return shapely.union_all(parts).intersection(area_m).area / area_m.area


def uncovered_parts(area_m: BaseGeometry, flown: BaseGeometry, swath_m: float
                    ) -> list[Polygon]:
    """The parts of ``area_m`` that ``flown`` did not cover, in shapely's order, without the
    slivers a footprint leaves between passes (narrower than a tenth of a swath) and
    specks smaller than a quarter of a swath squared.

    >>> from shapely.geometry import box
    >>> [round(p.area) for p in uncovered_parts(box(0, 0, 100, 100), box(0, 0, 60, 100), 10)]
    [4000]
    """
    rest = area_m.difference(flown) if not flown.is_empty else area_m
    eps = swath_m * 0.05
    rest = rest.buffer(-eps).buffer(eps).intersection(area_m)
    polys = [g for g in getattr(rest, "geoms", [rest])
             if isinstance(g, Polygon) and g.area > swath_m * swath_m * 0.25]
    return polys


def unflown_part(sub_area_m: BaseGeometry, flown: BaseGeometry, swath_m: float
                 ) -> Polygon | MultiPolygon:
    """The part of ``sub_area_m`` that ``flown`` did not cover (:func:`uncovered_parts`,
    as one geometry)."""
    polys = uncovered_parts(sub_area_m, flown, swath_m)
    if not polys:
        return Polygon()
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)
