"""The lawnmower pipeline's facade: :func:`plan_survey`, sub-area in, mission out.

Stages (each replaceable, see the modules): spacing → decomposition → sweep angle and
swaths per cell → route (cell order, pass pattern, transits) → estimates → mission items.

Choice of the decomposition angle when the user gives none: every edge direction of
the part (the longest :data:`ANGLE_CANDIDATES` first) is tried; each candidate is
scored by its cells' boustrophedon lengths plus a transit allowance of half the mean
cell diagonal per extra cell, and the :data:`ROUTED_CANDIDATES` best are routed in full
and compared on their real flown length.

Example (the L-shape of issue 3: 12 passes, 1800 m of swath, 1972.8 m with 5 m turns):
    >>> from shapely.geometry import Polygon
    >>> l_shape = Polygon([(0, 0), (200, 0), (200, 60), (100, 60), (100, 120), (0, 120)])
    >>> survey = plan_survey(l_shape, SwathSpacing(10.0), start_m=(0.0, 0.0), altitude_m=40.0,
    ...                      speed_m_s=12.0, min_turn_radius_m=5.0)
    >>> e = survey.estimates
    >>> e.passes, round(e.swath_length_m), round(e.flown_survey_length_m, 1), e.outside_m
    (12, 1800, 1972.8, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.validation import explain_validity

from missions.coverage.build import (
    MissionEnd,
    build_items,
    count_items,
    end_time_s,
    mission_end_for,
)
from missions.coverage.cell_paths import LegKind
from missions.coverage.decomposition import (
    BoustrophedonDecomposition,
    Decomposition,
    is_sweepable,
)
from missions.coverage.errors import (
    PlanningInputError,
    SwathWiderThanAreaError,
    UncoverableAreaError,
)
from missions.coverage.estimates import estimate
from missions.coverage.geometry import (
    GEOMETRY_TOLERANCE_M,
    edge_directions_deg,
    holes_of,
    polygons_of,
    simplify_to_scale,
)
from missions.coverage.route import Route, WaysOut, as_domain, flown_length_m, plan_route
from missions.coverage.spacing import CameraSpacing, ResolvedSpacing, Spacing, SwathSpacing
from missions.coverage.swaths import (
    AlignedSweepAngle,
    CellSweep,
    FixedSweepAngle,
    ParallelSwaths,
    ShortestPathSweepAngle,
    SwathGenerator,
    SweepAngleChooser,
    boustrophedon_cost_m,
    reaching_the_outline,
)
from missions.coverage.turns import TurnModel, turn_model_for
from missions.coverage.wing_paths import RUN_IN_FACTOR, WingPattern
from missions.errors import InvalidPolygonError, MissionTooLongError
from missions.flight_model import FixedWingModel, FlightModel, MultirotorModel, model_for
from missions.mission import SurveyMission

if TYPE_CHECKING:
    from missions.geodesy import LocalFrame

ANGLE_CANDIDATES = 8
ROUTED_CANDIDATES = 3
"""A multirotor's distinct patterns routed: the :data:`CHOSEN_CANDIDATES` best by the
length score with each cell's chosen angle, then the best with every cell at its
decomposition angle (the score sees neither spurs nor transits: on bench_division's
convex-00 a quad's piece took 502 s as chosen and 439 s along another edge)."""
CHOSEN_CANDIDATES = 2
WING_ROUTED_CANDIDATES = 4
STEPPED_CANDIDATES = 2
"""A fixed wing's patterns cut at its piece's steps routed besides its
:data:`WING_ROUTED_CANDIDATES` (see :func:`plan_cells`)."""
STEP_CELL_MIN_SHARE = 0.01
"""A pattern cut at the steps is a candidate only when each of its cells is at least
this share of the part (a cut along an edge a hair off the sweep leaves a sliver)."""
UNCOVERED_WEIGHT = 10.0
"""A fixed wing's route that leaves 1 % of its area uncovered counts as 10 % slower:
the gap costs another vehicle a trip of its own."""

COVERED_FLOOR = 0.999
"""The share of its piece a fixed wing's route should cover (the fleet's floor)."""

BELOW_FLOOR_WEIGHT = 100.0
"""What each share of the piece left uncovered below :data:`COVERED_FLOOR` weighs on
top of :data:`UNCOVERED_WEIGHT`: bench_division's star-38 wing chose passes that left
0.33 % of its piece (a star's point) for 13 % less time, and the fleet covered 99.84 %."""


def _require_number(
    name: str, value: object, unit: str, *, positive: bool, allow_zero: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PlanningInputError(f"{name} must be a finite number of {unit}, got {value!r}")
    if positive and (value < 0.0 or (value == 0.0 and not allow_zero)):
        bound = "zero or more" if allow_zero else "positive"
        raise PlanningInputError(f"{name} must be {bound} ({unit}), got {value!r}")
    return float(value)


def _check_area(area_m: object) -> Polygon | MultiPolygon:
    if not isinstance(area_m, Polygon | MultiPolygon):
        raise InvalidPolygonError(
            f"the area must be a shapely Polygon or MultiPolygon in local metres, got "
            f"{type(area_m).__name__}"
        )
    if area_m.is_empty:
        raise InvalidPolygonError("the area is empty; give a polygon with a positive area")
    if not area_m.is_valid:
        raise InvalidPolygonError(
            f"the area is not a valid polygon ({explain_validity(area_m)}); "
            "fix self-intersections or holes outside the outline"
        )
    if area_m.area <= 0.0:
        raise InvalidPolygonError("the area has no surface; give a polygon with a positive area")
    # Coordinates on a 1 nm grid: vertices a nanometre apart (or denormal numbers) carry
    # no shape but make zero-length edges, divisions by zero in the ring walks.
    rounded = shapely.transform(area_m, lambda coords: np.round(coords, 9))
    cleaned = shapely.remove_repeated_points(rounded, tolerance=0.0)
    if cleaned.is_valid and not cleaned.is_empty and cleaned.geom_type == area_m.geom_type:
        return cleaned
    return area_m


def narrowest_width_m(polygon: Polygon) -> float:
    """The polygon's width in its narrowest direction (minimum caliper of its hull)."""
    convex = polygon.convex_hull
    # A polygon with an area (_check_area) has a polygon as its hull.
    assert isinstance(convex, Polygon), f"a {convex.geom_type} has no width"
    hull = np.asarray(convex.exterior.coords)[:-1]
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.hypot(*edges.T)
    best = math.inf
    for (ex, ey), length, origin in zip(edges, lengths, hull, strict=True):
        if length == 0.0:
            continue
        normal = np.array([-ey, ex]) / length
        best = min(best, float(np.ptp((hull - origin) @ normal)))
    return best


def _cells_for(part: Polygon, angle_deg: float,
               decomposition: Decomposition) -> list[Polygon] | None:
    """The part's cells for one decomposition angle (None: no candidate)."""
    try:
        cells = decomposition.decompose(part, angle_deg)
    except UncoverableAreaError:
        return None
    if not all(cell.is_valid and is_sweepable(cell, angle_deg) for cell in cells):
        # A decomposition that left a cell unsweepable (rounding on a degenerate shape)
        # is no candidate: passes through such a cell could cross a hole.
        return None
    return cells


def _sweeps_for(
    cells: list[Polygon] | None,
    angle_deg: float,
    swath_width_m: float,
    chooser: SweepAngleChooser,
    generator: SwathGenerator,
    turns: TurnModel,
    part_slack: BaseGeometry,
) -> tuple[list[CellSweep], float]:
    """The passes of one decomposition angle's cells (:func:`_cells_for`), each at its
    ``chooser``'s angle, and the heuristic score; ``part_slack``: the part with a hair
    of slack, prepared, which every pass must lie in."""
    if cells is None:
        return [], math.inf
    sweeps = []
    score = 0.0
    for cell in cells:
        cell_angle = chooser.choose(cell, swath_width_m, angle_deg, turns)
        sweep = generator.generate(cell, swath_width_m, cell_angle)
        if not _passes_inside(sweep, part_slack):
            return [], math.inf
        sweeps.append(sweep)
        score += boustrophedon_cost_m(sweep, turns)
    if len(cells) > 1:
        diagonals = [
            math.hypot(c.bounds[2] - c.bounds[0], c.bounds[3] - c.bounds[1]) for c in cells
        ]
        score += (len(cells) - 1) * 0.5 * float(np.mean(diagonals))
    return sweeps, score


def _ranked(cut: Sequence[list[Polygon] | None], angles_deg: Sequence[float],
            swath_width_m: float, chooser: SweepAngleChooser, generator: SwathGenerator,
            turns: TurnModel, part_slack: BaseGeometry) -> list[tuple[list[CellSweep], float]]:
    """:func:`_sweeps_for` of each angle's cells (``cut``, in ``angles_deg`` order), best
    score first (ties in that order)."""
    return sorted((_sweeps_for(cells, angle, swath_width_m, chooser, generator, turns,
                               part_slack) for cells, angle in zip(cut, angles_deg, strict=True)),
                  key=lambda pair: pair[1])


def _distinct(patterns: list[list[CellSweep]]) -> list[list[CellSweep]]:
    """``patterns`` without repeats (in order): decomposition angles whose cells and
    chosen angles come out the same give one pattern, routed once.

        >>> from shapely.geometry import box
        >>> one = ParallelSwaths().generate(box(0, 0, 100, 50), 10.0, 0.0)
        >>> other = ParallelSwaths().generate(box(0, 0, 100, 50), 10.0, 90.0)
        >>> len(_distinct([[one], [other], [one]]))
        2
    """
    seen: set[tuple[tuple[float, float, float], ...]] = set()
    out = []
    for sweeps in patterns:
        key = tuple((round(s.sweep_angle_deg % 180.0, 6), round(s.cell_sweep.area, 3),
                     round(s.cell_sweep.length, 3)) for s in sweeps)
        if key not in seen:
            seen.add(key)
            out.append(sweeps)
    return out


def _passes_inside(sweep: CellSweep, region: BaseGeometry) -> bool:
    """Whether every pass of ``sweep`` lies in ``region`` (the last guard of the floor)."""
    if sweep.pass_count == 0:
        return True
    starts = sweep.to_local(np.column_stack((sweep.x_left_m, sweep.ys_m)))
    ends = sweep.to_local(np.column_stack((sweep.x_right_m, sweep.ys_m)))
    segments = shapely.linestrings(np.stack([starts, ends], axis=1))
    return bool(np.all(shapely.covers(region, segments)))


def plan_cells(
    area_m: Polygon | MultiPolygon,
    swath_width_m: float,
    start_m: tuple[float, float],
    turns: TurnModel,
    *,
    sweep_angle_deg: float | None = None,
    decomposition: Decomposition | None = None,
    generator: SwathGenerator | None = None,
    spurs: bool = True,
    turnaround_m: float = 0.0,
    wing: WingPattern | None = None,
    min_spur_m: float = 0.0,
    flight_model: FlightModel | None = None,
    transit_area_m: Polygon | MultiPolygon | None = None,
    way_out_area_m: Polygon | MultiPolygon | None = None,
    keep_out_m: BaseGeometry | None = None,
) -> Route:
    """Decompose, sweep and route ``area_m``: the local-metre part of the pipeline.
    ``transit_area_m``: where transits may run, ``way_out_area_m``: where only the way
    from the start and home may, never through ``keep_out_m`` (:func:`.route.plan_route`).

    Candidate routes are compared on their flown length, or, given a multirotor's
    ``flight_model``, on its predicted time (corners and spurs cost what they cost). A
    fixed wing's (``wing`` and its ``flight_model``) keep every cell at the decomposition
    angle, and :data:`WING_ROUTED_CANDIDATES` angles are routed and compared on predicted
    time weighted by what they leave uncovered (:data:`UNCOVERED_WEIGHT`, more below
    :data:`COVERED_FLOOR`): where a turn
    cannot fit, a slanted pass loses a wedge at the edge that a time-only choice ignores.
    """
    decomposition = decomposition or BoustrophedonDecomposition()
    generator = generator or ParallelSwaths()
    wing_model = flight_model if wing is not None and isinstance(flight_model,
                                                                 FixedWingModel) else None
    chooser: SweepAngleChooser = (
        FixedSweepAngle(sweep_angle_deg)
        if sweep_angle_deg is not None
        else AlignedSweepAngle() if wing_model is not None
        else ShortestPathSweepAngle(flight_model=flight_model
                                    if isinstance(flight_model, MultirotorModel) else None)
    )
    routed = WING_ROUTED_CANDIDATES if wing_model is not None else ROUTED_CANDIDATES
    per_part: list[list[list[CellSweep]]] = []
    for part in polygons_of(area_m):
        if sweep_angle_deg is not None:
            candidates: Sequence[float] = [sweep_angle_deg]
        else:
            # Directions of edges shorter than two swaths (a pond's shore, even
            # simplified) are left out unless nothing else is: passes slanted to the
            # long edges need spurs at every end, which the scores below do not see.
            candidates = (edge_directions_deg(part, 2.0 * swath_width_m)
                          or edge_directions_deg(part))[:ANGLE_CANDIDATES]
        # Once per part and angle: the chosen and the aligned passes share the cells.
        part_slack = part.buffer(GEOMETRY_TOLERANCE_M)
        shapely.prepare(part_slack)
        cut = [_cells_for(part, angle, decomposition) for angle in candidates]
        scored = _ranked(cut, candidates, swath_width_m, chooser, generator, turns, part_slack)
        usable = _distinct([sweeps for sweeps, score in scored if math.isfinite(score)])
        if wing_model is None and sweep_angle_deg is None:
            # Each cell's chooser judges its passes alone (no spurs, no transits): on
            # bench_division's convex-00 a quad's piece 1 % larger flipped to passes
            # along another edge, 502 s against 439 s. After the chooser's best two, the
            # best decomposition angle with every cell kept at it is routed too, so the
            # route's time chooses.
            aligned = _ranked(cut, candidates, swath_width_m, AlignedSweepAngle(), generator,
                              turns, part_slack)
            usable = _distinct(usable[:CHOSEN_CANDIDATES]
                               + [sweeps for sweeps, score in aligned if math.isfinite(score)]
                               + usable[CHOSEN_CANDIDATES:])
        if (wing_model is not None and isinstance(decomposition, BoustrophedonDecomposition)
                and not decomposition.steps):
            # A wing also tries its best angles with its passes cut at the outline's steps
            # (blocks of equal passes; see BoustrophedonDecomposition), where they make
            # more cells: the route's cost, coverage weighed in, chooses.
            stepped = BoustrophedonDecomposition(steps=True)
            plain = {round(sweeps[0].sweep_angle_deg, 6): len(sweeps) for sweeps in usable
                     if sweeps}
            more = _ranked([_cells_for(part, angle, stepped) for angle in candidates],
                           candidates, swath_width_m, chooser, generator, turns, part_slack)
            usable = usable[:routed] + [
                sweeps for sweeps, score in more
                if math.isfinite(score) and sweeps
                and len(sweeps) > plain.get(round(sweeps[0].sweep_angle_deg, 6), len(sweeps))
                # Cuts along edges a hair off the sweep leave slivers of cells: no blocks.
                and min(sweep.cell_sweep.area for sweep in sweeps) >= STEP_CELL_MIN_SHARE * part.area
            ][:STEPPED_CANDIDATES]
        if not usable:
            raise UncoverableAreaError(
                "the area could not be split into cells sweepable with straight passes; "
                "simplify its outline (remove near-duplicate or collinear vertices)"
            )
        if wing is not None:
            # No spurs: a wing's passes run on over steps in the outline (where its
            # room allows) to cover the bands beside them.
            per_part.append([[reaching_the_outline(sweep, wing.allowed_m, wing.settle_m)
                              for sweep in sweeps]
                             for sweeps in usable[:routed + STEPPED_CANDIDATES]])
        else:
            per_part.append(usable[:routed])

    # Once for every candidate route: the same piece in the same transit area.
    domain = None if transit_area_m is None else as_domain(transit_area_m, area_m)
    way_out = None
    if way_out_area_m is not None:
        # A wing's first run-in and last run-out may lie in its turnaround room beyond
        # the survey: its way out and home run over both.
        around = (way_out_area_m if wing is None
                  else shapely.union(way_out_area_m, wing.allowed_m))
        way_out = WaysOut(as_domain(around if isinstance(around, Polygon | MultiPolygon)
                                    else way_out_area_m, area_m), start_m, keep_out=keep_out_m)

    def route_for(choice: list[list[CellSweep]]) -> Route:
        sweeps = [sweep for part in choice for sweep in part]
        return plan_route(sweeps, area_m, start_m, turns, spurs=spurs, turnaround_m=turnaround_m,
                          wing=wing, min_spur_m=min_spur_m, transit_area=domain,
                          ways_out=way_out, keep_out=keep_out_m)

    # Route the best-scored choice, then try each part's runner-up in turn.
    def cost_of(route: Route) -> float:
        if isinstance(flight_model, MultirotorModel):
            return flight_model.path_time_s(route.points_m)
        if wing_model is not None:
            figures = estimate(route, area_m, swath_width_m=swath_width_m, turns=turns,
                               speed_m_s=wing_model.speed_m_s, flight_model=wing_model)
            uncovered = 1.0 - figures.covered_fraction
            return figures.flight_time_s * (
                1.0 + UNCOVERED_WEIGHT * uncovered
                + BELOW_FLOOR_WEIGHT * max(uncovered - (1.0 - COVERED_FLOOR), 0.0))
        return _route_cost(route, turns)

    choice = [options[0] for options in per_part]
    best = route_for(choice)
    best_cost = cost_of(best)
    trials = [(index, alternative) for index in _largest_first(area_m)
              for alternative in per_part[index][1:]][:RUNNER_UP_TRIALS_MAX]
    for index, alternative in trials:
        trial = choice[:index] + [alternative] + choice[index + 1 :]
        route = route_for(trial)
        cost = cost_of(route)
        if cost < best_cost - 1e-6:
            choice, best, best_cost = trial, route, cost
    return best


RUNNER_UP_TRIALS_MAX = 12
"""Runner-up patterns routed at most, the largest parts' first: each trial routes the
whole area again, and a piece in 24 parts (a grid division's) routed 73 times, minutes
for one mission. Up to three parts of a wing, and twelve of a multirotor, try them all."""


def _largest_first(area_m: Polygon | MultiPolygon) -> list[int]:
    """The indices of the area's parts (:func:`polygons_of` order), largest first (ties in
    that order)."""
    parts = polygons_of(area_m)
    return sorted(range(len(parts)), key=lambda k: (-parts[k].area, k))


#: The most of an area (a fraction) that simplifying its outline to the vehicle's scale
#: may drop.
SIMPLIFY_MAX_LOSS = 0.0005


def outline_area_m2(area: Polygon | MultiPolygon) -> float:
    """The area inside the outer rings, holes included.

    >>> from shapely.geometry import box
    >>> outline_area_m2(box(0, 0, 10, 10).difference(box(4, 4, 6, 6)))
    100.0
    """
    return float(sum(Polygon(part.exterior).area for part in polygons_of(area)))


def simplify_tolerance_m(model: FlightModel, swath_width_m: float) -> float:
    """The vehicle's scale for :func:`.geometry.simplify_to_scale`: its autopilot's corner
    rounding (a multirotor, ``MultirotorModel.simplify_scale_m``: ``WPNAV_RADIUS``,
    ``NAV_ACC_RAD``, not the radius written per waypoint) or a quarter of its turn radius
    (a fixed wing), at most a tenth of the swath so the footprint still reaches the edge."""
    if model.turn_radius_m > 0.0:
        scale = 0.25 * model.turn_radius_m
    else:
        scale = float(getattr(model, "simplify_scale_m", 0.0))
    return min(scale, 0.1 * swath_width_m)


def pass_spacing_m(model: FlightModel, swath_width_m: float) -> float:
    """How far apart the passes go: the swath, less twice what the vehicle strays off its
    line (``MultirotorModel.line_error_m``; coverage is still counted with the full
    swath), never under half the swath.

    >>> from missions.flight_model import MultirotorModel
    >>> pass_spacing_m(MultirotorModel.px4(6.0), 30.0), pass_spacing_m(MultirotorModel.ardupilot(), 30.0)
    (28.5, 30.0)
    """
    error_m = float(getattr(model, "line_error_m", 0.0))
    return max(swath_width_m - 2.0 * error_m, 0.5 * swath_width_m)


def turn_space_m(area_m: Polygon | MultiPolygon, turnaround_m: float,
                 keep_out_m: BaseGeometry | None = None) -> BaseGeometry:
    """Where a fixed wing may run in and turn: the area, and ``turnaround_m`` around it,
    never inside a hole of the area or ``keep_out_m``."""
    space: BaseGeometry = area_m
    if turnaround_m > 0.0:
        grown = area_m.buffer(turnaround_m, join_style="mitre", mitre_limit=2.0)
        space = shapely.union(area_m, shapely.difference(grown, holes_of(area_m)))
    if keep_out_m is not None and not keep_out_m.is_empty:
        space = shapely.difference(space, keep_out_m)
    return space


def _hole_growth_m(area_m: Polygon | MultiPolygon, planning_m: Polygon | MultiPolygon) -> float:
    """How far the holes planned on reach past the area's own (simplification grows them).

    >>> from shapely.geometry import box
    >>> field = box(0, 0, 100, 100)
    >>> _hole_growth_m(field.difference(box(40, 40, 60, 60)), field.difference(box(39, 40, 60, 60)))
    1.0
    """
    before, after = holes_of(area_m), holes_of(planning_m)
    if before.is_empty or after.is_empty:
        return 0.0
    return float(shapely.hausdorff_distance(before.boundary, after.boundary))


def _route_cost(route: Route, turns: TurnModel) -> float:
    transit = 0.0
    points = route.points_m
    for index, kind in enumerate(route.leg_kinds):
        if kind in (LegKind.TRANSIT, LegKind.LINK):
            transit += float(np.hypot(*(points[index + 1] - points[index])))
    return transit + sum(flown_length_m(path, turns) for path in route.cell_paths)


def plan_survey(
    area_m: Polygon | MultiPolygon,
    spacing: SwathSpacing | CameraSpacing,
    start_m: tuple[float, float],
    frame: LocalFrame | None = None,
    *,
    altitude_m: float,
    speed_m_s: float,
    min_turn_radius_m: float = 0.0,
    sweep_angle_deg: float | None = None,
    turnaround_m: float = 0.0,
    end: MissionEnd = MissionEnd.RTL,
    max_items: int | None = None,
    acceleration_m_s2: float | None = None,
    spurs: bool | None = None,
    decomposition: Decomposition | None = None,
    swath_generator: SwathGenerator | None = None,
    flight_model: FlightModel | None = None,
    approach_m: float | None = None,
    land_start: bool = False,
    keep_out_m: BaseGeometry | None = None,
    simplify_m: float | None = None,
    transit_area_m: Polygon | MultiPolygon | None = None,
    way_out_area_m: Polygon | MultiPolygon | None = None,
) -> SurveyMission:
    """Plan one vehicle's lawnmower survey of ``area_m`` (local metres, east/north).

    ``start_m`` is where the vehicle takes off and returns to. ``min_turn_radius_m`` 0
    means a multicopter (stops at corners, flies boundary spurs); above 0 a fixed-wing
    (Dubins turns, no spurs). ``sweep_angle_deg`` (counter-clockwise from east) fixes the
    pass direction everywhere; None lets each cell choose. ``turnaround_m`` adds
    QGroundControl-style overshoot waypoints beyond each pass end (outside the area, by
    request; never into a hole). With ``frame`` None only the local path and estimates
    are made (``items`` empty). Bad input raises a :class:`missions.errors.MissionsError`.

    ``flight_model`` (:mod:`missions.flight_model`) times the mission; None takes the
    stock ArduPilot model at ``speed_m_s`` (``acceleration_m_s2`` if given) and
    ``min_turn_radius_m``. ``end`` says how the mission finishes (:class:`MissionEnd`);
    ``approach_m`` is a fixed wing's landing approach (``end`` LAND), ``land_start``
    puts a ``DO_LAND_START`` before it (needs ArduPlane's ``RTL_AUTOLAND`` ≠ 0).

    A :class:`missions.flight_model.FixedWingModel` given as ``flight_model`` plans the
    path a real autopilot flies (:mod:`.wing_paths`: run-ins, skipped-line lane changes
    as turn waypoints); ``turnaround_m`` is then how far outside the area the vehicle
    may run in and turn, never into a hole or ``keep_out_m`` (its no-fly zones). Without
    one a fixed wing gets Fields2Cover's reference model (Dubins turns between corner
    waypoints), the one the lawnmower benchmark compares.

    ``simplify_m`` drops outline and hole vertices closer together than the vehicle can
    fly as waypoints (:func:`.geometry.simplify_to_scale`; the area only shrinks, holes
    only grow); None takes the vehicle's scale (:func:`simplify_tolerance_m`), 0 keeps
    every vertex. Estimates and coverage are always judged on the original area.

    ``transit_area_m`` (the whole survey area around a vehicle's piece, less its no-fly
    zones) is where the way from the start, between cells and home may run: over the
    survey, around its bends and holes; None keeps transits inside ``area_m`` where they
    can stay. ``way_out_area_m`` is where only the way from the start to the first cell
    and home may run (a fixed wing's, whose transits between cells stay in its piece:
    :func:`.route.plan_route`). Both are simplified to the vehicle's scale like the area.
    """
    area_m = _check_area(area_m)
    if not isinstance(spacing, Spacing):
        raise PlanningInputError(
            f"spacing must be SwathSpacing or CameraSpacing, got {type(spacing).__name__}"
        )
    altitude_m = _require_number("altitude", altitude_m, "metres above home", positive=True)
    speed_m_s = _require_number("speed", speed_m_s, "m/s", positive=True)
    radius = _require_number(
        "minimum turn radius", min_turn_radius_m, "metres", positive=True, allow_zero=True
    )
    turnaround_m = _require_number(
        "turnaround distance", turnaround_m, "metres", positive=True, allow_zero=True
    )
    if acceleration_m_s2 is not None:
        acceleration_m_s2 = _require_number("acceleration", acceleration_m_s2, "m/s²",
                                            positive=True)
    if approach_m is not None:
        approach_m = _require_number("landing approach", approach_m, "metres", positive=True)
    try:
        end = MissionEnd(end)
    except ValueError:
        choices = ", ".join(repr(e.value) for e in MissionEnd)
        raise PlanningInputError(f"end must be one of {choices}, got {end!r}") from None
    explicit_wing = isinstance(flight_model, FixedWingModel)
    if flight_model is None:
        flight_model = model_for(speed_m_s=speed_m_s, min_turn_radius_m=radius,
                                 acceleration_m_s2=acceleration_m_s2)
    elif (flight_model.turn_radius_m > 0.0) != (radius > 0.0):
        raise PlanningInputError(
            f"the flight model's turn radius ({flight_model.turn_radius_m:g} m) and "
            f"min_turn_radius_m ({radius:g} m) disagree on the airframe; give the same radius"
        )
    if sweep_angle_deg is not None:
        sweep_angle_deg = _require_number("sweep angle", sweep_angle_deg, "degrees", positive=False)
    try:
        start = (float(start_m[0]), float(start_m[1]))
    except (TypeError, ValueError, IndexError) as error:
        raise PlanningInputError(
            f"start_m must be an (x_east_m, y_north_m) pair, got {start_m!r}"
        ) from error
    if len(start_m) != 2 or not all(math.isfinite(c) for c in start):
        raise PlanningInputError(f"start_m must be two finite numbers of metres, got {start_m!r}")
    if max_items is not None and (
        isinstance(max_items, bool) or not isinstance(max_items, int) or max_items < 4
    ):
        raise PlanningInputError(
            f"max_items must be a whole number of at least 4, got {max_items!r}"
        )
    resolved: ResolvedSpacing = spacing.resolve(altitude_m)
    width = resolved.swath_width_m
    widest = max(narrowest_width_m(part) for part in polygons_of(area_m))
    if width > widest:
        raise SwathWiderThanAreaError(
            f"the swath ({width:.2f} m) is wider than the area is across ({widest:.2f} m at its "
            "narrowest); use a narrower swath (lower altitude, more side overlap) or a larger area"
        )
    turns = turn_model_for(radius)
    use_spurs = (radius == 0.0) if spurs is None else spurs
    tolerance = (simplify_tolerance_m(flight_model, width) if simplify_m is None
                 else _require_number("simplify tolerance", simplify_m, "metres", positive=True,
                                      allow_zero=True))
    planning_area = simplify_to_scale(area_m, tolerance)
    if outline_area_m2(area_m) - outline_area_m2(planning_area) > \
            SIMPLIFY_MAX_LOSS * area_m.area:
        # Strips trimmed off the outline are not surveyed (the outer passes keep half a
        # swath from the simplified edge), so on a small field with slivers plan on the
        # area as it is. (A hole that grows is surveyed up to its shore by the passes'
        # footprints, so it does not count.)
        planning_area = area_m
    way_out_planning = (None if way_out_area_m is None
                        else _check_area(simplify_to_scale(_check_area(way_out_area_m),
                                                           tolerance)))
    wing = None
    if explicit_wing:
        assert isinstance(flight_model, FixedWingModel)
        # Run-ins and turns inside the area stay in the planning area, whose transits
        # the visibility graph joins; outside it, by request, up to turnaround_m.
        room = turn_space_m(planning_area, turnaround_m, keep_out_m)
        if way_out_area_m is not None and turnaround_m > 0.0:
            # Grown on its own, a piece's room reaches past the survey's outline grown
            # by the room (the outer limit, unsimplified: simplified it would shrink)
            # where a cut meets the outline at a slant, at the mitred corner:
            # bench_division's convex-24 wing turned onto its first pass 7.8 m beyond
            # it. Over a pond notching the piece it reaches as far as over the outline,
            # ``turnaround_m``: a wing ran out over holed-10's pond and on across it
            # (2.5 m beyond the limit in its middle) to the stretch of the same line on
            # the far shore. The geofence has no holes.
            limit = _check_area(way_out_area_m)
            outline = shapely.union_all([Polygon(part.exterior) for part in polygons_of(limit)])
            cores = shapely.buffer(holes_of(limit), -turnaround_m, join_style="mitre",
                                   mitre_limit=2.0)
            room = shapely.intersection(
                room, shapely.union(shapely.difference(outline, cores), planning_area))
        wing = WingPattern(radius,
                           flight_model.settle_distance_m * RUN_IN_FACTOR,
                           room,
                           area_m=planning_area,
                           shore_slack_m=_hole_growth_m(area_m, planning_area))
    try:
        route = plan_cells(
            planning_area,
            pass_spacing_m(flight_model, width),
            start,
            turns,
            sweep_angle_deg=sweep_angle_deg,
            decomposition=decomposition,
            generator=swath_generator,
            spurs=use_spurs,
            turnaround_m=turnaround_m,
            wing=wing,
            min_spur_m=2.0 * tolerance,
            flight_model=flight_model,
            transit_area_m=(None if transit_area_m is None
                            else _check_area(simplify_to_scale(_check_area(transit_area_m),
                                                               tolerance))),
            way_out_area_m=way_out_planning,
            keep_out_m=keep_out_m,
        )
    except shapely.errors.GEOSException as error:
        raise UncoverableAreaError(
            f"the area's geometry could not be processed ({error})"
        ) from error
    if not route.cell_spans:
        raise UncoverableAreaError(
            "no pass fits in the area; check its size against the swath width"
        )
    fixed_wing = radius > 0.0
    ending = mission_end_for(route, end, fixed_wing=fixed_wing, altitude_m=altitude_m,
                             approach_m=approach_m, land_start=land_start)
    needed = count_items(route, resolved.trigger_distance_m, ending)
    if max_items is not None and needed > max_items:
        raise MissionTooLongError(
            f"the mission needs {needed} items but the vehicle holds {max_items}; split the area, "
            "widen the swath, or give the vehicle's real capacity"
        )
    estimates = estimate(
        route,
        area_m,
        swath_width_m=width,
        turns=turns,
        speed_m_s=speed_m_s,
        flight_model=flight_model,
        altitude_m=altitude_m,
        end_time_s=end_time_s(ending, flight_model, altitude_m),
    )
    items: tuple = ()
    home = None
    if frame is not None:
        items = build_items(
            route,
            frame,
            altitude_m=altitude_m,
            speed_m_s=speed_m_s,
            trigger_distance_m=resolved.trigger_distance_m,
            ending=ending,
            fixed_wing=fixed_wing,
            acceptance_radii_m=(flight_model.acceptance_radii_m(route.points_m)
                                if isinstance(flight_model, MultirotorModel) else None),
        )
        home = frame.point_to_geodetic(start[0], start[1])
        if max_items is not None and len(items) > max_items:
            raise MissionTooLongError(
                f"the mission needs {len(items)} items but the vehicle holds {max_items}; split "
                "the area, widen the swath, or give the vehicle's real capacity"
            )
    passes = tuple(
        (
            (float(path.points_m[i, 0]), float(path.points_m[i, 1])),
            (float(path.points_m[i + 1, 0]), float(path.points_m[i + 1, 1])),
        )
        for path in route.cell_paths
        for i, kind in enumerate(path.leg_kinds)
        if kind == LegKind.PASS
    )
    return SurveyMission(
        items=items,
        home=home,
        waypoints_m=route.points_m,
        roles=route.roles,
        leg_kinds=route.leg_kinds,
        passes_m=passes,
        cells_m=tuple(sweep.cell for sweep in route.cell_sweeps),
        sweep_angles_deg=tuple(sweep.sweep_angle_deg % 360.0 for sweep in route.cell_sweeps),
        spacing=resolved,
        estimates=estimates,
        altitude_m=altitude_m,
        speed_m_s=speed_m_s,
        end_item_count=ending.item_count,
    )
