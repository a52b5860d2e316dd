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


def in_parts_beyond(side: BaseGeometry, area_parts: Sequence[Polygon]) -> bool:
    """Whether ``side`` is in more parts than the parts of the area (``area_parts``, its
    :func:`parts_of`) it overlaps: a piece in parts where the area is not.

        >>> from shapely.geometry import box
        >>> field = [box(0, 0, 100, 10)]
        >>> in_parts_beyond(box(0, 0, 10, 10).union(box(50, 0, 60, 10)), field)
        True
        >>> in_parts_beyond(box(0, 0, 60, 10), field)
        False
        >>> in_parts_beyond(box(0, 0, 10, 10).union(box(50, 0, 60, 10)),
        ...                 [box(0, 0, 20, 10), box(40, 0, 100, 10)])  # one in each
        False
    """
    parts = parts_of(side)
    if len(parts) <= 1:
        return False
    if len(area_parts) == 1:
        return True
    touched = sum(1 for p in area_parts if p.intersection(side).area > _SLIVER_M2)
    return len(parts) > touched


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


LINES = 384
"""Lines per :class:`LineTable`: a family's sides are profiled on this many lines each way."""


def line_stretches(starts_m: np.ndarray, ends_m: np.ndarray,
                   levels_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each line ``y = level`` runs inside the rings whose edges go from
    ``starts_m`` to ``ends_m`` (rows of points): ``(entries, exits)``, each ``(lines, k)``
    with the stretches in order along the line and NaN where a line has no more of them;
    every ring edge crossed at once (numpy, not a shapely intersection per line).

    >>> square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0], [0.0, 0.0]])
    >>> entries, exits = line_stretches(square[:-1], square[1:], np.array([1.0, 3.0]))
    >>> float(entries[0, 0]), float(exits[0, 0]), bool(np.isnan(entries[1, 0]))
    (0.0, 4.0, True)
    """
    y0, y1 = starts_m[:, 1][None, :], ends_m[:, 1][None, :]
    level = levels_m[:, None]
    # Half-open in y so a line through a vertex crosses exactly one of its two edges.
    crosses = (np.minimum(y0, y1) <= level) & (level < np.maximum(y0, y1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (level - y0) / (y1 - y0)
    x = starts_m[:, 0][None, :] + t * (ends_m[:, 0] - starts_m[:, 0])[None, :]
    ordered = np.sort(np.where(crosses, x, np.nan), axis=1)
    if ordered.shape[1] % 2:
        ordered = np.column_stack([ordered, np.full(len(ordered), np.nan)])
    keep = max(1, int(np.isfinite(ordered).sum(axis=1).max(initial=0) + 1) // 2)
    return ordered[:, 0:2 * keep:2], ordered[:, 1:2 * keep:2]


@dataclass(frozen=True)
class LineTable:
    """A region's stretches along ``LINES`` parallel lines ``level`` apart: line ``i`` at
    ``levels_m[i]`` runs inside from ``entries_m[i, j]`` to ``exits_m[i, j]`` (NaN: no
    more stretches)."""

    levels_m: np.ndarray
    entries_m: np.ndarray
    exits_m: np.ndarray

    @cached_property
    def step_m(self) -> float:
        return float(self.levels_m[-1] - self.levels_m[0]) / max(len(self.levels_m) - 1, 1)

    @cached_property
    def first_m(self) -> np.ndarray:
        """Where each line first enters the region (NaN: it misses)."""
        with np.errstate(all="ignore"):
            return np.where(np.isfinite(self.entries_m[:, 0]),
                            np.nanmin(np.where(np.isfinite(self.entries_m), self.entries_m,
                                               np.inf), axis=1), np.nan)

    @cached_property
    def last_m(self) -> np.ndarray:
        """Where each line last leaves the region (NaN: it misses)."""
        with np.errstate(all="ignore"):
            return np.where(np.isfinite(self.exits_m[:, 0]),
                            np.nanmax(np.where(np.isfinite(self.exits_m), self.exits_m,
                                               -np.inf), axis=1), np.nan)

    @cached_property
    def inside_m(self) -> np.ndarray:
        """Each line's length inside the region."""
        return np.nansum(self.exits_m - self.entries_m, axis=1)

    def rows(self, at_m: np.ndarray) -> np.ndarray:
        """The index of the line nearest to each of ``at_m``."""
        index = np.rint((np.asarray(at_m) - self.levels_m[0]) / max(self.step_m, 1e-12))
        return np.clip(index, 0, len(self.levels_m) - 1).astype(int)


