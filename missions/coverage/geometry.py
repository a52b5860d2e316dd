"""Small geometry helpers shared by the coverage stages (local metres, shapely).

The stages work in a *sweep frame*: the area rotated so that the passes run along +x
and are stacked along y. ``to_sweep_frame`` / ``from_sweep_frame`` rotate about the
origin, so points keep their distances.

Example:
    >>> from shapely.geometry import Polygon
    >>> square = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    >>> sorted(round(a) for a in edge_directions_deg(square))
    [0, 90]
    >>> rotate_points([[1.0, 0.0]], 90.0).round(9).tolist()
    [[0.0, 1.0]]
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TypeVar

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

GEOMETRY_TOLERANCE_M = 1e-6
"""Slack for "on the boundary" tests: intersections computed in floating point land
within ~1e-9 m of the exact boundary; 1 µm keeps that from counting as outside."""


GeometryT = TypeVar("GeometryT", bound=BaseGeometry)  # a rotation keeps the geometry's type


def to_sweep_frame(geometry: GeometryT, sweep_angle_deg: float) -> GeometryT:
    """Rotate ``geometry`` so that the direction ``sweep_angle_deg`` becomes +x."""
    return affinity.rotate(geometry, -sweep_angle_deg, origin=(0.0, 0.0))


def from_sweep_frame(geometry: GeometryT, sweep_angle_deg: float) -> GeometryT:
    """Inverse of :func:`to_sweep_frame`."""
    return affinity.rotate(geometry, sweep_angle_deg, origin=(0.0, 0.0))


def rotate_points(
    points_xy: Sequence[Sequence[float]] | np.ndarray, angle_deg: float
) -> np.ndarray:
    """Rotate ``(n, 2)`` points counter-clockwise by ``angle_deg`` about the origin."""
    array = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    angle = math.radians(angle_deg)
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack((c * array[:, 0] - s * array[:, 1], s * array[:, 0] + c * array[:, 1]))


def open_ring(coords: Iterable[Sequence[float]]) -> np.ndarray:
    """A ring's vertices ``(n, 2)`` without the closing repeat or consecutive duplicates."""
    array = np.asarray(list(coords), dtype=float)[:, :2]
    if len(array) > 1 and np.allclose(array[0], array[-1], rtol=0.0, atol=0.0):
        array = array[:-1]
    keep = np.ones(len(array), dtype=bool)
    keep[1:] = np.any(np.diff(array, axis=0) != 0.0, axis=1)
    array = array[keep]
    if len(array) > 1 and np.all(array[0] == array[-1]):
        array = array[:-1]
    return array


def polygons_of(area: Polygon | MultiPolygon) -> list[Polygon]:
    """The polygons of a Polygon or MultiPolygon, oriented (exterior CCW, holes CW)."""
    parts = list(area.geoms) if isinstance(area, MultiPolygon) else [area]
    return [orient(part, 1.0) for part in parts if not part.is_empty]


def rings_of(polygon: Polygon) -> list[np.ndarray]:
    """Exterior and hole rings of an oriented polygon as open vertex arrays."""
    return [open_ring(polygon.exterior.coords)] + [open_ring(r.coords) for r in polygon.interiors]


def edge_directions_deg(polygon: Polygon, min_length_m: float = 0.0) -> list[float]:
    """Directions in [0, 180) of the polygon's edges (all rings), longest edges first.

    Directions closer than 0.1° are merged (their lengths add up).
    """
    totals: dict[int, tuple[float, float]] = {}
    for ring in rings_of(polygon):
        deltas = np.roll(ring, -1, axis=0) - ring
        lengths = np.hypot(deltas[:, 0], deltas[:, 1])
        angles = np.degrees(np.arctan2(deltas[:, 1], deltas[:, 0])) % 180.0
        for angle, length in zip(angles, lengths, strict=True):
            if length <= min_length_m:
                continue
            key = round(angle * 10.0) % 1800
            weighted, total = totals.get(key, (0.0, 0.0))
            totals[key] = (weighted + angle * length, total + length)
    ordered = sorted(totals.values(), key=lambda pair: -pair[1])
    return [float(weighted / total) for weighted, total in ordered]


def polyline_length_m(points_xy: np.ndarray) -> float:
    """Length of the polyline through ``(n, 2)`` points."""
    if len(points_xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points_xy, axis=0).T).sum())


