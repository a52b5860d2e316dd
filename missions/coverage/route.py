"""Route stage: the whole waypoint path, start → every cell → back to the start.

For every cell the two boustrophedon patterns (first pass left-to-right or
right-to-left in the cell's sweep frame), each flown either way, give four variants
with their entry and exit points. Transits between cells, and from and back to the
start, are shortest paths in the area's visibility graph (:mod:`.visibility`), so they
bend around holes on slightly inset corners instead of crossing them. The cheapest
order and variants come from :func:`.ordering.order_cells`; the entry of the first cell
is therefore the one nearest the start, all else equal.

Costs are lengths under the vehicle's turn model (:mod:`.turns`): for a fixed-wing the
pass-to-pass connections are charged as Dubins curves, so the pattern whose turns are
cheap wins.

Example (one rectangular cell, start at its lower-left corner):
    >>> from shapely.geometry import box
    >>> from missions.coverage.swaths import ParallelSwaths
    >>> from missions.coverage.turns import PointTurns
    >>> field = box(0, 0, 200, 120)
    >>> sweep = ParallelSwaths().generate(field, 10.0, 0.0)
    >>> route = plan_route([sweep], field, (0.0, 0.0), PointTurns())
    >>> route.points_m[:3].round(6).tolist()
    [[0.0, 0.0], [0.0, 5.0], [200.0, 5.0]]
    >>> round(route.length_m, 1)  # 12 × 200 m passes, 11 × 10 m connections, 5 m in, 115 m back
    2630.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from missions.coverage.cell_paths import CellPath, LegKind, PointRole, build_cell_path
from missions.coverage.errors import UncoverableAreaError
from missions.coverage.geometry import (
    GEOMETRY_TOLERANCE_M,
    holes_of,
    polygons_of,
    polyline_length_m,
)
from missions.coverage.ordering import VARIANTS, order_cells
from missions.coverage.swaths import CellSweep
from missions.coverage.turns import Pose, TurnModel
from missions.coverage.visibility import (
    DEFAULT_INSET_M,
    GeodesicDistances,
    VisibilityGraph,
)
from missions.coverage.wing_paths import WingPattern, approach, shore_lap, wing_cell_variants

MIN_TRANSIT_LEG_M = 5.0
"""Transit corners closer than this to a neighbour are merged where the area allows."""


@dataclass(frozen=True)
class Route:
    """The waypoint path in local metres, from the start back to the start.

    ``leg_kinds[i]`` is the kind of the straight leg from point i to point i+1;
    ``cell_spans[k]`` is ``(first, last)`` point index of the k-th cell flown, whose
    path is ``cell_paths[k]`` and passes ``cell_sweeps[k]`` (the camera runs from first
    to last); ``cell_order[k]`` is that cell's index in the input. A fixed wing's shore
    laps come after the cells: spans and paths (``lap`` True) with no sweep or order.
    """

    points_m: np.ndarray
    roles: tuple[PointRole, ...]
    leg_kinds: tuple[LegKind, ...]
    cell_spans: tuple[tuple[int, int], ...]
    cell_paths: tuple[CellPath, ...]
    cell_order: tuple[int, ...]
    cell_sweeps: tuple[CellSweep, ...]

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.points_m)


def cell_variants(
    sweep: CellSweep,
    *,
    spurs: bool,
    turnaround_m: float,
    area: Polygon | MultiPolygon,
    holes: Polygon | MultiPolygon,
    wing: WingPattern | None = None,
    min_spur_m: float = 0.0,
) -> list[CellPath]:
    """The four ways through one cell: pattern A, A reversed, pattern B, B reversed."""
    if wing is not None:
        return wing_cell_variants(sweep, wing)
    follow_boundary = spurs
    paths = []
    for left_to_right_first in (True, False):
        path = build_cell_path(
            sweep,
            left_to_right_first,
            spurs=spurs,
            follow_boundary=follow_boundary,
            turnaround_m=turnaround_m,
            free_space=area,
            holes=holes,
            min_spur_m=min_spur_m,
        )
        paths.extend([path, path.reversed()])
    return paths


def flown_length_m(path: CellPath, turns: TurnModel) -> float:
    """Length of a cell path as flown: passes straight, connections by the turn model
    (a shore lap: its polyline, whose corners turn a little each)."""
    if turns.min_turn_radius_m == 0.0 or path.lap:
        return path.length_m
    poses = np.array(pass_poses(path), dtype=float).reshape(-1, 2, 3)
    straight = float(np.sum(np.hypot(*(poses[:, 1, :2] - poses[:, 0, :2]).T)))
    if len(poses) < 2:
        return straight
    return straight + float(np.sum(turns.lengths_m(poses[:-1, 1], poses[1:, 0])))


def pass_poses(path: CellPath) -> list[tuple[Pose, Pose]]:
    """(start pose, end pose) of each straight flown segment that begins a pass, or a
    fixed wing's straight return (a one-way cell's, both ends :attr:`PointRole.RETURN`:
    a turnaround leg, flown straight like a pass, so timed and covering like one).

    With turnaround legs the flown pass runs from the lead-in point to the overshoot
    point, as the vehicle is meant to fly it straight (a fixed wing's may be two legs
    long at either end: its reach over a step in the outline, then its run-in).
    """
    points, roles, kinds = path.points_m, path.roles, path.leg_kinds
    poses: list[tuple[Pose, Pose]] = []
    for index, kind in enumerate(kinds):
        straight_return = roles[index] == roles[index + 1] == PointRole.RETURN
        if kind != LegKind.PASS and not straight_return:
            continue
        first, last = index, index + 1
        line = (points[index], points[index + 1])
        # Run-ins and run-outs on the pass's own line (not the overshoot of the pass
        # before, on its line, which a turnaround leg also joins).
        while (
            first > 0
            and kinds[first - 1] == LegKind.TURNAROUND
            and roles[first - 1] == PointRole.TURNAROUND
            and (first == index or _on_line(line, points[first - 1]))
        ):
            first -= 1
        while (
            last < len(kinds)
            and kinds[last] == LegKind.TURNAROUND
            and roles[last + 1] == PointRole.TURNAROUND
            and (last == index + 1 or _on_line(line, points[last + 1]))
        ):
            last += 1
        a, b = points[first], points[last]
        heading = math.atan2(b[1] - a[1], b[0] - a[0])
        poses.append(((float(a[0]), float(a[1]), heading), (float(b[0]), float(b[1]), heading)))
    return poses


def _on_line(line: tuple[np.ndarray, np.ndarray], point: np.ndarray) -> bool:
    """Whether ``point`` lies on the straight line through ``line``'s two points."""
    (ax, ay), (bx, by) = line
    length = math.hypot(bx - ax, by - ay)
    if length <= GEOMETRY_TOLERANCE_M:
        return False
    cross = (bx - ax) * (point[1] - ay) - (by - ay) * (point[0] - ax)
    return abs(cross) / length <= 1e-6 * max(1.0, length)


