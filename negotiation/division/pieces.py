"""The partition family: an area cut by a straight line into a low and a high side.

A :class:`CutFamily` is one region (local metres) and one cut direction ``d``. The cut
parameter ``u ∈ [0, 1]`` places the line ``x·d = s_min + u (s_max − s_min)`` across the
region's extent along ``d``; the *low* side is the part with ``x·d ≤ s``, the *high* side
the rest (``region − low``), so the two sides tile the region exactly for every ``u``.

Connectedness: if a side of a connected region falls apart (a C-shaped field cut across
its opening), the low side keeps its largest component and the rest goes to the high
side; if the high side is then still in parts, the cut is *invalid*
(:meth:`CutFamily.split` says so) and the bargainers value it as never acceptable.
:func:`choose_direction` picks, among :data:`DIRECTIONS` directions, one whose cuts stay
valid over the whole range and that cuts across the region's longest extent, so pieces
come out compact. An area that is itself in parts may give pieces in parts: a side is
valid when it has no more components than the area components it touches.

    >>> from shapely.geometry import box
    >>> family = CutFamily(box(0, 0, 400, 100), 0.0)
    >>> low, high, valid = family.split(0.25)
    >>> round(low.area), round(high.area), valid
    (10000, 30000, True)
    >>> round(math.degrees(choose_direction(box(0, 0, 400, 100), (0.3, 0.5))))
    0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

Region = Polygon | MultiPolygon

DIRECTIONS = 12
"""Candidate cut directions, every 180° / 12 = 15°."""

_SLIVER_M2 = 1e-6
"""Components smaller than this (float noise along a cut) are dropped."""


def parts_of(geometry: BaseGeometry) -> list[Polygon]:
    """The polygons of ``geometry`` larger than float noise."""
    if geometry.is_empty:
        return []
    if isinstance(geometry, Polygon):
        return [geometry] if geometry.area > _SLIVER_M2 else []
    polygons: list[Polygon] = []
    for part in getattr(geometry, "geoms", []):
        polygons += parts_of(part)
    return polygons


def as_region(geometry: BaseGeometry) -> Region:
    """``geometry`` as a Polygon or MultiPolygon without noise parts (may be empty)."""
    polygons = parts_of(geometry)
    if len(polygons) == 1:
        return polygons[0]
    return MultiPolygon(polygons)


@dataclass(frozen=True, eq=False)
class Piece:
    """A candidate or agreed piece of the area, with its public shape figures cached
    (every member of a coalition values the same piece; the figures are computed once).
    """

    geometry: Region
    _cache: dict[str, float] = field(default_factory=dict, repr=False)

    @cached_property
    def area_m2(self) -> float:
        return float(self.geometry.area)

    @cached_property
    def extent_m(self) -> tuple[float, float]:
        """(length, width) of the minimum rotated rectangle: passes run along the length."""
        if self.geometry.is_empty:
            return 0.0, 0.0
        rect = shapely.minimum_rotated_rectangle(self.geometry)
        coords = np.asarray(rect.exterior.coords) if isinstance(rect, Polygon) else None
        if coords is None or len(coords) < 4:
            bounds = self.geometry.bounds
            sides = sorted((bounds[2] - bounds[0], bounds[3] - bounds[1]))
            return float(sides[1]), float(sides[0])
        a = float(np.hypot(*(coords[1] - coords[0])))
        b = float(np.hypot(*(coords[2] - coords[1])))
        return max(a, b), min(a, b)

    @cached_property
    def long_axis_rad(self) -> float:
        """Direction of the long side of the minimum rotated rectangle, in [0, π): the
        direction passes run along (the fewest passes, as the planner's sweep choice)."""
        if self.geometry.is_empty:
            return 0.0
        return _long_axis_rad(self.geometry)

    def distance_m(self, point_m: Sequence[float]) -> float:
        """Distance from ``point_m`` to the piece (0 inside)."""
        return float(shapely.distance(self.geometry, shapely.points(point_m[0], point_m[1])))


def _clean(geometry: BaseGeometry) -> Region:
    """Snapped to a micrometre grid: the float noise of an intersection (zero-width spikes
    along a boundary the cut nearly follows) collapses, and the two sides stay exact."""
    return as_region(shapely.set_precision(geometry, 1e-6))


class CutFamily:
    """One region and one cut direction (radians from +x); see the module docstring."""

    def __init__(self, region: Region, direction_rad: float) -> None:
        self.region = region
        self.direction_rad = float(direction_rad)
        self.d = np.array([math.cos(direction_rad), math.sin(direction_rad)])
        self.n = np.array([-self.d[1], self.d[0]])
        coords = np.vstack([np.asarray(p.exterior.coords) for p in parts_of(region)])
        along, across = coords @ self.d, coords @ self.n
        self.s_min, self.s_max = float(along.min()), float(along.max())
        margin = 1.0 + float(np.ptp(along) + np.ptp(across))
        self._t_min, self._t_max = float(across.min()) - margin, float(across.max()) + margin
        self._below = self.s_min - margin
        self._components = len(parts_of(region))
        self._parts = parts_of(region)
        self._splits: dict[float, tuple[Region, Region, bool]] = {}

    def offset_m(self, u: float) -> float:
        return self.s_min + float(u) * (self.s_max - self.s_min)

    def line_m(self, u: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """Two points of the cut line at ``u`` (local metres), across the region."""
        s = self.offset_m(u)
        a = s * self.d + self._t_min * self.n
        b = s * self.d + self._t_max * self.n
        return (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))

    def _half_plane(self, s: float, low: bool) -> Polygon:
        beyond = self._below if low else self.s_max + (self.s_min - self._below)
        a, b = s * self.d + self._t_min * self.n, s * self.d + self._t_max * self.n
        c, d = beyond * self.d + self._t_max * self.n, beyond * self.d + self._t_min * self.n
        return Polygon([tuple(a), tuple(b), tuple(c), tuple(d)])

    def _valid(self, side: Region) -> bool:
        """Connected, or no more parts than the area parts it touches."""
        parts = parts_of(side)
        if len(parts) <= 1:
            return True
        if self._components == 1:
            return False
        touched = sum(1 for p in self._parts if p.intersection(side).area > _SLIVER_M2)
        return len(parts) <= touched

    def split(self, u: float) -> tuple[Region, Region, bool]:
        """(low side, high side, valid) at cut ``u`` (clipped to [0, 1]); cached."""
        # float32 as on the wire: a claim and its decoded copy name the same cut.
        u = float(np.float32(min(max(float(u), 0.0), 1.0)))
        cached = self._splits.get(u)
        if cached is not None:
            return cached
        if u <= 0.0:
            result: tuple[Region, Region, bool] = (MultiPolygon(), self.region, True)
        elif u >= 1.0:
            result = (self.region, MultiPolygon(), True)
        else:
            s = self.offset_m(u)
            low = as_region(self.region.intersection(self._half_plane(s, low=True)))
            high = as_region(self.region.intersection(self._half_plane(s, low=False)))
            if not self._valid(low):
                # Take the component: the low side keeps its largest part, the high side
                # the rest (the other parts touch the line, hence the high side).
                parts = sorted(parts_of(low), key=lambda p: p.area)
                low = parts[-1]
                high = _clean(shapely.union_all([high, *parts[:-1]]))
            result = (low, high, self._valid(low) and self._valid(high))
        if len(self._splits) < 4096:
            self._splits[u] = result
        return result

    def pieces(self, u: float) -> tuple[Region, Region]:
        """The agreed sides at ``u``, snapped to a micrometre grid (see :func:`_clean`)."""
        low, high, _ = self.split(u)
        return _clean(low), _clean(high)


def _invalid_fraction(region: Region, direction_rad: float, lo: float, hi: float) -> float:
    """Fraction of invalid cuts among those leaving ``lo − 0.15 .. hi + 0.15`` low."""
    family = CutFamily(region, direction_rad)
    total_area = region.area
    bad = counted = 0
    for u in np.linspace(0.04, 0.96, 17):
        low, _, valid = family.split(float(u))
        fraction = low.area / total_area
        if lo - 0.15 <= fraction <= hi + 0.15:
            counted += 1
            bad += 0 if valid else 1
    return bad / max(counted, 1)


def _angle_gap(a: float, b: float) -> float:
    """Distance between two line directions (mod π), radians."""
    gap = abs(a - b) % math.pi
    return min(gap, math.pi - gap)


def _long_axis_rad(region: Region) -> float:
    """Direction of the long side of the region's minimum rotated rectangle, in [0, π)."""
    rect = shapely.minimum_rotated_rectangle(region)
    if not isinstance(rect, Polygon):
        return 0.0
    c = np.asarray(rect.exterior.coords)
    sides = [c[1] - c[0], c[2] - c[1]]
    side = max(sides, key=lambda v: float(np.hypot(*v)))
    return math.atan2(float(side[1]), float(side[0])) % math.pi


def choose_direction(region: Region, fraction_range: tuple[float, float]) -> float:
    """The first of :func:`ranked_directions`."""
    return ranked_directions(region, fraction_range)[0]


def ranked_directions(region: Region, fraction_range: tuple[float, float]) -> list[float]:
    """Cut directions (radians) for ``region``, best first: along its long axis first (cuts across
    the long axis give compact pieces), then the 15° grid nearest to it, skipping directions whose cuts would disconnect
    a side where the agreement may fall (``fraction_range`` of the area on the low side,
    widened by 0.15 each way); a convex region is never checked (every cut is valid)."""
    parts = parts_of(region)
    axis = _long_axis_rad(region)
    # The long axis first, then the 15° grid by angular distance from it.
    angles = [axis] + [math.pi * k / DIRECTIONS for k in range(DIRECTIONS)]
    ranked = sorted(range(len(angles)),
                    key=lambda k: (k > 0, _angle_gap(angles[k], axis), k))
    convex = len(parts) == 1 and region.area >= (1.0 - 1e-9) * region.convex_hull.area
    if convex:
        return [angles[k] for k in ranked]
    scored: list[tuple[float, int]] = []
    for position, k in enumerate(ranked):
        bad = _invalid_fraction(region, angles[k], *fraction_range)
        scored.append((bad, position))
        if bad == 0.0:
            break
    scored.sort()
    first = [ranked[position] for _, position in scored]
    return [angles[k] for k in first] + [angles[k] for k in ranked if k not in first]
