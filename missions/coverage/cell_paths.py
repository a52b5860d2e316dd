"""The waypoint path through one cell: passes joined along the cell's boundary.

Part of the route stage. Consecutive passes end on the same side of a sweepable cell,
so the leg from one to the next can follow the cell's boundary between them: it stays
in the cell by construction, and its footprint covers the strip along the boundary
between the two passes. Where a pass meets a boundary that slants, the corner of its
footprint band that reaches past the pass end on the side *not* followed by a
connection would stay uncovered (≈ w²·tanθ/8 per end): there the path makes a short
*spur* along the boundary out to the band's edge and back, which covers it. A spur is
only added where the boundary actually reaches past the pass end, so rectangles and
axis-aligned shapes get none.

Vehicles that cannot fly spurs (fixed-wing, ``spurs=False``) join the passes with the
straight chord when it stays inside the area, and overshoot past the boundary with
``turnaround_m`` instead.

Example (two 200 m passes in a 200 × 20 m cell, joined along the right edge):
    >>> from shapely.geometry import box
    >>> from missions.coverage.swaths import ParallelSwaths
    >>> sweep = ParallelSwaths().generate(box(0, 0, 200, 20), 10.0, 0.0)
    >>> path = build_cell_path(sweep, left_to_right_first=True)
    >>> path.points_m.round(6).tolist()
    [[0.0, 5.0], [200.0, 5.0], [200.0, 15.0], [0.0, 15.0]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import cast

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry

from missions.coverage.geometry import GEOMETRY_TOLERANCE_M, open_ring, polyline_length_m
from missions.coverage.swaths import CellSweep


class PointRole(StrEnum):
    """What a waypoint is for (file writers and Rerun may colour by it)."""

    START = "start"
    TRANSIT = "transit"
    PASS_START = "pass_start"
    PASS_END = "pass_end"
    BOUNDARY = "boundary"
    SPUR_TIP = "spur_tip"
    TURNAROUND = "turnaround"
    TURN = "turn"  # a fixed wing's lane-change waypoint (wing_paths)
    RETURN = "return"  # the ends of a one-way cell's straight return from a shore (wing_paths)


class LegKind(StrEnum):
    """What a straight leg between two consecutive waypoints is."""

    PASS = "pass"
    CONNECTION = "connection"  # pass to pass inside a cell (boundary legs and spurs)
    TURNAROUND = "turnaround"  # overshoot legs, outside the area by request
    TRANSIT = "transit"  # between cells, and from/to the start, inside the area
    LINK = "link"  # unavoidably outside: a start outside the area, between disjoint parts


@dataclass(frozen=True)
class CellPath:
    """Waypoints ``(n, 2)`` in local metres with their roles and the kind of each leg."""

    points_m: np.ndarray
    roles: tuple[PointRole, ...]
    leg_kinds: tuple[LegKind, ...]
    entry_heading_rad: float
    exit_heading_rad: float
    pass_count: int
    lap: bool = False
    """A fixed wing's lap along a hole's shore (:func:`.wing_paths.shore_lap`): flown
    as one smooth polyline, no passes."""

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.points_m)

    def reversed(self) -> CellPath:
        roles = tuple(
            {
                PointRole.PASS_START: PointRole.PASS_END,
                PointRole.PASS_END: PointRole.PASS_START,
            }.get(role, role)
            for role in reversed(self.roles)
        )
        return CellPath(
            points_m=self.points_m[::-1].copy(),
            roles=roles,
            leg_kinds=tuple(reversed(self.leg_kinds)),
            entry_heading_rad=self.exit_heading_rad + math.pi,
            exit_heading_rad=self.entry_heading_rad + math.pi,
            pass_count=self.pass_count,
            lap=self.lap,
        )

    @property
    def entry_m(self) -> tuple[float, float]:
        return (float(self.points_m[0, 0]), float(self.points_m[0, 1]))

    @property
    def exit_m(self) -> tuple[float, float]:
        return (float(self.points_m[-1, 0]), float(self.points_m[-1, 1]))


class _Ring:
    """A cell's exterior in the sweep frame, walked by arc length."""

    def __init__(self, sweep: CellSweep) -> None:
        self.vertices = open_ring(sweep.cell_sweep.exterior.coords)
        closed = np.vstack([self.vertices, self.vertices[:1]])
        self.line = LineString(closed)
        steps = np.hypot(*np.diff(closed, axis=0).T)
        self.cumulative = np.concatenate([[0.0], np.cumsum(steps)])[:-1]
        self.length = float(steps.sum())

    def locate(self, points: np.ndarray) -> np.ndarray:
        # (n, 2) points give an array of points, hence one distance per point.
        return shapely.line_locate_point(self.line, cast(np.ndarray, shapely.points(points)))

    def arc(self, s_from: float, s_to: float, forward: bool) -> np.ndarray:
        """Vertices strictly between two ring positions, walking forward or backward."""
        if not forward:
            return self.arc(s_to, s_from, True)[::-1]
        if s_to < s_from:
            s_to += self.length
        params = np.concatenate([self.cumulative, self.cumulative + self.length])
        eps = 1e-9 * max(self.length, 1.0)
        inside = (params > s_from + eps) & (params < s_to - eps)
        indices = np.nonzero(inside)[0] % len(self.vertices)
        return self.vertices[indices]

    def forward_contains(self, s_from: float, s_to: float, s_probe: float) -> bool:
        span = (s_to - s_from) % self.length
        return 0.0 < (s_probe - s_from) % self.length < span