def plan_route(
    sweeps: Sequence[CellSweep],
    area: Polygon | MultiPolygon,
    start_m: tuple[float, float],
    turns: TurnModel,
    *,
    spurs: bool = True,
    turnaround_m: float = 0.0,
    inset_m: float = DEFAULT_INSET_M,
    wing: WingPattern | None = None,
    min_spur_m: float = 0.0,
    transit_area: Polygon | MultiPolygon | None = None,
    ways_out: WaysOut | None = None,
    keep_out: BaseGeometry | None = None,
) -> Route:
    """Order the cells, pick each cell's variant, and join everything with transits.

    ``transit_area`` (containing ``area``, see :func:`as_domain`: the whole survey area,
    say) is where transits may run at no extra cost; without it transits stay inside ``area`` where they can.
    A vehicle whose start lies outside its own piece but inside the survey flies straight
    over the survey to its piece, instead of charging every metre outside its piece
    (hundreds of metres of detour to spare a few outside it). No transit crosses
    ``keep_out`` (the vehicle's no-fly zones), inside the area or outside it.

    ``ways_out`` (:class:`WaysOut`, over an area containing ``area``) lays only the way
    from the start to the first cell and the way home, when the transits between cells
    stay in ``transit_area`` (or ``area``): a fixed wing's run-ins and turns are laid
    against its piece, but its straight way out and home, over the survey, must go round
    the survey's bays, not across them (a wing's piece seen alone has no bay to go
    round)."""
    sweeps = [sweep for sweep in sweeps if sweep.pass_count > 0]
    holes = holes_of(area)
    domain = area if transit_area is None else transit_area
    variants: list[CellPath] = []
    for sweep in sweeps:
        variants.extend(
            cell_variants(sweep, spurs=spurs, turnaround_m=turnaround_m, area=area, holes=holes,
                          wing=wing, min_spur_m=min_spur_m)
        )
    # Graph points: 0 is the start, then each variant's entry and exit.
    points: list[tuple[float, float]] = [(float(start_m[0]), float(start_m[1]))]
    for path in variants:
        points.extend([path.entry_m, path.exit_m])
    start_inside = domain.buffer(GEOMETRY_TOLERANCE_M).covers(Point(start_m))
    needs_outside = isinstance(domain, MultiPolygon) and len(domain.geoms) > 1
    # Turnaround points lie outside the area by request: the graph must reach them.
    allow_outside = needs_outside or not start_inside or turnaround_m > 0.0
    # An outside start's way in may be oblique (the link allowance) for a multirotor; a
    # fixed wing's way in is its turn onto the first pass (_wing_transit), laid from the
    # area's nearest point as before.
    free_link = not start_inside and wing is None
    graph = VisibilityGraph(domain, points, allow_outside=allow_outside, inset_m=inset_m,
                            link_point=0 if free_link else None, blocked=keep_out)
    distance = graph.distances()
    entry = 1 + 2 * np.arange(len(variants))
    exit_ = entry + 1
    if ways_out is not None:
        # The legs from and back to the start run over the way-out area: their lengths
        # there, not round the piece's own outline.
        distance[0, entry] = ways_out.distances_m(np.asarray(points)[entry])
        distance[exit_, 0] = ways_out.distances_m(np.asarray(points)[exit_])
    # A hair of the start leg's length breaks ties toward the entry nearest the start
    # (a round trip often costs the same entered from either end).
    start_cost = distance[0, entry] * (1.0 + 1e-9)
    end_cost = distance[exit_, 0]
    transit_cost = distance[np.ix_(exit_, entry)]
    inner_cost = np.array([flown_length_m(path, turns) for path in variants])
    # A cell cannot follow itself; the DP never revisits, but the heuristic reads this.
    for cell in range(len(sweeps)):
        block = slice(cell * VARIANTS, (cell + 1) * VARIANTS)
        transit_cost[block, block] = np.inf
    order = order_cells(start_cost, transit_cost, end_cost, inner_cost)
    legs = list(
        zip([0, *(int(exit_[n]) for n in order)], [*(int(entry[n]) for n in order), 0], strict=True)
    )
    if any(not np.isfinite(distance[a, b]) for a, b in legs):
        raise UncoverableAreaError(
            "some cells cannot be reached from the others without crossing a hole or leaving "
            "the area; check that the area is one connected piece around its holes"
        )

    # Outside the area a transit is either unavoidable (LINK) or reaching a requested
    # turnaround point; with turnarounds the start and parts are judged as LINK first.
    outside_kind = LegKind.LINK if (needs_outside or not start_inside) else LegKind.TURNAROUND
    builder = _RouteBuilder(area, outside_kind)
    builder.add_point(np.asarray(start_m, dtype=float), PointRole.START)
    spans: list[tuple[int, int]] = []
    previous_point = 0
    for node in order:
        from_start = previous_point == 0 and ways_out is not None
        corners = (ways_out.path_m(points[int(entry[node])], leaving=True)
                   if from_start and ways_out is not None
                   else graph.path_m(previous_point, int(entry[node])))
        if wing is not None and len(corners) >= 2:
            # The way out was laid in the way-out area, off the vehicle's zones: only
            # the turn onto the first pass is added to it.
            corners = _wing_transit(corners, variants[node].entry_heading_rad, wing,
                                    keep_in_turn_space=not from_start)
        # A wing's transit between cells is laid in its room (around a pond's core, say),
        # whose corners the area alone would judge as micro legs outside it.
        builder.add_transit(corners, laid_in=(ways_out.slack if from_start and ways_out
                                              else wing.allowed_slack if wing is not None
                                              else None))
        spans.append(builder.add_cell(variants[node]))
        previous_point = int(exit_[node])
    laps: list[CellPath] = []
    if wing is not None and sweeps:
        # A lap along each hole's shore after the cells (wing_paths.shore_lap).
        here = np.asarray(points[previous_point], dtype=float)
        for hole in polygons_of(holes):
            lap = shore_lap(hole, sweeps[0].swath_width_m, wing, here)
            if lap is None:
                continue
            hop = VisibilityGraph(domain, [tuple(here), lap.entry_m],
                                  allow_outside=allow_outside, inset_m=inset_m, blocked=keep_out)
            corners = hop.path_m(0, 1)
            if len(corners) == 0:
                continue
            if len(corners) >= 2:
                corners = _wing_transit(np.asarray(corners), lap.entry_heading_rad, wing)
            builder.add_transit(corners, laid_in=wing.allowed_slack)
            spans.append(builder.add_cell(lap))
            laps.append(lap)
            here = np.asarray(lap.exit_m, dtype=float)
    if ways_out is not None:
        last = here if laps else np.asarray(points[previous_point], dtype=float)
        builder.add_transit(ways_out.path_m((float(last[0]), float(last[1])), leaving=False),
                            end_role=PointRole.START, laid_in=ways_out.slack)
    elif laps:
        home = VisibilityGraph(domain, [(float(here[0]), float(here[1])),
                                      (float(start_m[0]), float(start_m[1]))],
                               allow_outside=allow_outside, inset_m=inset_m,
                               link_point=1 if free_link else None, blocked=keep_out)
        builder.add_transit(home.path_m(0, 1), end_role=PointRole.START)
    else:
        builder.add_transit(graph.path_m(previous_point, 0), end_role=PointRole.START)
    return Route(
        points_m=np.array(builder.points),
        roles=tuple(builder.roles),
        leg_kinds=tuple(builder.kinds),
        cell_spans=tuple(spans),
        cell_paths=(*(variants[node] for node in order), *laps),
        cell_order=tuple(node // VARIANTS for node in order),
        cell_sweeps=tuple(sweeps[node // VARIANTS] for node in order),
    )


def as_domain(transit_area: Polygon | MultiPolygon,
              area: Polygon | MultiPolygon) -> Polygon | MultiPolygon:
    """The transits' domain: ``transit_area`` with ``area`` in it (a piece simplified to
    the vehicle's scale may poke a hair beyond the survey it came from).

    >>> from shapely.geometry import box
    >>> as_domain(box(0, 0, 100, 10), box(0, 0, 50, 10.001)).bounds
    (0.0, 0.0, 100.0, 10.001)
    """
    if transit_area.buffer(GEOMETRY_TOLERANCE_M).covers(area):
        # Unioned, a staircase piece a hair off the survey's edge would add every step as
        # a corner (hundreds of graph nodes: minutes of shortest paths).
        return transit_area
    joined = transit_area.union(area)
    if isinstance(joined, (Polygon, MultiPolygon)):
        return joined
    return area


def _wing_transit(corners: np.ndarray, entry_heading_rad: float,
                  wing: WingPattern, *, keep_in_turn_space: bool = True) -> np.ndarray:
    """A fixed wing's transit to a cell entry: legs that leave the wing's allowed space
    (the graph knows the area, not the no-fly zones beside it that a run-out reaches)
    go round inside it (unless not ``keep_in_turn_space``: a way out laid over the
    survey), and the plane turns onto its first pass before the run-in, not at it
    (:func:`.wing_paths.approach`)."""
    kept = [corners[0]]
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        if keep_in_turn_space and not wing.fits(np.array([a, b])):
            kept.extend(wing.detour(a, b))
        kept.append(b)
    path = np.array(kept)
    return np.vstack([path[:-1], approach(path[-2], path[-1], entry_heading_rad, wing),
                      path[-1:]])


class WaysOut:
    """A vehicle's way from its start to its first cell and home, over ``area`` (a fixed
    wing's outer limit: the survey and its turnaround room, less its no-fly zones
    ``keep_out``), for every route a piece's planning tries: the start's distances to
    the cell ends (:class:`.visibility.GeodesicDistances`, one graph from the start) and
    the paths to the ends chosen, each laid once.

    A start outside the area goes in at its nearest stretch of boundary
    (:func:`.visibility.way_in_m`, a node of the graph): without it a wing's way in from
    a start west of a C went to the corner its straight line reached with the fewest
    metres outside, 700 m east. Unlike a multirotor's, a wing's way in is not let off
    obliquely (the link allowance): met at a slant, the first pass of ``test_run_e2e``'s
    field lost its first metres (flown coverage 0.984 → 0.97).

    Example (round the inner corner of an L from a start in its foot):
        >>> from shapely.geometry import box
        >>> ways = WaysOut(box(0, 0, 200, 50).union(box(0, 0, 50, 200)), (150.0, 25.0),
        ...                inset_m=0.0)
        >>> ways.path_m((25.0, 150.0), leaving=True).round(6).tolist()
        [[150.0, 25.0], [50.0, 50.0], [25.0, 150.0]]
    """

    def __init__(self, area: Polygon | MultiPolygon, start_m: tuple[float, float], *,
                 inset_m: float = DEFAULT_INSET_M, keep_out: BaseGeometry | None = None) -> None:
        self.area = area
        self.start_m = (float(start_m[0]), float(start_m[1]))
        self.inset_m = inset_m
        self.keep_out = keep_out
        self._reach = GeodesicDistances(area, self.start_m, inset_m=inset_m, blocked=keep_out)
        self.slack = area.buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(self.slack)
        self._start_inside = self.slack.covers(Point(self.start_m))
        self._paths: dict[tuple[float, float, bool], np.ndarray] = {}

    def distances_m(self, points_m: np.ndarray) -> np.ndarray:
        """Metres from the start to each of ``points_m`` (n, 2) over the area."""
        return self._reach.distances_m(points_m)

    def path_m(self, end_m: tuple[float, float] | Sequence[float], leaving: bool) -> np.ndarray:
        """Corners from the start to ``end_m`` (``leaving``) or from ``end_m`` home."""
        end = (float(end_m[0]), float(end_m[1]))
        key = (end[0], end[1], leaving)
        path = self._paths.get(key)
        if path is None:
            graph = VisibilityGraph(self.area, [self.start_m, end],
                                    allow_outside=not self._start_inside, inset_m=self.inset_m,
                                    link_point=None if self._start_inside else 0,
                                    blocked=self.keep_out, link_allowance=False)
            path = graph.path_m(0, 1) if leaving else graph.path_m(1, 0)
            self._paths[key] = path
        return path.copy()


class _RouteBuilder:
    """Appends transits and cell paths, labelling every leg."""

    def __init__(self, area: Polygon | MultiPolygon, outside_kind: LegKind) -> None:
        self.area_slack = area.buffer(GEOMETRY_TOLERANCE_M)
        self.outside_kind = outside_kind
        self.points: list[np.ndarray] = []
        self.roles: list[PointRole] = []
        self.kinds: list[LegKind] = []
        self._pending_kind = LegKind.TRANSIT

    def add_point(self, point: np.ndarray, role: PointRole, kind: LegKind | None = None) -> None:
        if self.points:
            self.kinds.append(kind if kind is not None else LegKind.TRANSIT)
        self.points.append(np.asarray(point, dtype=float))
        self.roles.append(role)

    def add_transit(self, corners: np.ndarray, end_role: PointRole | None = None,
                    laid_in: BaseGeometry | None = None) -> None:
        """Corners from the current point (excluded) to the next target (included), laid
        in ``laid_in`` (None: the area; a way out over the survey: its area with a hair of
        slack, where a corner beside the start may be merged only if the shortcut stays
        in it)."""
        region = self.area_slack if laid_in is None else laid_in
        corners = self._without_micro_legs(np.asarray(corners, dtype=float), region)
        for index, corner in enumerate(corners[1:], start=1):
            last = index == len(corners) - 1
            leg = LineString([corners[index - 1], corner])
            inside = leg.length == 0.0 or self.area_slack.covers(leg)
            kind = LegKind.TRANSIT if inside else self.outside_kind
            if last and end_role is None:
                # The target is a cell entry; add_cell appends it with its own role.
                self._pending_kind = kind
                return
            self.add_point(corner, end_role if last and end_role else PointRole.TRANSIT, kind)

    def _without_micro_legs(self, corners: np.ndarray, region: BaseGeometry) -> np.ndarray:
        """Drop inner corners within :data:`MIN_TRANSIT_LEG_M` of a neighbour (an inset
        corner beside the start, two shore vertices) where the shortcut is as inside
        ``region`` as the legs it replaces."""
        kept = [corners[0]]
        for index in range(1, len(corners) - 1):
            corner, following = corners[index], corners[index + 1]
            if (
                min(math.dist(corner, kept[-1]), math.dist(corner, following))
                < MIN_TRANSIT_LEG_M
            ):
                shortcut = LineString([kept[-1], following])
                legs = LineString([kept[-1], corner, following])
                if region.covers(shortcut) or not region.covers(legs):
                    continue
            kept.append(corner)
        kept.append(corners[-1])
        return np.array(kept)

    def add_cell(self, path: CellPath) -> tuple[int, int]:
        kind = self._pending_kind
        self._pending_kind = LegKind.TRANSIT
        first = len(self.points)
        self.add_point(path.points_m[0], path.roles[0], kind)
        for point, role, leg_kind in zip(
            path.points_m[1:], path.roles[1:], path.leg_kinds, strict=True
        ):
            self.add_point(point, role, leg_kind)
        return first, len(self.points) - 1
