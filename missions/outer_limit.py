"""The survey's outer limit for one vehicle: where its mission may take it, as a geofence.

A vehicle given turnaround room (``turnaround_m``) turns outside the survey area. Its
outer limit is the area grown by that room, together with its own planned path (the way
out from its start and home, a landing approach) grown by ``margin_m``, less its own
no-fly zones: an inclusion fence the autopilot can hold it to, which its plan never
leaves. Holes of the area (a pond the wing crosses between passes) are no part of it:
the fence is the exterior of that region, with the zones inside it as exclusion
polygons.

An autopilot stores few fence vertices (ArduPilot keeps its polygon fence points in
``FENCE_TOTAL``-limited storage), so the outline is simplified to ``max_vertices`` at
most. It is first grown by the simplification's tolerance, so the simplified outline
still holds everything it must (Douglas-Peucker moves no vertex further than the
tolerance).

Example (a 200 × 100 m field, 30 m of room, a path from a start 50 m west of it):
    >>> from shapely.geometry import box
    >>> limit = outer_limit_m(box(0, 0, 200, 100), 30.0, [(-50.0, 50.0), (10.0, 50.0)],
    ...                       margin_m=10.0)
    >>> limit.covers(box(-30, -30, 230, 130).buffer(-5.0)), limit.covers(box(-55, 45, -40, 55))
    (True, True)
    >>> len(limit.exterior.coords) - 1 <= DEFAULT_MAX_VERTICES
    True
"""

from __future__ import annotations

from collections.abc import Sequence

import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

DEFAULT_MAX_VERTICES = 60
"""Vertices of the fence at most: the inclusion polygon and the exclusion ones together
(ArduPilot's default fence storage holds about 80 polygon points)."""


def outer_limit_m(area_m: Polygon | MultiPolygon, turnaround_m: float,
                  path_m: Sequence[tuple[float, float]], *, margin_m: float,
                  keep_out_m: Sequence[BaseGeometry] = (),
                  max_vertices: int = DEFAULT_MAX_VERTICES) -> Polygon:
    """The region ``path_m`` (local metres) and ``area_m`` grown by ``turnaround_m``
    lie in, each grown by ``margin_m`` more, less ``keep_out_m``; one polygon (its
    zones as holes), its outline within ``max_vertices``. Raises ``ValueError`` when no
    such outline fits (the zones alone take more vertices)."""
    if margin_m <= 0:
        raise ValueError(f"margin_m must be > 0, got {margin_m}")
    parts: list[BaseGeometry] = [area_m.buffer(turnaround_m + margin_m)]
    if len(path_m) >= 2:
        parts.append(LineString(path_m).buffer(margin_m))
    elif len(path_m) == 1:
        parts.append(Point(path_m[0]).buffer(margin_m))
    region = shapely.union_all(parts)
    # One outline round everything (the pieces joined by their hull if apart, which a
    # path from the start already joins), without the area's holes.
    outline = _exterior(region if isinstance(region, Polygon) else region.convex_hull)
    zones = [z for z in keep_out_m if not z.is_empty]
    tolerance = max(margin_m / 4.0, 0.5)
    for _ in range(12):
        fence = _exterior(outline.buffer(tolerance).simplify(tolerance))
        if zones:
            # Each zone shrunk by the tolerance before it is simplified: the exclusion
            # stays inside the zone, so it never reaches the path, which keeps off it.
            shrunk = [z.buffer(-tolerance).simplify(tolerance) for z in zones]
            cut = fence.difference(shapely.union_all([z for z in shrunk if not z.is_empty]))
            if isinstance(cut, Polygon) and not cut.is_empty:
                fence = cut  # a zone splitting the fence in two is left to the planner
        if _vertices(fence) <= max_vertices:
            return fence
        tolerance *= 2.0
    raise ValueError(f"no outer limit within {max_vertices} fence vertices: the vehicle's "
                     "no-fly zones have too many corners; simplify them")


def _exterior(geometry: BaseGeometry) -> Polygon:
    if not isinstance(geometry, Polygon):
        raise ValueError("the outer limit is not one polygon; check the survey area")
    return Polygon(geometry.exterior)


def _vertices(polygon: Polygon) -> int:
    return sum(len(ring.coords) - 1 for ring in (polygon.exterior, *polygon.interiors))