@dataclass(frozen=True)
class SideLines:
    """One side of a :class:`CutFamily` seen from its own frame, for valuing it at many
    cuts at once: ``x`` across the cut, growing into the other side (the side at cut
    offset ``s`` is the region's part with ``x ≤ s``), ``y`` along the cut.
    ``across`` holds the lines ``x = level`` (parallel to the cut), ``along`` the lines
    ``y = level``; ``x_m``/``y_m`` turn local metres into the frame."""

    region: Region
    x_axis: np.ndarray
    y_axis: np.ndarray
    x_min_m: float
    across: LineTable
    along: LineTable

    def to_frame(self, point_m: Sequence[float]) -> tuple[float, float]:
        p = np.asarray(point_m, dtype=float)
        return float(p @ self.x_axis), float(p @ self.y_axis)

    @cached_property
    def _cumulative_m2(self) -> tuple[np.ndarray, np.ndarray]:
        step = self.across.step_m
        edges = np.concatenate([self.across.levels_m - 0.5 * step,
                                [self.across.levels_m[-1] + 0.5 * step]])
        return edges, np.concatenate([[0.0], np.cumsum(self.across.inside_m * step)])

    @cached_property
    def stretches_m(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Both tables' entries and exits padded with NaN to as many stretches a line:
        (across entries, across exits, along entries, along exits)."""
        k = max(self.across.entries_m.shape[1], self.along.entries_m.shape[1])

        def padded(table: np.ndarray) -> np.ndarray:
            return np.pad(table, ((0, 0), (0, k - table.shape[1])), constant_values=np.nan)

        return (padded(self.across.entries_m), padded(self.across.exits_m),
                padded(self.along.entries_m), padded(self.along.exits_m))

    def areas_m2(self, offsets_m: np.ndarray) -> np.ndarray:
        """The side's area at each cut offset (from the lines)."""
        edges, cumulative = self._cumulative_m2
        return np.interp(offsets_m, edges, cumulative)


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
        self._parts = parts_of(region)
        self._splits: dict[float, tuple[Region, Region, bool]] = {}
        self._sides: dict[bool, SideLines] = {}

    @cached_property
    def convex(self) -> bool:
        """A convex region: every cut is valid and no side ever changes hands."""
        return (len(self._parts) == 1
                and self.region.area >= (1.0 - 1e-9) * self.region.convex_hull.area)

    @cached_property
    def _rings(self) -> tuple[np.ndarray, np.ndarray]:
        rings = [np.asarray(r.coords) for part in self._parts
                 for r in (part.exterior, *part.interiors)]
        return np.vstack([r[:-1] for r in rings]), np.vstack([r[1:] for r in rings])

    def side_lines(self, low: bool) -> SideLines:
        """The low (or high) side's :class:`SideLines` (cached: every member of both
        coalitions values its side from the same lines)."""
        if low not in self._sides:
            x_axis = self.d if low else -self.d
            starts, ends = self._rings
            tables = []
            for axis, other in ((x_axis, self.n), (self.n, x_axis)):
                # Lines "axis · p = level": in the rotated frame (other, axis) they are
                # horizontal, which line_stretches crosses.
                a = np.column_stack([starts @ other, starts @ axis])
                b = np.column_stack([ends @ other, ends @ axis])
                lo, hi = float(min(a[:, 1].min(), b[:, 1].min())), float(max(a[:, 1].max(),
                                                                            b[:, 1].max()))
                span = max(hi - lo, 1e-9)
                levels = lo + span * (np.arange(LINES) + 0.5) / LINES
                tables.append(LineTable(levels, *line_stretches(a, b, levels)))
            x_min = float(min((starts @ x_axis).min(), (ends @ x_axis).min()))
            self._sides[low] = SideLines(self.region, x_axis, self.n, x_min, tables[0],
                                         tables[1])
        return self._sides[low]

    def side_offset_m(self, u: float | np.ndarray, low: bool) -> np.ndarray:
        """The cut at ``u`` as the offset ``s`` of :class:`SideLines` of that side."""
        s = self.s_min + np.asarray(u, dtype=float) * (self.s_max - self.s_min)
        return s if low else -s

    def low_fraction(self, u: float) -> float:
        """The low side's share of the region's area at cut ``u`` (from the lines: no
        polygon is cut; a side that changes hands is not counted as such)."""
        edges, cumulative = self.side_lines(True)._cumulative_m2
        s = self.s_min + min(max(float(u), 0.0), 1.0) * (self.s_max - self.s_min)
        return float(np.interp(s, edges, cumulative)) / max(float(cumulative[-1]), 1e-12)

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
        return not in_parts_beyond(side, self._parts)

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