def _spur_tips(sweep: CellSweep, checks: list[tuple[int, bool, bool]]) -> list[np.ndarray | None]:
    """For each (pass, at_right_end, upper_side): the boundary point a spur must reach."""
    if not checks:
        return []
    cell = sweep.cell_sweep
    minx, _, maxx, _ = cell.bounds
    half = 0.5 * sweep.swath_width_m
    boxes = []
    for index, right, upper in checks:
        x_end = sweep.x_right_m[index] if right else sweep.x_left_m[index]
        y = sweep.ys_m[index]
        x0, x1 = (x_end, maxx + 1.0) if right else (minx - 1.0, x_end)
        y0, y1 = (y, y + half) if upper else (y - half, y)
        boxes.append(shapely.box(x0, y0, x1, y1))
    shapely.prepare(cell)
    beyond = shapely.intersection(cell, np.array(boxes, dtype=object))
    # Slivers below a millionth of a swath squared are rounding, not area.
    threshold = 1e-6 * sweep.swath_width_m**2
    tips: list[np.ndarray | None] = []
    for (_, right, upper), region in zip(checks, beyond, strict=True):
        if region.is_empty or region.area <= threshold:
            tips.append(None)
            continue
        coords = shapely.get_coordinates(region)
        key_y = coords[:, 1] if upper else -coords[:, 1]
        key_x = coords[:, 0] if right else -coords[:, 0]
        best = np.lexsort((-key_x, -key_y))[0]
        tips.append(coords[best])
    return tips


def _thin(chain: np.ndarray, region: BaseGeometry, min_leg_m: float) -> np.ndarray:
    """``chain`` without inner points closer than ``min_leg_m`` to a neighbour, where the
    shortcut stays in ``region``; the first and last points are kept."""
    if min_leg_m <= 0.0 or len(chain) <= 2:
        return chain
    kept = [chain[0]]
    for index in range(1, len(chain) - 1):
        point, following = chain[index], chain[index + 1]
        close = min(math.dist(point, kept[-1]), math.dist(point, following)) < min_leg_m
        if close and region.covers(LineString([kept[-1], following])):
            continue
        kept.append(point)
    kept.append(chain[-1])
    return np.array(kept)


