"""Swath stage: parallel passes across one sweepable cell, and the choice of their angle.

:class:`ParallelSwaths` lays passes ``swath_width_m`` apart across a cell. With ``n``
the fewest passes whose footprints span the cell (``ceil(height / swath)``), the set is
centred: the first and last pass sit ``(height − (n−1)·swath)/2`` in from the cell's
edges, which is half a swath when the height is a whole number of swaths and never more,
so the footprints always reach the edges. Each pass runs from boundary to boundary.

Sweep angle strategies share :class:`SweepAngleChooser`:

* :class:`FixedSweepAngle`: the user's angle for every cell.
* :class:`ShortestPathSweepAngle`: per cell, among the directions of the cell's edges
  and the decomposition's angle, keep those at which the cell is sweepable and pick the
  one whose boustrophedon path (passes + connections under the turn model) is shortest,
  the "swath length + turns" objectives of Fields2Cover's brute-force swath generator.

Example (a 200 m × 120 m field, 10 m swath: 12 passes of 200 m along its long side):
    >>> from shapely.geometry import box
    >>> from missions.coverage.turns import PointTurns
    >>> sweep = ParallelSwaths().generate(box(0, 0, 200, 120), 10.0, 0.0)
    >>> sweep.pass_count, round(sweep.pass_length_m), float(sweep.ys_m[0]), float(sweep.ys_m[-1])
    (12, 2400, 5.0, 115.0)
    >>> ShortestPathSweepAngle().choose(box(0, 0, 200, 120), 10.0, 90.0, PointTurns())
    0.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from missions.coverage.decomposition import is_sweepable
from missions.coverage.geometry import (
    GEOMETRY_TOLERANCE_M,
    edge_directions_deg,
    rotate_points,
    to_sweep_frame,
)
from missions.coverage.turns import TurnModel
from missions.flight_model import MultirotorModel


@dataclass(frozen=True)
class CellSweep:
    """The passes of one cell, in the cell's sweep frame (passes along +x).

    ``ys_m[i]`` is pass i's offset across the sweep; it runs from ``x_left_m[i]`` to
    ``x_right_m[i]`` on the cell's boundary. ``cell_sweep`` is the cell in that frame.
    ``reach_left_m[i]`` and ``reach_right_m[i]`` (None: nothing beyond the ends) are how
    far past its ends a fixed wing flies pass i on its line, before it turns, to cover
    the cell beside a step in its outline (:func:`reaching_the_outline`).
    """

    cell: Polygon
    cell_sweep: Polygon
    sweep_angle_deg: float
    swath_width_m: float
    ys_m: np.ndarray
    x_left_m: np.ndarray
    x_right_m: np.ndarray
    reach_left_m: np.ndarray | None = None
    reach_right_m: np.ndarray | None = None

    @property
    def pass_count(self) -> int:
        return len(self.ys_m)

    @property
    def pass_length_m(self) -> float:
        return float(np.sum(self.x_right_m - self.x_left_m))

    def to_local(self, points_sweep: np.ndarray) -> np.ndarray:
        """Points ``(n, 2)`` from this cell's sweep frame back to local metres."""
        return rotate_points(points_sweep, self.sweep_angle_deg)


