"""Estimates stage: length, turns, flight time, coverage and the safety figures of a route.

* **Flown path.** A multicopter (turn radius 0) flies the waypoint legs and stops at
  each corner; a fixed-wing flies each pass straight and each pass-to-pass connection
  and transit corner as a Dubins curve of its minimum turn radius (Fields2Cover's
  reference model), so ``flown_survey_length_m`` is comparable to Fields2Cover's path.
* **Flight time.** From :mod:`missions.flight_model`, the airframe's model: a
  multicopter flies the waypoint polyline with its S-curve speed profile and corner
  speeds, a fixed wing flies the flown path above at its airspeed (transit corners
  rounded at its turn radius, so a shoreline of small heading changes costs its length,
  not a Dubins loop per point); plus the climb to ``altitude_m`` and the end
  (``end_time_s``: descent and landing, or the landing approach of a fixed wing).
* **Covered fraction.** The swath footprint (the camera-on path inside each cell,
  buffered by half a swath with flat ends and round joins) ∩ area / area.
* **Safety.** Length of the waypoint legs outside the area (``outside_m``) and inside
  any hole (``in_holes_m``); legs the vehicle must fly outside (from a start outside
  the area, between disjoint parts) and requested turnaround legs are reported apart.
  A fixed-wing's turn arcs outside the area are ``turn_outside_m``.

Example:
    >>> from shapely.geometry import box
    >>> from missions.coverage.swaths import ParallelSwaths
    >>> from missions.coverage.route import plan_route
    >>> from missions.coverage.turns import DubinsTurns
    >>> field = box(0, 0, 200, 120)
    >>> turns = DubinsTurns(5.0)
    >>> route = plan_route([ParallelSwaths().generate(field, 10.0, 0.0)], field, (0, 0), turns)
    >>> e = estimate(route, field, swath_width_m=10.0, turns=turns, speed_m_s=10.0)
    >>> e.passes, e.turns, round(e.flown_survey_length_m, 1), e.covered_fraction, e.outside_m
    (12, 11, 2572.8, 1.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from missions.coverage.cell_paths import CellPath, LegKind, PointRole
from missions.coverage.footprint import covered_fraction, covered_fraction_smooth
from missions.coverage.geometry import (
    GEOMETRY_TOLERANCE_M,
    holes_of,
    polyline_length_m,
)
from missions.coverage.route import Route, flown_length_m, pass_poses
from missions.coverage.turns import Pose, TurnModel
from missions.flight_model import FixedWingModel, FlightModel, model_for

ARC_STEP_RAD = 0.3
"""Turn arcs are sampled every 0.3 rad of heading (chords within 1.2 % of the radius of
the arc), for coverage and outside lengths."""


@dataclass(frozen=True)
class SurveyEstimates:
    """What a planned survey costs and achieves (metres, seconds, fractions).

    ``flight_time_s`` is the whole mission under the flight model: the climb
    (``climb_time_s``), the horizontal flight, and the end (``end_time_s``: descent and
    landing, a fixed wing's approach beyond its last leg). ``shortest_leg_m`` is the
    shortest leg between distinct waypoints, ``spur_count`` the out-and-back spurs.
    """

    passes: int
    turns: int
    swath_length_m: float
    path_length_m: float
    survey_path_length_m: float
    flown_path_length_m: float
    flown_survey_length_m: float
    flight_time_s: float
    covered_fraction: float
    outside_m: float
    in_holes_m: float
    link_outside_m: float
    turnaround_outside_m: float
    turn_outside_m: float
    min_turn_radius_m: float
    climb_time_s: float = 0.0
    end_time_s: float = 0.0
    shortest_leg_m: float = 0.0
    spur_count: int = 0


def _flown_path(
    route: Route, turns: TurnModel, model: FixedWingModel
) -> tuple[float, float, list[np.ndarray], list[list[np.ndarray]]]:
    """(total length, survey length, all samples, camera-on pieces) of a fixed wing.

    Passes are flown straight and pass-to-pass connections as the Dubins curve between
    the two pass poses (the vehicle must be on the next line); transits between cells
    and from and back to the start are the waypoint polyline with each corner rounded
    at the turn radius (:meth:`FixedWingModel.flown_length_m`), the passes on either
    side lending their length as room for the first and last turn. The camera-on pieces,
    per cell, are each pass (two points) and each smooth turn between passes.
    """
    points = route.points_m
    total, survey = 0.0, 0.0
    all_samples: list[np.ndarray] = []
    cell_samples: list[list[np.ndarray]] = []
    previous_index = 0
    previous_pass: tuple[Pose, Pose] | None = None
    last_cell = len(route.cell_spans) - 1

    def transit_length(corners: np.ndarray, before: tuple[Pose, Pose] | None,
                       after: tuple[Pose, Pose] | None) -> float:
        chain = [np.asarray(corners, dtype=float)]
        borrowed = 0.0
        if before is not None:
            chain.insert(0, np.array([before[0][:2]], dtype=float))
            borrowed += math.dist(before[0][:2], before[1][:2])
        if after is not None:
            chain.append(np.array([after[1][:2]], dtype=float))
            borrowed += math.dist(after[0][:2], after[1][:2])
        return max(model.flown_length_m(np.vstack(chain)) - borrowed, 0.0)

    for k, ((first, last), path) in enumerate(zip(route.cell_spans, route.cell_paths, strict=True)):
        poses = _lap_poses(path) if path.lap else pass_poses(path)
        corners = points[previous_index : first + 1]
        length = transit_length(corners, previous_pass, poses[0])
        total += length
        if k > 0:
            survey += length
        all_samples.append(corners)
        inside: list[np.ndarray] = []
        if path.lap:
            # A shore lap: its polyline, corners rounded at the turn radius.
            lap_length = model.flown_length_m(path.points_m)
            total += lap_length
            survey += lap_length
            all_samples.append(path.points_m)
            cell_samples.append([path.points_m])
            previous_index, previous_pass = last, poses[-1]
            if k == last_cell:
                back = points[last:]
                total += transit_length(back, previous_pass, None)
                all_samples.append(back)
            continue
        for index, (start, end) in enumerate(poses):
            inside.append(np.array([start[:2], end[:2]]))
            if index + 1 < len(poses):
                inside.append(
                    turns.sample(end, poses[index + 1][0], ARC_STEP_RAD * turns.min_turn_radius_m)
                )
        cell_length = flown_length_m(path, turns)
        total += cell_length
        survey += cell_length
        all_samples.extend(inside)
        cell_samples.append(inside)
        previous_index, previous_pass = last, poses[-1]
        if k == last_cell:
            back = points[last:]
            total += transit_length(back, previous_pass, None)
            all_samples.append(back)
    return total, survey, all_samples, cell_samples


def _lap_poses(path: CellPath) -> list[tuple[Pose, Pose]]:
    """A shore lap's first and last legs as poses (the transits beside it borrow them)."""
    points = path.points_m
    poses = []
    for a, b in ((points[0], points[1]), (points[-2], points[-1])):
        heading = math.atan2(b[1] - a[1], b[0] - a[0])
        poses.append(((float(a[0]), float(a[1]), heading), (float(b[0]), float(b[1]), heading)))
    return poses


def _shortest_leg_m(route: Route) -> float:
    """The shortest leg between waypoints that stay apart (zero-length joins excluded)."""
    steps = np.hypot(*np.diff(route.points_m, axis=0).T)
    steps = steps[steps > GEOMETRY_TOLERANCE_M]
    return float(steps.min()) if len(steps) else 0.0


def estimate(
    route: Route,
    area: Polygon | MultiPolygon,
    *,
    swath_width_m: float,
    turns: TurnModel,
    speed_m_s: float,
    acceleration_m_s2: float | None = None,
    flight_model: FlightModel | None = None,
    altitude_m: float = 0.0,
    end_time_s: float | None = None,
) -> SurveyEstimates:
    """All the figures of :class:`SurveyEstimates` for ``route`` over ``area``.

    ``flight_model`` None takes the stock model of the airframe (ArduPilot's values at
    ``speed_m_s``, ``acceleration_m_s2`` if given, the turn model's radius).
    ``end_time_s`` None charges the multicopter's descent from ``altitude_m`` and
    nothing for a fixed wing (it is done once back over home).
    """
    radius = turns.min_turn_radius_m
    model = flight_model or model_for(speed_m_s=speed_m_s, min_turn_radius_m=radius,
                                      acceleration_m_s2=acceleration_m_s2)
    if (model.turn_radius_m > 0.0) != (radius > 0.0):
        raise ValueError("the flight model and the turn model disagree on the airframe")
    points = route.points_m
    kinds = np.array([str(kind) for kind in route.leg_kinds])
    # (n, 2, 2) coordinates give an array of n lines (the stubs allow one line too).
    legs = cast(np.ndarray, shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1)))
    area_slack = area.buffer(GEOMETRY_TOLERANCE_M)
    holes = holes_of(area)
    outside_each = shapely.length(shapely.difference(legs, area_slack))
    if holes.is_empty:
        in_holes_each = np.zeros(len(legs))
    else:
        in_holes_each = shapely.length(
            shapely.intersection(legs, holes.buffer(-GEOMETRY_TOLERANCE_M))
        )
    regular = (kinds != LegKind.LINK) & (kinds != LegKind.TURNAROUND)

    pass_lengths = [
        math.hypot(end[0] - start[0], end[1] - start[1])
        for path in route.cell_paths
        for start, end in _pass_segments(path)
    ]
    passes = len(pass_lengths)
    first_span, last_span = route.cell_spans[0], route.cell_spans[-1]
    survey_path = polyline_length_m(points[first_span[0] : last_span[1] + 1])
    if radius == 0.0:
        flown_total, flown_survey = route.length_m, survey_path
        footprints = [points[first : last + 1] for first, last in route.cell_spans]
        pass_legs = [
            np.array([kind == LegKind.PASS for kind in route.leg_kinds[first:last]])
            for first, last in route.cell_spans
        ]
        flown_samples = [points]
        horizontal_s = model.path_time_s(points)
    else:
        assert isinstance(model, FixedWingModel)
        flown_total, flown_survey, flown_samples, cell_pieces = _flown_path(route, turns, model)
        horizontal_s = flown_total / model.speed_m_s
    climb_s = model.climb_time_s(altitude_m)
    if end_time_s is None:
        end_time_s = model.descent_time_s(altitude_m) if radius == 0.0 else 0.0
    flown_line = LineString(np.vstack(flown_samples))
    turn_outside = 0.0 if radius == 0.0 else float(flown_line.difference(area_slack).length)
    return SurveyEstimates(
        passes=passes,
        turns=max(0, passes - 1),
        swath_length_m=float(sum(pass_lengths)),
        path_length_m=route.length_m,
        survey_path_length_m=survey_path,
        flown_path_length_m=flown_total,
        flown_survey_length_m=flown_survey,
        flight_time_s=horizontal_s + climb_s + end_time_s,
        covered_fraction=(
            covered_fraction(footprints, area, swath_width_m, pass_legs)
            if radius == 0.0
            else covered_fraction_smooth(cell_pieces, area, swath_width_m)
        ),
        outside_m=float(outside_each[regular].sum()),
        in_holes_m=float(in_holes_each.sum()),
        link_outside_m=float(outside_each[kinds == LegKind.LINK].sum()),
        turnaround_outside_m=float(outside_each[kinds == LegKind.TURNAROUND].sum()),
        turn_outside_m=turn_outside,
        min_turn_radius_m=radius,
        climb_time_s=climb_s,
        end_time_s=end_time_s,
        shortest_leg_m=_shortest_leg_m(route),
        spur_count=sum(role == PointRole.SPUR_TIP for role in route.roles),
    )


def _pass_segments(path: CellPath) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (path.points_m[index], path.points_m[index + 1])
        for index, kind in enumerate(path.leg_kinds)
        if kind == LegKind.PASS
    ]
