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
    """A split/merge event in the sweep frame: where a cut along x must go.

    A flat run of boundary parallel to the passes is one event spanning
    ``x_low_m``..``x_high_m``; a single vertex has both equal.
    """

    x_low_m: float
    x_high_m: float
    y_m: float


def _probe_step_m(polygon: Polygon) -> float:
    minx, miny, maxx, maxy = polygon.bounds
    return 1e-6 * max(maxx - minx, maxy - miny, 1.0)


def critical_vertices(polygon_sweep: Polygon) -> list[CriticalVertex]:
    """The split/merge events of a polygon already rotated into the sweep frame."""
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
            else:
                continue
            xs = ring[run, 0]
            # Probe the middle of the flat (or the vertex) a hair across the sweep.
            probe_x = 0.5 * (xs[0] + xs[1]) if len(run) > 1 else xs[0]
            if prepared.contains(Point(probe_x, y_run + direction * step)):
                events.append(CriticalVertex(float(xs.min()), float(xs.max()), float(y_run)))
    return events


def _cut_through(polygon_sweep: Polygon, event: CriticalVertex) -> LineString | None:
    """The cut along x through ``event``, from the boundary on one side to the other."""
    minx, _, maxx, _ = polygon_sweep.bounds
    line = LineString([(minx - 1.0, event.y_m), (maxx + 1.0, event.y_m)])
    pieces = polygon_sweep.intersection(line)
    lines = [g for g in getattr(pieces, "geoms", [pieces]) if g.geom_type == "LineString"]
    step = _probe_step_m(polygon_sweep)
    where = LineString([(event.x_low_m, event.y_m), (event.x_high_m + 1e-12, event.y_m)])
    touching = [piece for piece in lines if piece.distance(where) <= step]
    if not touching:
        return None
    # A flat may sit a rounding error inside its hole, so the pieces either side of it
    # need not meet: the cut spans them and the flat. Its ends were computed by
    # intersection and may stop a hair short of the boundary; overshooting by a hair
    # lets the noding split the boundary there (the overshoot dangles outside and
    # polygonize drops it).
    xs = [x for piece in touching for x, _ in piece.coords] + [event.x_low_m, event.x_high_m]
    return LineString([(min(xs) - step, event.y_m), (max(xs) + step, event.y_m)])


def is_sweepable(polygon: Polygon, sweep_angle_deg: float) -> bool:
    """Whether every line at ``sweep_angle_deg`` meets ``polygon`` in at most one segment."""
    if len(polygon.interiors) > 0:
        return False
    return not critical_vertices(to_sweep_frame(polygon, sweep_angle_deg))


@dataclass(frozen=True)
class BoustrophedonDecomposition:
    """Boustrophedon cell decomposition: cut along the sweep at every critical vertex."""

    def decompose(self, area: Polygon, sweep_angle_deg: float) -> list[Polygon]:
        if area.is_empty or area.area <= 0.0:
            raise UncoverableAreaError("the area is empty; give a polygon with a positive area")
        area_sweep = to_sweep_frame(area, sweep_angle_deg)
        events = critical_vertices(area_sweep)
        if not events:
            return [area]
        cuts = [cut for cut in (_cut_through(area_sweep, e) for e in events) if cut is not None]
        noded = shapely.union_all([area_sweep.boundary, *cuts])
        shapely.prepare(area_sweep)
        minimum_area = 1e-9 * area_sweep.area
        cells_sweep = [
            face
            for face in polygonize(noded)
            if face.area > minimum_area and area_sweep.contains(face.representative_point())
        ]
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