def reaching_the_outline(sweep: CellSweep, allowed_m: BaseGeometry,
                         min_reach_m: float = 1.0) -> CellSweep:
    """``sweep`` with each pass's reach (:class:`CellSweep`): how far past its ends the
    cell lies within half a spacing of its line, as far as the line stays in
    ``allowed_m`` (a fixed wing's room: the area, its turnaround room, never a hole or a
    no-fly zone). Reaches up to ``min_reach_m`` are left out (a wing's run-in flies
    that far on its line anyway; a slanted end reaches a little beyond its line's end).

    A pass running boundary to boundary leaves uncovered the band of a cell beside a
    step in its outline (an edge parallel to the passes, between two of them): the
    pass below ends its footprint short of the step, the pass above runs only where the
    cell reaches its line. A multirotor flies spurs into such bands; a fixed wing has
    none, so the pass above runs on over the step before it turns, its footprint
    covering the band (bench_division's star-46: a wing covered 96.3 % of its piece).

    Example (a step at y = 50 between passes at y = 20 and y = 60, 40 m apart: the upper
    pass reaches 150 m on over the step when the room allows, not at all without room):
        >>> from shapely.geometry import box
        >>> step = box(0, 0, 200, 50).union(box(150, 0, 200, 80))
        >>> sweep = ParallelSwaths().generate(step, 40.0, 0.0)
        >>> sweep.ys_m.tolist(), sweep.x_left_m.round(6).tolist()
        ([20.0, 60.0], [0.0, 150.0])
        >>> reaching_the_outline(sweep, step.buffer(30.0)).reach_left_m.round(6).tolist()
        [0.0, 150.0]
        >>> reaching_the_outline(sweep, step).reach_left_m.round(6).tolist()
        [0.0, 0.0]
    """
    count = sweep.pass_count
    if count == 0:
        return sweep
    half = 0.5 * sweep.swath_width_m
    cell = sweep.cell_sweep
    minx, _, maxx, _ = cell.bounds
    bands = shapely.box(np.full(count, minx - 1.0), sweep.ys_m - half,
                        np.full(count, maxx + 1.0), sweep.ys_m + half)
    reach = shapely.bounds(shapely.intersection(bands, cell))
    want_left = np.nan_to_num(sweep.x_left_m - reach[:, 0], nan=0.0)
    want_right = np.nan_to_num(reach[:, 2] - sweep.x_right_m, nan=0.0)
    left, right = np.zeros(count), np.zeros(count)
    if np.any(want_left > min_reach_m) or np.any(want_right > min_reach_m):
        room = to_sweep_frame(allowed_m, sweep.sweep_angle_deg).buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(room)
        for i, y in enumerate(sweep.ys_m):
            if want_left[i] > min_reach_m:
                left[i] = sweep.x_left_m[i] - _reach_along(
                    room, y, sweep.x_left_m[i], sweep.x_left_m[i] - want_left[i])
            if want_right[i] > min_reach_m:
                right[i] = _reach_along(room, y, sweep.x_right_m[i],
                                        sweep.x_right_m[i] + want_right[i]) - sweep.x_right_m[i]
    return replace(sweep, reach_left_m=left, reach_right_m=right)


def _reach_along(room: BaseGeometry, y: float, from_x: float, to_x: float) -> float:
    """How far from ``from_x`` toward ``to_x`` the line at ``y`` stays in ``room``."""
    inside = room.intersection(LineString([(from_x, y), (to_x, y)]))
    for part in shapely.get_parts(inside):
        xs = shapely.get_coordinates(part)[:, 0]
        if len(xs) and np.min(np.abs(xs - from_x)) <= GEOMETRY_TOLERANCE_M:
            # The stretch that starts at the pass's end: its far end (a hair of the
            # room's slack is no reach).
            far = float(xs.min() if to_x < from_x else xs.max())
            return far if abs(far - from_x) > 2.0 * GEOMETRY_TOLERANCE_M else from_x
    return from_x


class SwathGenerator(Protocol):
    """Lays the passes across one sweepable cell at a given angle."""

    def generate(
        self, cell: Polygon, swath_width_m: float, sweep_angle_deg: float
    ) -> CellSweep: ...


@dataclass(frozen=True)
class ParallelSwaths:
    """Centred parallel passes exactly one swath apart, boundary to boundary."""

    def generate(self, cell: Polygon, swath_width_m: float, sweep_angle_deg: float) -> CellSweep:
        cell_sweep = to_sweep_frame(cell, sweep_angle_deg)
        minx, miny, maxx, maxy = cell_sweep.bounds
        height = maxy - miny
        # A hair of slack so that a height of exactly k swaths gives k passes, not k+1.
        count = max(1, math.ceil(height / swath_width_m - 1e-9))
        inset = 0.5 * (height - (count - 1) * swath_width_m)
        ys = miny + inset + swath_width_m * np.arange(count)
        lines = shapely.linestrings(
            np.stack(
                [
                    np.column_stack((np.full(count, minx - 1.0), ys)),
                    np.column_stack((np.full(count, maxx + 1.0), ys)),
                ],
                axis=1,
            )
        )
        shapely.prepare(cell_sweep)
        bounds = shapely.bounds(shapely.intersection(lines, cell_sweep))
        keep = np.isfinite(bounds[:, 0])
        return CellSweep(
            cell=cell,
            cell_sweep=cell_sweep,
            sweep_angle_deg=sweep_angle_deg,
            swath_width_m=swath_width_m,
            ys_m=ys[keep],
            x_left_m=bounds[keep, 0],
            x_right_m=bounds[keep, 2],
        )