def length_outside_m(path: LineString, region: BaseGeometry) -> float:
    """Length of ``path`` outside ``region`` (with :data:`GEOMETRY_TOLERANCE_M` slack)."""
    if path.is_empty or path.length == 0.0:
        return 0.0
    return float(path.difference(region.buffer(GEOMETRY_TOLERANCE_M)).length)


def length_inside_m(path: LineString, region: BaseGeometry) -> float:
    """Length of ``path`` strictly inside ``region`` (shrunk by the tolerance)."""
    if path.is_empty or path.length == 0.0 or region.is_empty:
        return 0.0
    return float(path.intersection(region.buffer(-GEOMETRY_TOLERANCE_M)).length)


def holes_of(area: Polygon | MultiPolygon) -> Polygon | MultiPolygon:
    """The union of the area's holes as polygons (empty geometry when it has none)."""
    holes = [Polygon(ring) for part in polygons_of(area) for ring in part.interiors]
    if not holes:
        return Polygon()
    union = shapely.union_all(holes)
    assert isinstance(union, Polygon | MultiPolygon), "a union of polygons is areal"
    return union


def _trim_convex_ring(ring: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Drop runs of vertices of a counter-clockwise ring that stick out of the chord
    joining their neighbours by at most ``tolerance_m``: the polygon only shrinks."""
    count = len(ring)
    if count <= 4:
        return ring
    kept = [0]
    anchor = 0
    index = 1
    while index < count:
        # Extend the chord from the anchor as far as every skipped vertex lies outside
        # it (to its right) and within the tolerance.
        best = index
        for target in range(index + 1, count + 1):
            a, b = ring[anchor], ring[target % count]
            chord = b - a
            length = math.hypot(chord[0], chord[1])
            if length == 0.0:
                break
            skipped = ring[anchor + 1 : target]
            cross = (chord[0] * (skipped[:, 1] - a[1]) - chord[1] * (skipped[:, 0] - a[0]))
            if np.any(cross > 0.0) or np.any(-cross / length > tolerance_m):
                break
            best = target
        if best >= count:
            break
        kept.append(best)
        anchor = best
        index = best + 1
    return ring[kept]


def simplify_to_scale(area: Polygon | MultiPolygon, tolerance_m: float) -> Polygon | MultiPolygon:
    """``area`` without the vertices a vehicle cannot fly as waypoints (a shore digitised
    every few metres), never larger than ``area`` and never smaller than its holes allow.

    The outline loses the vertices that stick out by at most ``tolerance_m`` (it only
    shrinks); each hole that has such vertices is replaced by a simplified outline at
    least half the tolerance around it (it only grows). Rectangles and other clean
    outlines come back unchanged; if the result would not be a valid polygon with the
    same parts, ``area`` is returned.

    >>> from shapely.geometry import Point, box
    >>> pond = Point(50, 50).buffer(20, quad_segs=32)
    >>> field = box(0, 0, 100, 100).difference(pond)
    >>> simple = simplify_to_scale(field, 1.0)
    >>> len(field.interiors[0].coords) > 2 * len(simple.interiors[0].coords)
    True
    >>> simple.within(field.buffer(1e-9)) and simple.interiors[0].coords and True
    True
    >>> simplify_to_scale(box(0, 0, 10, 5), 1.0).equals(box(0, 0, 10, 5))
    True
    """
    if tolerance_m <= 0.0:
        return area
    parts = []
    for part in polygons_of(area):
        part = orient(part, sign=1.0)
        shell = open_ring(part.exterior.coords)
        trimmed = Polygon(_trim_convex_ring(shell, tolerance_m))
        holes = []
        for interior in part.interiors:
            hole = Polygon(interior)
            if len(shapely.simplify(hole, tolerance_m).exterior.coords) < len(hole.exterior.coords):
                grown = hole.buffer(1.5 * tolerance_m, join_style="mitre", mitre_limit=2.0)
                hole = shapely.simplify(grown, tolerance_m)
            holes.append(hole)
        piece = trimmed.difference(shapely.union_all(holes)) if holes else trimmed
        parts.append(piece)
    result = shapely.union_all(parts)
    if (
        not isinstance(result, Polygon | MultiPolygon)
        or not result.is_valid
        or result.is_empty
        or len(polygons_of(result)) != len(polygons_of(area))
        or not result.within(area.buffer(GEOMETRY_TOLERANCE_M))
    ):
        return area
    return result