def _spur(ring: _Ring, at: np.ndarray, tip: np.ndarray, y_low: float, y_high: float) -> np.ndarray:
    """Out along the boundary from ``at`` to ``tip`` and back: the points after ``at``."""
    s_at, s_tip = ring.locate(np.array([at, tip]))
    best: np.ndarray | None = None
    slack = 1e-6 * max(ring.length, 1.0)
    for forward in (True, False):
        between = ring.arc(float(s_at), float(s_tip), forward)
        within = between.size == 0 or bool(
            np.all((between[:, 1] >= y_low - slack) & (between[:, 1] <= y_high + slack))
        )
        if not within:
            continue
        outward = np.vstack([between, tip[None, :]]) if between.size else tip[None, :]
        if best is None or polyline_length_m(np.vstack([at, outward])) < polyline_length_m(
            np.vstack([at, best])
        ):
            best = outward
    if best is None:
        return np.empty((0, 2))
    back = np.vstack([best[-2::-1], at[None, :]]) if len(best) > 1 else at[None, :]
    return np.vstack([best, back])


def build_cell_path(
    sweep: CellSweep,
    left_to_right_first: bool,
    *,
    spurs: bool = True,
    follow_boundary: bool = True,
    turnaround_m: float = 0.0,
    free_space: BaseGeometry | None = None,
    holes: BaseGeometry | None = None,
    min_spur_m: float = 0.0,
) -> CellPath:
    """The boustrophedon path through ``sweep``'s passes, bottom pass first.

    ``free_space`` (the area, for chord checks) is needed when ``follow_boundary`` is
    False; ``holes`` clips turnaround legs so that they never enter a no-fly zone.
    Spurs reaching less than ``min_spur_m`` out are left out: an out-and-back of a few
    metres is a stop and a reversal for the autopilot, for a sliver of footprint.
    """
    count = sweep.pass_count
    ring = _Ring(sweep)
    directions = [(1.0 if left_to_right_first else -1.0) * (-1.0) ** i for i in range(count)]
    starts = np.array(
        [
            [sweep.x_left_m[i] if d > 0 else sweep.x_right_m[i], sweep.ys_m[i]]
            for i, d in enumerate(directions)
        ]
    )
    ends = np.array(
        [
            [sweep.x_right_m[i] if d > 0 else sweep.x_left_m[i], sweep.ys_m[i]]
            for i, d in enumerate(directions)
        ]
    )
    use_spurs = spurs and turnaround_m <= 0.0
    checks: list[tuple[int, bool, bool]] = []
    if use_spurs:
        for i, d in enumerate(directions):
            start_right, end_right = d < 0, d > 0
            checks.append((i, start_right, True))  # gap above, at the start side
            checks.append((i, end_right, False))  # gap below, at the end side
            if i == 0:
                checks.append((i, start_right, False))
            if i == count - 1:
                checks.append((i, end_right, True))
    tips = dict(zip(checks, _spur_tips(sweep, checks), strict=True))
    half = 0.5 * sweep.swath_width_m
    s_starts = ring.locate(starts)
    s_ends = ring.locate(ends)

    points: list[np.ndarray] = []
    roles: list[PointRole] = []
    kinds: list[LegKind] = []
    cell_slack = sweep.cell_sweep.buffer(GEOMETRY_TOLERANCE_M)
    shapely.prepare(cell_slack)
    free_slack = None
    if not follow_boundary and free_space is not None:
        free_slack = free_space.buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(free_slack)

    def emit(point: np.ndarray, role: PointRole, kind: LegKind | None) -> None:
        if points:
            kinds.append(kind if kind is not None else LegKind.CONNECTION)
        points.append(np.asarray(point, dtype=float))
        roles.append(role)

    def emit_spurs(
        index: int, right: bool, sides: tuple[bool, ...], at: np.ndarray, at_role: PointRole
    ) -> None:
        for upper in sides:
            tip = tips.get((index, right, upper))
            if tip is None:
                continue
            y = sweep.ys_m[index]
            y_low, y_high = (y, y + half) if upper else (y - half, y)
            spur = _spur(ring, at, tip, y_low, y_high)
            if not len(spur):
                continue
            outward = _thin(np.vstack([at, spur[: len(spur) // 2]]), cell_slack, min_spur_m)
            if len(outward) > 2 and math.dist(outward[-1], outward[-2]) < min_spur_m:
                outward = outward[:-1]  # the boundary vertex beside the tip is tip enough
            if polyline_length_m(outward) < min_spur_m:
                continue
            spur = np.vstack([outward[1:], outward[-2::-1]])
            for k, point in enumerate(spur):
                if k == len(spur) - 1:
                    role = at_role
                elif np.allclose(point, tip, atol=GEOMETRY_TOLERANCE_M):
                    role = PointRole.SPUR_TIP
                else:
                    role = PointRole.BOUNDARY
                emit(point, role, LegKind.CONNECTION)

    for i, d in enumerate(directions):
        start, end = starts[i], ends[i]
        start_right = d < 0
        heading_vec = np.array([d, 0.0])
        if turnaround_m > 0.0:
            emit(start - turnaround_m * heading_vec, PointRole.TURNAROUND, LegKind.TURNAROUND)
            emit(start, PointRole.PASS_START, LegKind.TURNAROUND)
        else:
            emit(start, PointRole.PASS_START, LegKind.CONNECTION)
        if use_spurs:
            sides = (True, False) if i == 0 else (True,)
            emit_spurs(i, start_right, sides, start, PointRole.PASS_START)
        emit(end, PointRole.PASS_END, LegKind.PASS)
        if use_spurs:
            sides = (False, True) if i == count - 1 else (False,)
            emit_spurs(i, not start_right, sides, end, PointRole.PASS_END)
        if turnaround_m > 0.0:
            emit(end + turnaround_m * heading_vec, PointRole.TURNAROUND, LegKind.TURNAROUND)
            continue
        if i == count - 1:
            continue
        # Boundary walk to the next pass: the arc that does not pass this pass's start.
        s_from, s_to = float(s_ends[i]), float(s_starts[i + 1])
        forward = not ring.forward_contains(s_from, s_to, float(s_starts[i]))
        walk = ring.arc(s_from, s_to, forward)
        if len(walk) and free_slack is not None:
            chord = LineString(
                [sweep.to_local(end[None, :])[0], sweep.to_local(starts[i + 1][None, :])[0]]
            )
            if free_slack is not None and free_slack.covers(chord):
                walk = walk[:0]
        if len(walk) and min_spur_m > 0.0:
            walk = _thin(np.vstack([end, walk, starts[i + 1]]), cell_slack, min_spur_m)[1:-1]
        for vertex in walk:
            emit(vertex, PointRole.BOUNDARY, LegKind.CONNECTION)

    points_sweep = np.array(points)
    points_local = sweep.to_local(points_sweep)
    if turnaround_m > 0.0 and holes is not None and not holes.is_empty:
        points_local = _clip_turnarounds(points_local, roles, holes)
    angle = math.radians(sweep.sweep_angle_deg)
    return CellPath(
        points_m=points_local,
        roles=tuple(roles),
        leg_kinds=tuple(kinds),
        entry_heading_rad=angle if directions[0] > 0 else angle + math.pi,
        exit_heading_rad=angle if directions[-1] > 0 else angle + math.pi,
        pass_count=count,
    )


def _clip_turnarounds(
    points: np.ndarray, roles: list[PointRole], holes: BaseGeometry
) -> np.ndarray:
    """Pull each turnaround point back so that its overshoot leg stops short of any hole."""
    clipped = points.copy()
    for index, role in enumerate(roles):
        if role != PointRole.TURNAROUND:
            continue
        anchor_index = (
            index + 1
            if index + 1 < len(roles) and roles[index + 1] == PointRole.PASS_START
            else index - 1
        )
        anchor = points[anchor_index]
        leg = LineString([anchor, points[index]])
        hit = leg.intersection(holes)
        if hit.is_empty:
            continue
        distance = float(shapely.distance(shapely.points(anchor), hit))
        direction = (points[index] - anchor) / max(leg.length, 1e-12)
        clipped[index] = anchor + direction * max(distance - 0.01, 0.0)
    return clipped
