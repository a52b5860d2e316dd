"""Decomposition stage: split an area into cells that straight parallel passes can sweep.

A cell is *sweepable* at an angle when every line in that direction meets it in at
most one segment (the cell is monotone across the sweep). Two interchangeable
decompositions share the :class:`Decomposition` interface:

* :class:`BoustrophedonDecomposition` (Choset's boustrophedon cell decomposition, as in
  Fields2Cover's ``f2c::decomp::BoustrophedonDecomp``): in the sweep frame, a cut is made
  along the pass direction through every *critical* vertex, a local extreme of the
  boundary across the sweep where the area lies on both of its sides along the sweep
  (the bottom of a notch, the top or bottom of a hole). Cuts run from the vertex to the
  boundary on both sides; the faces they bound are the cells. Flat runs of boundary
  parallel to the passes count as one vertex, so axis-aligned shapes need no special case.
* :class:`NoDecomposition`: the area as one cell, refused when it is not sweepable.

Example (a U-shape swept along x splits into its base and its two arms):
    >>> from shapely.geometry import Polygon
    >>> u = Polygon([(0, 0), (200, 0), (200, 120), (140, 120), (140, 40), (60, 40),
    ...              (60, 120), (0, 120)])
    >>> sorted(round(cell.area) for cell in BoustrophedonDecomposition().decompose(u, 0.0))
    [4800, 4800, 8000]
    >>> len(BoustrophedonDecomposition().decompose(u, 90.0))
    1
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import polygonize

from missions.coverage.errors import UncoverableAreaError
from missions.coverage.geometry import from_sweep_frame, rings_of, to_sweep_frame


class Decomposition(Protocol):
    """Splits one polygon (local metres) into cells sweepable at ``sweep_angle_deg``."""

    def decompose(self, area: Polygon, sweep_angle_deg: float) -> list[Polygon]: ...


@dataclass(frozen=True)
class CriticalVertex:
    """A split/merge event in the sweep frame: where cuts along x must start.

    A flat run of boundary parallel to the passes is one event from its left vertex
    to its right vertex; a single vertex has both equal. The coordinates are the
    polygon's own vertices, so cuts end exactly on them.
    """

    left_xy: tuple[float, float]
    right_xy: tuple[float, float]

    @property
    def y_m(self) -> float:
        return 0.5 * (self.left_xy[1] + self.right_xy[1])


def _probe_step_m(polygon: Polygon) -> float:
    minx, miny, maxx, maxy = polygon.bounds
    return 1e-6 * max(maxx - minx, maxy - miny, 1.0)


def critical_vertices(polygon_sweep: Polygon, steps: bool = False) -> list[CriticalVertex]:
    """The split/merge events of a polygon already rotated into the sweep frame; with
    ``steps``, also every flat of a step (a run of boundary along the passes between a
    rise and a fall: an L's inner corner), whose cut leaves the passes on either side of
    it in cells of their own."""
    step = _probe_step_m(polygon_sweep)
    # Vertices this close across the sweep form one flat (rounding after a rotation).
    flat_tolerance = 1e-3 * step
    prepared = polygon_sweep
    shapely.prepare(prepared)
    events: list[CriticalVertex] = []
    for ring in rings_of(polygon_sweep):
        count = len(ring)
        ys = ring[:, 1]
        visited = np.zeros(count, dtype=bool)
        for start in range(count):
            if visited[start]:
                continue
            # Grow a run of vertices at the same y (a flat parallel to the passes).
            run = [start]
            while len(run) < count and abs(ys[(run[-1] + 1) % count] - ys[start]) <= flat_tolerance:
                run.append((run[-1] + 1) % count)
            while len(run) < count and abs(ys[(run[0] - 1) % count] - ys[start]) <= flat_tolerance:
                run.insert(0, (run[0] - 1) % count)
            visited[run] = True
            if len(run) >= count:
                continue
            y_before = ys[(run[0] - 1) % count]
            y_after = ys[(run[-1] + 1) % count]
            y_run = ys[start]
            if y_before > y_run and y_after > y_run:
                direction = -1.0  # a local bottom: is the area also just below it?
            elif y_before < y_run and y_after < y_run:
                direction = 1.0
            elif steps and len(run) > 1:
                # A step: the cut runs on from its flat's reflex end (_cuts_through only
                # cuts where the ray goes on inside the polygon).
                events.append(_run_event(ring, run))
                continue
            else:
                continue
            xs = ring[run, 0]
            # Probe the middle of the flat (or the vertex) a hair across the sweep.
            probe_x = 0.5 * (xs[0] + xs[1]) if len(run) > 1 else xs[0]
            if prepared.contains(Point(probe_x, y_run + direction * step)):
                events.append(_run_event(ring, run))
    return events


def _run_event(ring: np.ndarray, run: list[int]) -> CriticalVertex:
    """The event of a run of ring vertices at one y: from its leftmost to its rightmost."""
    xs = ring[run, 0]
    left, right = ring[run[int(np.argmin(xs))]], ring[run[int(np.argmax(xs))]]
    return CriticalVertex((float(left[0]), float(left[1])), (float(right[0]), float(right[1])))


def _cuts_through(polygon_sweep: Polygon, event: CriticalVertex) -> list[LineString]:
    """The cuts along x from ``event`` to the boundary on its left and on its right.

    Each cut ends exactly on the event's vertex, never along the flat itself: a cut
    laid over a flat a rounding error away from it would leave a zero-width sliver in
    the cell. The far ends overshoot the boundary by a hair so that the noding splits
    the boundary there (the overshoot dangles outside and polygonize drops it).
    """
    minx, _, maxx, _ = polygon_sweep.bounds
    step = _probe_step_m(polygon_sweep)
    (x_left, y_left), (x_right, y_right) = event.left_xy, event.right_xy
    cuts: list[LineString] = []
    for y, x_from, sign in ((y_left, x_left, -1.0), (y_right, x_right, 1.0)):
        ray_end = minx - 1.0 if sign < 0 else maxx + 1.0
        ray = LineString([(x_from + sign * step, y), (ray_end, y)])
        pieces = polygon_sweep.intersection(ray)
        lines = [g for g in getattr(pieces, "geoms", [pieces]) if g.geom_type == "LineString"]
        start = Point(x_from + sign * step, y)
        touching = [piece for piece in lines if piece.distance(start) <= step]
        if not touching:
            continue
        xs = [x for x, _ in touching[0].coords]
        far = (min(xs) - step) if sign < 0 else (max(xs) + step)
        cuts.append(LineString([(x_from, y), (far, y)]))
    return cuts


def is_sweepable(polygon: Polygon, sweep_angle_deg: float) -> bool:
    """Whether every line at ``sweep_angle_deg`` meets ``polygon`` in at most one segment."""
    if len(polygon.interiors) > 0:
        return False
    return not critical_vertices(to_sweep_frame(polygon, sweep_angle_deg))


@dataclass(frozen=True)
class BoustrophedonDecomposition:
    """Boustrophedon cell decomposition: cut along the sweep at every critical vertex,
    and with ``steps`` at every step too (:func:`critical_vertices`): a fixed wing flown
    over one cell of an L swept along its arm alternates long and short passes and
    turns at the step, where it left a wedge unflown (bench_division's L-37: 99.77 %
    of its piece).

        >>> from shapely.geometry import Polygon
        >>> ell = Polygon([(0, 0), (200, 0), (200, 60), (60, 60), (60, 200), (0, 200)])
        >>> len(BoustrophedonDecomposition().decompose(ell, 0.0))
        1
        >>> sorted(round(c.area) for c in BoustrophedonDecomposition(steps=True).decompose(ell, 0.0))
        [8400, 12000]
    """

    steps: bool = False

    def decompose(self, area: Polygon, sweep_angle_deg: float) -> list[Polygon]:
        if area.is_empty or area.area <= 0.0:
            raise UncoverableAreaError("the area is empty; give a polygon with a positive area")
        area_sweep = to_sweep_frame(area, sweep_angle_deg)
        events = critical_vertices(area_sweep, self.steps)
        if not events:
            return [area]
        cuts = [cut for event in events for cut in _cuts_through(area_sweep, event)]
        noded = shapely.union_all([area_sweep.boundary, *cuts])
        shapely.prepare(area_sweep)
        minimum_area = 1e-9 * area_sweep.area
        cells_sweep = [
            face
            for face in polygonize(noded)
            if face.area > minimum_area and area_sweep.contains(face.representative_point())
        ]
        if abs(sum(cell.area for cell in cells_sweep) - area_sweep.area) > 1e-6 * area_sweep.area:
            raise UncoverableAreaError(
                f"the decomposition at {sweep_angle_deg:.2f}° lost part of the area (degenerate "
                "geometry); simplify the outline or give another sweep angle"
            )
        # Rotating back keeps the cells exactly where the area is, up to rounding.
        return [from_sweep_frame(cell, sweep_angle_deg) for cell in cells_sweep]


@dataclass(frozen=True)
class NoDecomposition:
    """The area as a single cell; an error when passes would cross it more than once."""

    def decompose(self, area: Polygon, sweep_angle_deg: float) -> list[Polygon]:
        if not is_sweepable(area, sweep_angle_deg):
            raise UncoverableAreaError(
                f"the area is not sweepable with single passes at {sweep_angle_deg:.1f}° "
                "(it is concave across the sweep or has holes); use BoustrophedonDecomposition"
            )
        return [area]
