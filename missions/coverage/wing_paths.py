"""The waypoint path of a fixed wing through one cell, as a real autopilot flies it.

Part of the route stage, used instead of :func:`.cell_paths.build_cell_path` when the
vehicle is a fixed wing flown by its flight model (:class:`WingPattern`). ArduPlane's
L1 navigation (``libraries/AP_L1_Control/AP_L1_Control.cpp``) turns early at a
waypoint and converges on a line over about one L1 distance, so a plan of corner
waypoints leaves gaps at every lane change (issue 8: 87.6 % flown of 99.98 % planned).
Here:

* **Run-in and run-out.** Each pass is extended at both ends by up to the settle
  distance (:attr:`missions.flight_model.FixedWingModel.settle_distance_m`), as far as
  the allowed space reaches, so the vehicle is on its line before the pass begins.
* **Lane changes at the turn radius.** Passes closer than ``2R`` cannot be joined by a
  plain U-turn, so they are flown in a skipped-line pattern (blocks of ``2k`` passes:
  ``0, k, 1, k+1, …``, every lane change at least ``k − 1 ≥ 2R / swath`` lanes wide).
  Each lane change is the Dubins curve between the two extended pass ends, written
  out as waypoints every :data:`TURN_STEP_RAD` of heading, which the autopilot flies.
* **Allowed space.** Run-ins, run-outs and turns stay in ``allowed_m`` (the area, plus
  ``turnaround_m`` around it when the user allows turns outside, never a hole or a
  no-fly zone). Where a turn does not fit, both pass ends move back inside until it
  does: the vehicle turns inside the area and the covered fraction says what is lost.
* **One way toward a shore.** A cell whose passes end at a shore on one side (a pond,
  a no-fly zone, an outline without turn room) and have room on the other
  (:func:`shore_side`) is flown one way: every pass toward the shore, entered with its
  full run-in from the open side; at the shore a U-turn of the turn radius onto a
  *return* ``2R`` to one side, flown back to the open side, where the next pass's
  turn and run-in have room (:func:`_return`; inside the area where it fits, else in
  the turn room). Flown both ways, every other pass would start at the shore with no
  run-in and the plane would still be converging on its line for 1.5 L1 (issue 8:
  the pond field's wing flew 96.6 % of its piece, the gaps all in the cells above and
  below the pond). The other ways out were worse: a run-in over the pond is a leg over
  a hole (the README and issue 8 forbid it, and ``in_holes_m`` is a floor); no sweep
  angle keeps passes off the shore of a hole inside the area; cutting the cells
  differently moves the pass ends, not the shore; a lap along the shore alone covers a
  band one swath wide, not the 1.5 L1 (134 m at 22 m/s) the run-in needs. The returns
  cost about one more pass per lane of those cells, and they are timed (they are flown
  straight, like passes).
* **A lap along each shore.** The passes toward a shore stop where their U-turn fits,
  up to a turn radius short of it; after the cells the plane flies once round each
  hole half a swath off its shore (:func:`shore_lap`, where it fits), which covers
  those pass ends and the wedges where the shore slants.

Legs: run-in/run-out and turn legs are ``TURNAROUND`` legs (the room the vehicle needs
to turn), passes are ``PASS``; turn waypoints have the role ``TURN``, a return's ends
``RETURN`` (its leg a ``TURNAROUND`` leg: the way back to open room).

Example (a 1000 × 600 m field, 60 m swath, R = 50 m, 120 m of room allowed outside):
    >>> from shapely.geometry import box
    >>> from missions.coverage.swaths import ParallelSwaths
    >>> field = box(0, 0, 1000, 600)
    >>> pattern = WingPattern(radius_m=50.0, settle_m=80.0, allowed_m=field.buffer(120.0))
    >>> sweep = ParallelSwaths().generate(field, 60.0, 0.0)
    >>> skip_stride(sweep.swath_width_m, pattern.radius_m)
    3
    >>> pass_order(10, 3)
    [0, 3, 1, 4, 2, 5, 8, 6, 9, 7]
    >>> path = build_wing_cell_path(sweep, True, pattern)
    >>> path.pass_count, bool(path.points_m[:, 0].min() < -60.0)
    (10, True)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from missions.coverage.cell_paths import CellPath, LegKind, PointRole
from missions.coverage.geometry import GEOMETRY_TOLERANCE_M
from missions.coverage.swaths import CellSweep
from missions.coverage.turns import DubinsTurns, Pose
from missions.coverage.visibility import VisibilityGraph

TURN_STEP_RAD = math.pi / 3.0
"""Turn waypoints every 60° of heading, one turn radius apart: a half circle is three
legs. ArduPlane accepts a waypoint within ``WP_RADIUS`` (50 m stock) or past its finish
line (``ArduPlane/Parameters.cpp``: WP_RADIUS), so denser turn points would be passed
several at a time and cost mission items for nothing."""

MIN_TURN_LEG_FRACTION = 0.25
"""Turn waypoints at least a quarter of the turn radius apart."""

RUN_IN_FACTOR = 1.5
"""Run-ins and run-outs are 1.5 × the flight model's settle distance (one L1 distance):
after a lane change the plane comes onto the line 5–10 m past it and L1 guidance, a
second-order law of period NAVL1_PERIOD and damping NAVL1_DAMPING, takes about 1.5 L1
to come within a couple of metres (bench_flight: strips 9 m wide and 125 m long left
at every pass end with a run-in of one L1)."""

BULB_RUN_IN_FACTOR = 2.0
"""A pass entered from a bulb turn (a lane change under ``2R``: the plane swings out
and loops back), and a cell's first pass (entered from an approach loop), get twice
the run-in where the room allows: it leaves the loop off
its line and across it (``fleet demo``'s wing came onto a pass 11 m off after a run-in
of 1.5 L1 and left a wedge of 430 m² uncovered)."""

SEARCH_STEPS = 12
"""Bisection steps when a turn has to move inside (about 1 m on a 2 km pass)."""


@dataclass(frozen=True)
class WingPattern:
    """A fixed wing's turning: radius, run-in length and the space it may use (local m)."""

    radius_m: float
    settle_m: float
    allowed_m: BaseGeometry
    area_m: BaseGeometry | None = None
    """Where a pass may lie (the area being surveyed); None: anywhere in ``allowed_m``."""
    shore_slack_m: float = 0.0
    """How far the holes of the area planned on may lie beyond the real shores (the
    simplification to the vehicle's scale grows them by up to its tolerance)."""
    _prepared: BaseGeometry = field(init=False, repr=False, compare=False)
    _area_prepared: BaseGeometry = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        slack = self.allowed_m.buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(slack)
        object.__setattr__(self, "_prepared", slack)
        area = slack if self.area_m is None else self.area_m.buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(area)
        object.__setattr__(self, "_area_prepared", area)

    @property
    def allowed_slack(self) -> BaseGeometry:
        """The allowed space with a hair of slack, prepared (what :meth:`fits` judges in)."""
        return self._prepared

    def area_covers(self, geometry: BaseGeometry) -> bool:
        """Whether ``geometry`` lies in the area."""
        return bool(self._area_prepared.covers(geometry))

    def holds_pass(self, start_m: np.ndarray, end_m: np.ndarray) -> bool:
        """Whether a pass from ``start_m`` to ``end_m`` lies in the area."""
        return bool(self._area_prepared.covers(LineString([start_m, end_m])))

    def pass_end(self, start_m: np.ndarray, toward_m: np.ndarray) -> np.ndarray | None:
        """Where a pass from ``start_m`` heading for ``toward_m`` leaves the area (up to
        twice as far; a boundary a centimetre off the lane's own end moves it), None
        when ``start_m`` is not in it."""
        area = self.allowed_m if self.area_m is None else self.area_m
        reach = LineString([start_m, start_m + 2.0 * (np.asarray(toward_m) - start_m)])
        origin = shapely.points(start_m)
        for piece in getattr(inside := area.intersection(reach), "geoms", [inside]):
            if piece.geom_type == "LineString" and piece.distance(origin) <= GEOMETRY_TOLERANCE_M:
                coords = np.asarray(piece.coords)
                return coords[int(np.argmax(np.hypot(*(coords - start_m).T)))]
        return None

    def detour(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Inner corners of the shortest way from ``a`` to ``b`` inside the allowed space
        (none when the straight leg fits)."""
        if self.fits(np.array([a, b])):
            return np.empty((0, 2))
        space = self.allowed_m
        if not isinstance(space, Polygon | MultiPolygon):
            return np.empty((0, 2))
        graph = VisibilityGraph(space, [tuple(a), tuple(b)])
        path = graph.path_m(0, 1)
        return np.asarray(path, dtype=float)[1:-1] if path is not None else np.empty((0, 2))

    def fits(self, points_m: np.ndarray) -> bool:
        """Whether the polyline stays in the allowed space."""
        if len(points_m) < 2:
            return bool(self._prepared.covers(shapely.points(points_m[0])))
        return bool(self._prepared.covers(LineString(points_m)))


def skip_stride(swath_width_m: float, radius_m: float) -> int:
    """``k`` of the skipped-line pattern: 1 (plain boustrophedon) when adjacent passes
    are at least ``2R`` apart, else the smallest ``k`` with ``(k − 1) · swath ≥ 2R``."""
    return int(skip_strides(np.array([swath_width_m]), radius_m)[0])


def skip_strides(swath_widths_m: np.ndarray, radius_m: float) -> np.ndarray:
    """:func:`skip_stride` for many swath widths at once."""
    lanes = np.ceil(2.0 * radius_m / np.asarray(swath_widths_m, dtype=float) - 1e-9)
    return np.where(lanes <= 1, 1, lanes + 1).astype(int)


def pass_order(count: int, stride: int) -> list[int]:
    """The order of ``count`` passes in blocks of ``2 · stride`` (see the module docstring);
    a last, shorter block is interleaved the same way at half its size."""
    if stride <= 1:
        return list(range(count))
    order: list[int] = []
    base, block = 0, 0
    while base < count:
        size = min(2 * stride, count - base)
        half = stride if size == 2 * stride else (size + 1) // 2
        lower = list(range(base, base + half))
        upper = list(range(base + half, base + size))
        first, second = (lower, upper) if block % 2 == 0 else (upper, lower)
        for index in range(max(len(first), len(second))):
            if index < len(first):
                order.append(first[index])
            if index < len(second):
                order.append(second[index])
        base += size
        block += 1
    return order


def run_ins_m(radius_m: float, settle_distance_m: float,
              turnaround_m: float) -> tuple[float, float, float]:
    """How far a wing's passes run on past their ends, as :func:`build_wing_cell_path`
    lays them with ``turnaround_m`` of room beyond the area: at each end of a lane change
    :data:`RUN_IN_FACTOR` settle distances where the turn's far side (a turn radius
    on) still fits, negative (the turn pulled inside) with less room than a radius;
    before the first pass its approach's run-in, :data:`BULB_RUN_IN_FACTOR` times as
    long, and after the last the run-out, each as far as the room reaches. Returns
    ``(lane change, first, last)`` in metres.

        >>> run_ins_m(30.0, 70.0, 90.0)  # 105 m wanted: 60 fit before the turn
        (60.0, 90.0, 90.0)
        >>> run_ins_m(30.0, 70.0, 0.0)  # no room: turns a radius inside
        (-30.0, 0.0, 0.0)
    """
    wanted = RUN_IN_FACTOR * settle_distance_m
    return (min(wanted, turnaround_m - radius_m), min(BULB_RUN_IN_FACTOR * wanted, turnaround_m),
            min(wanted, turnaround_m))


def lane_changes_m(ys_m: np.ndarray, enter_m: np.ndarray, leave_m: np.ndarray,
                   radius_m: float, spacing_m: float | np.ndarray) -> np.ndarray:
    """The length of a wing's lane changes (run-ins and run-outs not counted) over passes
    ``spacing_m`` apart on the lines ``y = ys_m`` from ``enter_m`` to ``leave_m`` (one
    pass per line, the lines in order; a row each for many lawnmowers of as many passes,
    ``spacing_m`` one per row), flown in :func:`pass_order` as :func:`build_wing_cell_path`
    flies them: each the Dubins curve from one pass's end to the next's start, whose ends
    are staggered where the piece's edge slants (a U-turn of ``πR`` plus the straight
    ``hypot(stagger, lateral − 2R)``; a bulb loop, ``(4π/3)R`` plus the lateral and the
    stagger, under ``2R``); of the two first directions the shorter. Timed as U-turns of
    the mean skipped-line jump alone, a wing's lane changes on a slanted piece were a
    third short (bench_division's U-44: 557 m a lane change planned, 285 m estimated).

        >>> ys = np.array([0.0, 40.0, 80.0, 120.0])
        >>> square = lane_changes_m(ys, np.zeros(4), np.full(4, 500.0), 30.0, 40.0)
        >>> slanted = lane_changes_m(ys, ys, 500.0 + ys, 30.0, 40.0)
        >>> round(float(square)), round(float(slanted - square)) > 100
        (394, True)
    """
    ys, enter, leave = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (ys_m, enter_m, leave_m))
    rows, count = ys.shape
    total = np.zeros(rows)
    if count < 2:
        return total if np.ndim(ys_m) > 1 else total[0]
    spacing = np.broadcast_to(np.asarray(spacing_m, dtype=float), (rows,))
    strides = skip_strides(np.maximum(spacing, 1e-6), radius_m)
    for stride in np.unique(strides):
        row = strides == stride
        a, b, even = _lane_change_pairs(count, int(stride))
        lateral = np.abs(ys[row][:, a] - ys[row][:, b])
        # Pass t flown towards +x ends at its leave, the next (towards -x) starts at its own.
        at_leave = np.abs(leave[row][:, a] - leave[row][:, b])
        at_enter = np.abs(enter[row][:, a] - enter[row][:, b])
        turn = lateral >= 2.0 * radius_m
        fixed = np.where(turn, math.pi * radius_m, (4.0 * math.pi / 3.0) * radius_m + lateral)
        straight = lateral - 2.0 * radius_m
        staggered = [np.sum(np.where(turn, np.hypot(stagger, straight), stagger), axis=1)
                     for stagger in (np.where(even, at_leave, at_enter),
                                     np.where(even, at_enter, at_leave))]
        total[row] = fixed.sum(axis=1) + np.minimum(*staggered)
    return total if np.ndim(ys_m) > 1 else total[0]


@functools.lru_cache(maxsize=1024)
def _lane_change_pairs(count: int, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lines each lane change of :func:`pass_order` leaves and joins, and whether it
    is an even one (after a pass in the first direction)."""
    order = np.asarray(pass_order(count, stride))
    return order[:-1], order[1:], np.arange(count - 1) % 2 == 0


def _spread(curve: np.ndarray, min_leg_m: float) -> np.ndarray:
    """The interior waypoints of ``curve`` (its ends excluded), none closer than
    ``min_leg_m`` to the previous one or to the curve's end: a Dubins word's short
    straight piece would otherwise leave a leg of centimetres."""
    kept: list[np.ndarray] = []
    previous = curve[0]
    for point in curve[1:-1]:
        if math.dist(point, previous) >= min_leg_m and math.dist(point, curve[-1]) >= min_leg_m:
            kept.append(point)
            previous = point
    return np.array(kept).reshape(-1, 2)


def _turn(out_pose: Pose, in_pose: Pose, radius_m: float) -> np.ndarray:
    """Waypoints of the Dubins curve between two poses, ends included."""
    return DubinsTurns(radius_m).sample(out_pose, in_pose, TURN_STEP_RAD * radius_m)


def approach(previous_m: np.ndarray, entry_m: np.ndarray, entry_heading_rad: float,
             pattern: WingPattern) -> np.ndarray:
    """Waypoints between ``previous_m`` and a cell's entry (its run-in start) so the
    vehicle arrives there heading along the pass: the Dubins curve from ``previous_m``
    (heading at the entry) to the entry pose, inner points only, when it fits in the
    allowed space; none otherwise (the straight transit is kept). A transit that ends at
    the entry from the pass's far side would make the plane turn 180° at the run-in
    start and arrive across its first pass (issue 8: the first pass is the worst flown).

    >>> from shapely.geometry import box
    >>> pattern = WingPattern(radius_m=50.0, settle_m=80.0, allowed_m=box(-500, -500, 500, 500))
    >>> points = approach(np.array([0.0, 300.0]), np.array([0.0, -100.0]), math.pi / 2, pattern)
    >>> len(points) > 3, bool(points[:, 1].min() < -100.0)  # a loop south of the entry
    (True, True)
    """
    gap = np.asarray(entry_m, dtype=float) - np.asarray(previous_m, dtype=float)
    if float(np.hypot(*gap)) < GEOMETRY_TOLERANCE_M:
        return np.empty((0, 2))
    start_heading = math.atan2(gap[1], gap[0])
    curve = _turn((float(previous_m[0]), float(previous_m[1]), start_heading),
                  (float(entry_m[0]), float(entry_m[1]), entry_heading_rad), pattern.radius_m)
    points = _spread(curve, MIN_TURN_LEG_FRACTION * pattern.radius_m)
    # The legs flown are those between the kept points, not the finer curve.
    if not pattern.fits(np.vstack([previous_m, points, entry_m])):
        return np.empty((0, 2))
    return points


SHORE_BLOCKED_FRACTION = 0.5
"""A cell is flown one way (:func:`shore_side`) when at least this fraction of its
passes cannot run out on one side and every pass can run in from the other."""


def shore_side(sweep: CellSweep, pattern: WingPattern) -> int:
    """Which end of ``sweep``'s passes is a shore: +1 the right ends (sweep frame), −1
    the left ends, 0 neither.

    A pass end is *blocked* when a straight run of the settle distance beyond it leaves
    the allowed space (a hole's shore, a no-fly zone, the outline without
    ``turnaround_m``). A pass that starts at a blocked end has no run-in: after the
    lane change the plane is still converging on the line for about 1.5 L1 and leaves
    strips uncovered (issue 8: the pond field's wing flew 96.6 % of its piece, the
    gaps all in the cells above and below the pond). When most passes are blocked at
    one end and none at the other, the cell is flown one way, every pass toward the
    shore (:func:`build_wing_cell_path`).
    """
    if sweep.pass_count == 0:
        return 0
    angle = math.radians(sweep.sweep_angle_deg)
    along = np.array([math.cos(angle), math.sin(angle)])
    lefts = sweep.to_local(np.column_stack((sweep.x_left_m, sweep.ys_m)))
    rights = sweep.to_local(np.column_stack((sweep.x_right_m, sweep.ys_m)))
    settle = pattern.settle_m
    blocked_left = sum(not pattern.fits(np.array([p, p - settle * along])) for p in lefts)
    blocked_right = sum(not pattern.fits(np.array([p, p + settle * along])) for p in rights)
    needed = max(1, math.ceil(SHORE_BLOCKED_FRACTION * sweep.pass_count))
    if blocked_right >= needed and blocked_left == 0:
        return 1
    if blocked_left >= needed and blocked_right == 0:
        return -1
    return 0


def wing_cell_variants(sweep: CellSweep, pattern: WingPattern) -> list[CellPath]:
    """The four ways through one cell (:data:`.ordering.VARIANTS`): each pattern and its
    reverse; a one-way cell (:func:`shore_side`) cannot be reversed (every pass would
    start at the shore), so its variants are its two lane orders, each twice."""
    side = shore_side(sweep, pattern)
    returns: dict[int, _Pass | None] = {}  # a lane's return is the same in either order
    first = build_wing_cell_path(sweep, True, pattern, side=side, returns=returns)
    second = build_wing_cell_path(sweep, False, pattern, side=side, returns=returns)
    if side != 0:
        return [first, first, second, second]
    return [first, first.reversed(), second, second.reversed()]


@dataclass(frozen=True)
class _Pass:
    """One straight flight of the cell path (local m): nominal start and end, unit
    direction."""

    start: np.ndarray
    end: np.ndarray
    direction: np.ndarray
    is_return: bool = False
    """A one-way cell's return: flown away from the shore after a U-turn, so without a
    run-in; the cell's lanes are covered by the passes toward the shore."""
    reach_start_m: float = 0.0
    """How far the line is flown on before ``start`` to cover the cell beside a step in
    the outline (:attr:`.swaths.CellSweep.reach_left_m`); 0: none, the run-in only."""
    reach_end_m: float = 0.0
    """The same past ``end``."""


class _TurnLegs:
    """The legs flown from pass end ``end`` round to the next pass's ``start``, both
    extended by ``ext`` along ``direction`` (:meth:`at`): ``end`` (or where the pass
    stops short of it), the curve's ends and its kept inner points, ``start`` (alike).

    The turn's poses move together along the pass, so its Dubins curve only moves with
    them: it is sampled once, and each extension a search tries is that curve shifted
    (a wing's planning tried some 20,000 extensions on a 100-vehicle star, most of its
    time in sampling the same curves again).

        >>> legs = _TurnLegs(np.array([0.0, 0.0]), np.array([0.0, 60.0]),
        ...                  np.array([1.0, 0.0]), 30.0)
        >>> legs.at(10.0)[0].tolist(), legs.at(10.0)[-1].tolist()
        ([0.0, 0.0], [0.0, 60.0])
        >>> bool(np.allclose(legs.at(10.0)[1:-1], legs.at(0.0)[1:-1] + [10.0, 0.0]))
        True
    """

    def __init__(self, end: np.ndarray, start: np.ndarray, direction: np.ndarray,
                 radius_m: float) -> None:
        self.end, self.start, self.direction = end, start, direction
        heading = math.atan2(direction[1], direction[0])
        curve = _turn((end[0], end[1], heading), (start[0], start[1], heading + math.pi),
                      radius_m)
        # Judged on the legs flown: the kept turn points, not the finer curve, which a
        # leg between two kept points may cut inside (a no-fly zone's corner).
        kept = _spread(curve, MIN_TURN_LEG_FRACTION * radius_m)
        self._turn = np.vstack([curve[:1], kept, curve[-1:]])

    def at(self, ext: float) -> np.ndarray:
        # A turn pulled in (ext < 0) leaves the passes short of their nominal ends,
        # which are not flown (a return's may lie in the pond).
        back = min(ext, 0.0) * self.direction
        return np.vstack([self.end + back, self._turn + ext * self.direction,
                          self.start + back])


def _turn_extension(turn: _TurnLegs, low_m: float, pattern: WingPattern,
                    then_m: np.ndarray | None = None) -> float | None:
    """:func:`_search_extension` from the settle distance, or from
    :data:`BULB_RUN_IN_FACTOR` times it for a bulb turn when that fits."""
    direction = turn.direction
    offset = np.asarray(turn.start, dtype=float) - np.asarray(turn.end, dtype=float)
    lateral = abs(float(offset[0] * direction[1] - offset[1] * direction[0]))
    if lateral < 2.0 * pattern.radius_m - GEOMETRY_TOLERANCE_M:
        longer = _search_extension(turn, BULB_RUN_IN_FACTOR * pattern.settle_m,
                                   pattern.settle_m, pattern, then_m)
        if longer is not None:
            return longer
    return _search_extension(turn, pattern.settle_m, low_m, pattern, then_m)


def _search_extension(turn: _TurnLegs, want_m: float, low_m: float, pattern: WingPattern,
                      then_m: np.ndarray | None = None) -> float | None:
    """How far past the turn's ``end`` (negative: before it) it can begin towards its
    ``start`` and stay in the allowed space: ``want_m`` if it fits, else the largest
    fitting value down to ``low_m`` (bisection), None if not even that fits.
    ``then_m``, the far end of the next pass, makes that pass's leg part of the check
    (a one-way cell's return, which is not inside the cell by construction)."""

    def fits(ext: float) -> bool:
        legs = turn.at(ext)
        if then_m is not None:
            legs = np.vstack([legs, then_m])
        return pattern.fits(legs)

    if fits(want_m):
        return want_m
    if not fits(low_m):
        return None
    bad, good = want_m, low_m
    for _ in range(SEARCH_STEPS):
        mid = 0.5 * (bad + good)
        if fits(mid):
            good = mid
        else:
            bad = mid
    return good


def _passes(sweep: CellSweep, left_to_right_first: bool, pattern: WingPattern,
            side: int, returns: dict[int, _Pass | None] | None = None
            ) -> tuple[list[_Pass], list[bool]]:
    """The straight flights of the cell in flying order, and for each whether the
    next pass's leg must be checked with the turn before it.

    Both ways (``side`` 0): the skipped-line order, directions alternating. One way
    (``side`` ±1, toward the shore): the lanes in order (``left_to_right_first``: from
    the lowest across the sweep), each flown toward the shore and followed by a return
    away from it on a line ``2R`` to one side (a U-turn of the turn radius at the
    shore), the side whose U-turn reaches closer to the shore."""
    angle = math.radians(sweep.sweep_angle_deg)
    along = np.array([math.cos(angle), math.sin(angle)])
    across = np.array([-along[1], along[0]])

    def local(x: float, y: float) -> np.ndarray:
        return sweep.to_local(np.array([[x, y]]))[0]

    lefts = [local(float(sweep.x_left_m[i]), float(sweep.ys_m[i])) for i in range(sweep.pass_count)]
    rights = [local(float(sweep.x_right_m[i]), float(sweep.ys_m[i]))
              for i in range(sweep.pass_count)]
    count = sweep.pass_count
    reach_left = (sweep.reach_left_m if sweep.reach_left_m is not None else np.zeros(count))
    reach_right = (sweep.reach_right_m if sweep.reach_right_m is not None else np.zeros(count))
    if side == 0:
        order = pass_order(count, skip_stride(sweep.swath_width_m, pattern.radius_m))
        first_sign = 1.0 if left_to_right_first else -1.0
        passes = []
        for t, index in enumerate(order):
            sign = first_sign * (-1.0) ** t
            if sign > 0:
                passes.append(_Pass(lefts[index], rights[index], along,
                                    reach_start_m=float(reach_left[index]),
                                    reach_end_m=float(reach_right[index])))
            else:
                passes.append(_Pass(rights[index], lefts[index], -along,
                                    reach_start_m=float(reach_right[index]),
                                    reach_end_m=float(reach_left[index])))
        return passes, [False] * len(passes)
    lanes = list(range(count)) if left_to_right_first else list(range(count - 1, -1, -1))
    toward = float(side)
    flights: list[tuple[_Pass, _Pass | None]] = []
    known = {} if returns is None else returns
    for index in lanes:
        start, end = (lefts[index], rights[index]) if side > 0 else (rights[index], lefts[index])
        if index not in known:
            known[index] = _return(start, end, toward * along, across, pattern)
        flights.append((_Pass(start, end, toward * along), known[index]))
    # The last lane needs no return (the cell is left from its shore end), so a lane
    # with none (beside the outline, the other side in the pond) is flown last.
    stranded = [k for k, (_, back) in enumerate(flights) if back is None]
    if len(stranded) > 1:
        # More than one lane has no room to return beside it (a thin cell): the cell
        # is flown both ways after all.
        return _passes(sweep, left_to_right_first, pattern, 0)
    if stranded:
        flights.append(flights.pop(stranded[0]))
    passes, check_leg = [], []
    for pass_, back in flights:
        passes.append(pass_)
        check_leg.append(False)
        if back is not None:
            passes.append(back)
            check_leg.append(True)
    return passes, check_leg


def _return(start: np.ndarray, end: np.ndarray, direction: np.ndarray, across: np.ndarray,
            pattern: WingPattern) -> _Pass | None:
    """The return beside a pass flown from ``start`` to ``end`` (at the shore): on the
    line ``2R`` to one side, from where its U-turn leaves it to the outline (when it
    lies in the area) or for the pass's length (in the turn room, when it does not);
    of the two sides the one whose U-turn reaches closer to the shore, then the one in
    the area. None when neither fits."""
    low = -0.45 * float(np.hypot(*(end - start)))
    best: tuple[float, bool, _Pass] | None = None
    for offset in (2.0 * pattern.radius_m, -2.0 * pattern.radius_m):
        back_start, far = end + offset * across, start + offset * across
        # The U-turn is checked with the first half of the return; all of it below.
        ext = _turn_extension(_TurnLegs(end, back_start, direction, pattern.radius_m), low,
                              pattern, 0.5 * (back_start + far))
        if ext is None:
            continue
        flown_from = back_start + min(ext, 0.0) * direction
        back_end = pattern.pass_end(flown_from, far)
        inside = back_end is not None and pattern.fits(np.array([flown_from, back_end]))
        if not inside:
            if not pattern.fits(np.array([flown_from, far])):
                continue
            back_end = far
        assert back_end is not None
        rank = (round(ext, 0), inside)
        if best is None or rank > (round(best[0], 0), best[1]):
            best = (ext, inside, _Pass(back_start, back_end, -direction, is_return=True))
    return best[2] if best is not None else None


def build_wing_cell_path(sweep: CellSweep, left_to_right_first: bool,
                         pattern: WingPattern, *, side: int | None = None,
                         returns: dict[int, _Pass | None] | None = None) -> CellPath:
    """The fixed-wing path through ``sweep``'s passes (see the module docstring), one
    way toward a shore where :func:`shore_side` finds one (``side``: its answer, when
    known; ``returns``: the lanes' returns found so far, filled in)."""
    if side is None:
        side = shore_side(sweep, pattern)
    passes, check_leg = _passes(sweep, left_to_right_first, pattern, side, returns)
    count = len(passes)
    # Each pass flown on over a step in the outline where it reaches one (its reach):
    # its turns and run-ins are laid from there.
    starts = [p.start - p.reach_start_m * p.direction for p in passes]
    ends = [p.end + p.reach_end_m * p.direction for p in passes]
    lengths = [float(np.hypot(*(e - s))) for s, e in zip(starts, ends, strict=True)]

    # Extension at each pass end: > 0 runs past it, < 0 turns before it.
    start_ext = [0.0] * count
    end_ext = [0.0] * count
    turns: list[np.ndarray] = []
    settle = pattern.settle_m
    for t in range(count - 1):
        direction = passes[t].direction
        # Turns pulled in from both ends of a pass leave at least a tenth of it.
        low = -0.45 * min(lengths[t], lengths[t + 1])
        turn = _TurnLegs(ends[t], starts[t + 1], direction, pattern.radius_m)
        chosen = _turn_extension(turn, low, pattern, ends[t + 1] if check_leg[t + 1] else None)
        if chosen is None:
            # No turn at this radius fits (both ends on a pond's shore, a thin cell): the
            # waypoints go round inside the allowed space and the plane's real turn
            # shows up in the estimates' turn_outside_m.
            end_ext[t], start_ext[t + 1] = 0.0, 0.0
            turns.append(pattern.detour(ends[t], starts[t + 1]))
            continue
        end_ext[t], start_ext[t + 1] = chosen, chosen
        turns.append(turn.at(chosen)[2:-2])

    def lead(point: np.ndarray, direction: np.ndarray, want_m: float = settle) -> float:
        """Run-in before the first pass / run-out after the last, as far as allowed."""
        if pattern.fits(np.array([point, point + want_m * direction])):
            return want_m
        if want_m > settle and pattern.fits(np.array([point, point + settle * direction])):
            return settle
        good, bad = 0.0, settle
        for _ in range(SEARCH_STEPS):
            mid = 0.5 * (good + bad)
            if pattern.fits(np.array([point, point + mid * direction])):
                good = mid
            else:
                bad = mid
        return good

    # The cell is entered from an approach turn (:func:`approach`), which the plane
    # leaves off its line as it leaves a bulb.
    start_ext[0] = lead(starts[0], -passes[0].direction, BULB_RUN_IN_FACTOR * settle)
    end_ext[-1] = lead(ends[-1], passes[-1].direction)

    points: list[np.ndarray] = []
    roles: list[PointRole] = []
    kinds: list[LegKind] = []

    def emit(point: np.ndarray, role: PointRole, kind: LegKind) -> None:
        if points:
            kinds.append(kind)
        points.append(np.asarray(point, dtype=float))
        roles.append(role)

    for t in range(count):
        direction = passes[t].direction
        start = starts[t] + min(start_ext[t], 0.0) * -direction
        end = ends[t] + min(end_ext[t], 0.0) * direction
        # A one-way cell's return (RETURN waypoints) is the way back to open room, not a
        # pass: it starts at a U-turn with no run-in. It is flown straight all the same.
        back = passes[t].is_return
        if start_ext[t] > GEOMETRY_TOLERANCE_M:
            emit(starts[t] - start_ext[t] * direction, PointRole.TURNAROUND, LegKind.TURNAROUND)
        # The stretch flown on over a step, before the pass and after it, is run-in and
        # run-out (outside the cell, in the turn room), flown straight like the pass.
        core_start, core_end = passes[t].start, passes[t].end
        if float(np.dot(core_start - start, direction)) > GEOMETRY_TOLERANCE_M:
            emit(start, PointRole.TURNAROUND, LegKind.TURNAROUND)
            start = core_start
        emit(start, PointRole.RETURN if back else PointRole.PASS_START, LegKind.TURNAROUND)
        beyond = float(np.dot(end - core_end, direction)) > GEOMETRY_TOLERANCE_M
        emit(core_end if beyond else end, PointRole.RETURN if back else PointRole.PASS_END,
             LegKind.TURNAROUND if back else LegKind.PASS)
        if beyond:
            emit(end, PointRole.TURNAROUND, LegKind.TURNAROUND)
        if end_ext[t] > GEOMETRY_TOLERANCE_M:
            emit(ends[t] + end_ext[t] * direction, PointRole.TURNAROUND, LegKind.TURNAROUND)
        if t < count - 1:
            for point in turns[t]:
                emit(point, PointRole.TURN, LegKind.TURNAROUND)
    first_dir, last_dir = passes[0].direction, passes[-1].direction
    return CellPath(
        points_m=np.array(points),
        roles=tuple(roles),
        leg_kinds=tuple(kinds),
        entry_heading_rad=math.atan2(first_dir[1], first_dir[0]),
        exit_heading_rad=math.atan2(last_dir[1], last_dir[0]),
        pass_count=count,
    )


LAP_OVERLAP_LEGS = 1
"""A shore lap flies on past its entry for this many legs, so the stretch where the
plane was still turning onto it is flown again."""


def shore_lap(hole: Polygon, swath_width_m: float, pattern: WingPattern,
              near_m: np.ndarray) -> CellPath | None:
    """A lap round ``hole`` half a swath off its shore, entered at the vertex nearest
    ``near_m`` and flown counter-clockwise, or None when it leaves the allowed space (a
    no-fly zone beside the hole, an outline without turn room). Its legs are
    connections, or turnaround legs where it leaves the area (a hole near the outline).

    The one-way cells' passes toward a shore stop where their U-turn fits, up to a turn
    radius before it; the plane leaves strips at the pass ends and wedges where the
    shore slants, which no pass reaches (``fleet demo``: 137 m² at the pond's corner).
    The lap's footprint reaches the shore all round. Its corners are the buffer's, one
    every 45° and merged to legs of at least a quarter of the turn radius.

    >>> from shapely.geometry import Point, box
    >>> pond = Point(0, 0).buffer(100.0, quad_segs=6)
    >>> pattern = WingPattern(radius_m=50.0, settle_m=80.0, allowed_m=box(-500, -500, 500, 500).difference(pond), area_m=box(-500, -500, 500, 500).difference(pond))
    >>> lap = shore_lap(pond, 60.0, pattern, np.array([400.0, 0.0]))
    >>> bool(np.hypot(*lap.points_m.T).min() > 120.0), lap.lap, lap.pass_count
    (True, True, 0)
    """
    # Half a swath off the real shore, which may lie inside the hole planned on.
    offset = max(0.5 * swath_width_m - pattern.shore_slack_m, 0.25 * swath_width_m)
    grown = Polygon(hole.exterior).buffer(offset, quad_segs=2)
    ring = grown.simplify(0.01)  # collinear buffer points
    if not isinstance(ring, Polygon) or ring.is_empty:
        return None
    points = np.asarray(ring.exterior.coords)[:-1]
    if not ring.exterior.is_ccw:
        points = points[::-1]
    kept = [points[0]]
    for point in points[1:]:
        if math.dist(point, kept[-1]) >= MIN_TURN_LEG_FRACTION * pattern.radius_m:
            kept.append(point)
    points = np.array(kept)
    if len(points) < 3:
        return None
    first = int(np.argmin(np.hypot(*(points - np.asarray(near_m)).T)))
    loop = np.roll(points, -first, axis=0)
    flown = np.vstack([loop, loop[: 1 + LAP_OVERLAP_LEGS]])
    if not pattern.fits(flown):
        return None
    # Where the shore is close to the outline the lap runs in the turn room outside it.
    kinds = tuple(LegKind.CONNECTION if pattern.area_covers(LineString(flown[i : i + 2]))
                  else LegKind.TURNAROUND for i in range(len(flown) - 1))
    heading_in = math.atan2(*(flown[1] - flown[0])[::-1])
    heading_out = math.atan2(*(flown[-1] - flown[-2])[::-1])
    return CellPath(
        points_m=flown,
        roles=(PointRole.BOUNDARY,) * len(flown),
        leg_kinds=kinds,
        entry_heading_rad=heading_in,
        exit_heading_rad=heading_out,
        pass_count=0,
        lap=True,
    )