def boustrophedon_time_s(sweep: CellSweep, model: MultirotorModel) -> float:
    """Seconds ``model`` takes to fly the cell's snake path (passes joined end to end),
    corners included: what a multirotor's sweep direction should be chosen on, since
    each lane change costs it a stop that a path length does not see."""
    count = sweep.pass_count
    if count == 0:
        return 0.0
    left = np.column_stack((sweep.x_left_m, sweep.ys_m))
    right = np.column_stack((sweep.x_right_m, sweep.ys_m))
    even = (np.arange(count) % 2 == 0)[:, None]
    first, second = np.where(even, left, right), np.where(even, right, left)
    points = np.stack([first, second], axis=1).reshape(-1, 2)
    return float(model.path_time_s(points))


def boustrophedon_cost_m(sweep: CellSweep, turns: TurnModel) -> float:
    """Length of the cell's snake path: passes plus pass-to-pass connections."""
    count = sweep.pass_count
    if count < 2:
        return sweep.pass_length_m
    index = np.arange(count - 1)
    # Pass i ends on the right when i is even (first pass left to right).
    right = index % 2 == 0
    x_end = np.where(right, sweep.x_right_m[:-1], sweep.x_left_m[:-1])
    x_next = np.where(right, sweep.x_right_m[1:], sweep.x_left_m[1:])
    heading = np.where(right, 0.0, math.pi)
    ends = np.column_stack((x_end, sweep.ys_m[:-1], heading))
    starts = np.column_stack((x_next, sweep.ys_m[1:], heading + math.pi))
    return sweep.pass_length_m + float(np.sum(turns.lengths_m(ends, starts)))


class SweepAngleChooser(Protocol):
    """Picks the sweep angle of one cell (degrees, counter-clockwise from +x/east)."""

    def choose(
        self, cell: Polygon, swath_width_m: float, decomposition_angle_deg: float, turns: TurnModel
    ) -> float: ...


@dataclass(frozen=True)
class FixedSweepAngle:
    """The same angle for every cell (the decomposition must use it too)."""

    sweep_angle_deg: float

    def choose(
        self, cell: Polygon, swath_width_m: float, decomposition_angle_deg: float, turns: TurnModel
    ) -> float:
        return self.sweep_angle_deg


@dataclass(frozen=True)
class AlignedSweepAngle:
    """Every cell at the decomposition's angle: a fixed wing's passes stay parallel
    across cells, so its run-ins and turns line up at the area's edges."""

    def choose(
        self, cell: Polygon, swath_width_m: float, decomposition_angle_deg: float, turns: TurnModel
    ) -> float:
        return decomposition_angle_deg


@dataclass(frozen=True)
class ShortestPathSweepAngle:
    """The sweepable edge direction giving the shortest boustrophedon path in the cell:
    shortest in time for a multirotor's ``flight_model`` (its lane changes cost stops),
    else in length."""

    max_candidates: int = 8
    generator: SwathGenerator = ParallelSwaths()
    flight_model: MultirotorModel | None = None

    def choose(
        self, cell: Polygon, swath_width_m: float, decomposition_angle_deg: float, turns: TurnModel
    ) -> float:
        candidates = [decomposition_angle_deg % 180.0]
        for angle in edge_directions_deg(cell)[: self.max_candidates]:
            if all(abs((angle - seen + 90.0) % 180.0 - 90.0) > 0.1 for seen in candidates):
                candidates.append(angle)
        best_angle, best_cost = candidates[0], math.inf
        for angle in candidates:
            # The decomposition guarantees its own angle; others must be checked.
            if angle != candidates[0] and not is_sweepable(cell, angle):
                continue
            sweep = self.generator.generate(cell, swath_width_m, angle)
            cost = (boustrophedon_cost_m(sweep, turns) if self.flight_model is None
                    else boustrophedon_time_s(sweep, self.flight_model))
            # Prefer the decomposition angle on ties, so neighbouring cells stay aligned.
            if cost < best_cost - 1e-6:
                best_angle, best_cost = angle, cost
        return float(best_angle)
