"""Swath footprints and the covered fraction (estimates stage), robust to GEOS overlay.

A footprint is the camera-on path widened by half a swath each side, flat at its two
ends and round at its corners. Two builders: :func:`covered_fraction` for waypoint
polylines (corners, spurs), :func:`covered_fraction_smooth` for a fixed-wing's passes
and Dubins turns. A cell's passes become one staircase polygon (:func:`pass_strips`).

Unions use snap-rounding on a 1 µm grid (:func:`robust_union`): on GEOS 3.14 the
floating-point overlay returned *valid* unions of such footprints that were short of
their true area by up to a tenth, which would have overstated the uncovered share.

Example:
    >>> import numpy as np
    >>> from shapely.geometry import box
    >>> path = np.array([[0.0, 5.0], [100.0, 5.0], [100.0, 15.0], [0.0, 15.0]])
    >>> covered_fraction([path], box(0, 0, 100, 20), 10.0, [np.array([True, False, True])])
    1.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import cast

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from missions.coverage.errors import UncoverableAreaError
from missions.coverage.geometry import GEOMETRY_TOLERANCE_M

GRID_M = 1e-6
"""Precision grid of the coverage overlay (1 µm)."""


def covered_fraction(
    footprint_paths: list[np.ndarray],
    area: Polygon | MultiPolygon,
    swath_width_m: float,
    pass_legs: list[np.ndarray] | None = None,
) -> float:
    """Share of ``area`` within half a swath of the camera-on paths (flat ends, round joins).

    Built leg by leg, not by buffering each polyline whole: GEOS's buffer of a polyline
    with sharp corners and reversals (spurs) was seen losing area. Each leg is a
    rectangle; a joint gets its disc from a round-capped neighbour (every leg but the
    passes, flagged by ``pass_legs[k]`` per path, and the two end legs) or, when both
    neighbours are flat, a disc of its own.
    """
    half = 0.5 * swath_width_m
    groups: list[list[BaseGeometry]] = []
    for index, path in enumerate(footprint_paths):
        flags = None if pass_legs is None else np.asarray(pass_legs[index], dtype=bool)
        steps = np.hypot(*np.diff(path, axis=0).T)
        moving = steps > GEOMETRY_TOLERANCE_M
        if flags is not None:
            flags = flags[moving]
        path = path[np.concatenate([[True], moving])]
        count = len(path) - 1
        if count < 1:
            continue
        flat = np.ones(count, dtype=bool) if flags is None else flags.copy()
        flat[0] = flat[-1] = True
        # (n, 2, 2) coordinates give an array of n lines (the stubs allow one line too).
        legs = cast(np.ndarray, shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1)))
        lonely = np.nonzero(flat[:-1] & flat[1:])[0] + 1
        is_pass = np.zeros(count, dtype=bool) if flags is None else flags
        strips = [np.array([path[i], path[i + 1]]) for i in np.nonzero(is_pass)[0]]
        groups.append(
            [
                *pass_strips(strips, half),
                *shapely.buffer(legs[flat & ~is_pass], half, cap_style="flat"),
                *shapely.buffer(legs[~flat], half, cap_style="round"),
                *shapely.buffer(shapely.points(path[lonely]), half),
            ]
        )
    return _covered(groups, area)


def pass_strips(passes: list[np.ndarray], half_width_m: float) -> list[BaseGeometry]:
    """The footprints of parallel passes one swath apart: as one staircase polygon.

    A cell's pass rectangles tile bands that share their long edges, so their union is
    the staircase through the pass ends; building it directly spares the overlay a few
    hundred rectangles. Falls back to the rectangles when the passes are not such a
    stack (not parallel, not one swath apart, or neighbours not overlapping).
    """
    if not passes:
        return []
    segments = np.array(passes, dtype=float)
    lines = cast(np.ndarray, shapely.linestrings(segments))  # (n, 2, 2): n lines
    rectangles = list(shapely.buffer(lines, half_width_m, cap_style="flat"))
    if len(passes) < 2:
        return rectangles
    direction = segments[0, 1] - segments[0, 0]
    angle = math.atan2(direction[1], direction[0])
    c, s = math.cos(-angle), math.sin(-angle)
    local = segments @ np.array([[c, s], [-s, c]])
    ys = local[:, :, 1].mean(axis=1)
    order = np.argsort(ys)
    local, ys = local[order], ys[order]
    lows, highs = local[:, :, 0].min(axis=1), local[:, :, 0].max(axis=1)
    parallel = np.all(np.abs(local[:, 0, 1] - local[:, 1, 1]) < 1e-6)
    stacked = np.allclose(np.diff(ys), 2.0 * half_width_m, rtol=0.0, atol=1e-6)
    overlapping = np.all(np.maximum(lows[:-1], lows[1:]) < np.minimum(highs[:-1], highs[1:]))
    if not (parallel and stacked and overlapping):
        return rectangles
    up = [
        (x, y + dy) for x, y in zip(lows, ys, strict=True) for dy in (-half_width_m, half_width_m)
    ]
    down = [
        (x, y + dy)
        for x, y in zip(highs[::-1], ys[::-1], strict=True)
        for dy in (half_width_m, -half_width_m)
    ]
    ring = np.array(up + down) @ np.array([[c, -s], [s, c]])
    staircase = Polygon(ring)
    expected = float(np.sum((highs - lows) * 2.0 * half_width_m))
    if not staircase.is_valid or abs(staircase.area - expected) > 1e-6 * max(expected, 1.0):
        return rectangles
    return [staircase]


def covered_fraction_smooth(
    pieces_m: list[list[np.ndarray]], area: Polygon | MultiPolygon, swath_width_m: float
) -> float:
    """As :func:`covered_fraction` for pieces without corners (passes, Dubins turns),
    grouped per cell and buffered whole: tangent-continuous curves need no corner discs."""
    half = 0.5 * swath_width_m
    groups = []
    for cell_pieces in pieces_m:
        passes = [piece for piece in cell_pieces if len(piece) == 2]
        curves = np.array([LineString(p) for p in cell_pieces if len(p) > 2], dtype=object)
        groups.append([*pass_strips(passes, half), *shapely.buffer(curves, half, cap_style="flat")])
    return _covered(groups, area)


def _covered(groups: list[list[BaseGeometry]], area: Polygon | MultiPolygon) -> float:
    """Area share of the union of all pieces; each group (a cell's path) is merged first."""
    groups = [group for group in groups if group]
    if not groups or area.area <= 0.0:
        return 0.0
    footprint = robust_union([robust_union(group) for group in groups])
    try:
        covered = shapely.intersection(footprint, area, grid_size=GRID_M)
    except shapely.errors.GEOSException:
        covered = footprint.intersection(area)
    return min(1.0, float(covered.area / area.area))


def robust_union(polygons: list[BaseGeometry]) -> BaseGeometry:
    """Union of ``polygons`` by snap-rounding on a 1 µm grid, checked and with fallbacks.

    GEOS 3.14's floating-point overlay was seen returning *valid* unions of pass
    footprints (rectangles sharing edges) that missed up to a tenth of their area; the
    snap-rounded overlay is robust by construction. Should it raise, the floating union
    and then a pairwise union are tried; a result must cover an interior point of every
    input.
    """
    if len(polygons) == 1:
        return polygons[0]
    probes = np.array([p.representative_point() for p in polygons], dtype=object)

    def attempts() -> Iterator[Callable[[], BaseGeometry]]:
        yield lambda: shapely.union_all(polygons, grid_size=GRID_M)
        yield lambda: shapely.union_all(polygons)
        yield lambda: _pairwise_union(polygons)

    last_error: Exception | None = None
    for attempt in attempts():
        try:
            union = attempt()
        except shapely.errors.GEOSException as error:
            last_error = error
            continue
        if union.is_valid and _covers_all(union, probes):
            return union
    raise UncoverableAreaError(
        f"the coverage footprint could not be computed ({last_error or 'inconsistent union'}); "
        "simplify the area outline"
    )


def _covers_all(union: BaseGeometry, probes: np.ndarray) -> bool:
    shapely.prepare(union)
    inside = shapely.covers(union, probes)
    if np.all(inside):
        return True
    # Snap rounding may move a sliver's interior point a grid step off its piece.
    return bool(np.all(shapely.dwithin(union, probes[~inside], 10.0 * GRID_M)))


def _pairwise_union(polygons: list[BaseGeometry]) -> BaseGeometry:
    """Union by merging neighbours level by level, repairing any invalid intermediate."""
    level = [shapely.make_valid(p) for p in polygons]
    while len(level) > 1:
        merged = []
        for index in range(0, len(level) - 1, 2):
            merged.append(shapely.make_valid(level[index].union(level[index + 1])))
        if len(level) % 2:
            merged.append(level[-1])
        level = merged
    return level[0]
