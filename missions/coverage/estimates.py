"""Estimates stage: length, turns, flight time, coverage and the safety figures of a route.

* **Flown path.** A multicopter (turn radius 0) flies the waypoint legs and stops at
  each corner; a fixed-wing flies each pass straight and each pass-to-pass connection
  and transit corner as a Dubins curve of its minimum turn radius (Fields2Cover's
  reference model), so ``flown_survey_length_m`` is comparable to Fields2Cover's path.
* **Flight time.** Flown length at ``speed_m_s``; a multicopter also pays ``v / a``
  for each corner sharper than 10° (brake to zero and speed up again at
  ``acceleration_m_s2``; the time lost against flying through at ``v``).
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

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from missions.coverage.cell_paths import LegKind
from missions.coverage.footprint import covered_fraction, covered_fraction_smooth
from missions.coverage.geometry import (
    GEOMETRY_TOLERANCE_M,
    holes_of,
    polyline_length_m,
)
from missions.coverage.route import Route, flown_length_m, pass_poses
from missions.coverage.turns import Pose, TurnModel

SHARP_CORNER_DEG = 10.0
"""A multicopter flies through gentler corners without braking to a stop."""

ARC_STEP_RAD = 0.3
"""Turn arcs are sampled every 0.3 rad of heading (chords within 1.2 % of the radius of
the arc), for coverage and outside lengths."""


@dataclass(frozen=True)
class SurveyEstimates:
    """What a planned survey costs and achieves (metres, seconds, fractions)."""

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


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _chain(turns: TurnModel, poses: list[Pose]) -> tuple[float, list[np.ndarray]]:
    """Length and samples of consecutive turn-model connections through ``poses``."""
    total, samples = 0.0, []
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        total += turns.length_m(a, b)
        samples.append(turns.sample(a, b, ARC_STEP_RAD * turns.min_turn_radius_m))
    return total, samples


def _transit_poses(
    points: np.ndarray, first_heading: float | None, last_heading: float | None
) -> list[Pose]:
    """Poses at transit corners: each corner faces the next one."""
    poses: list[Pose] = []
    for index, point in enumerate(points):
        if index == 0 and first_heading is not None:
            heading = first_heading
        elif index == len(points) - 1:
            heading = (
                last_heading if last_heading is not None else _heading(points[index - 1], point)
            )
        else:
            heading = _heading(point, points[index + 1])
        poses.append((float(point[0]), float(point[1]), heading))
    return poses


def _flown_path(
    route: Route, turns: TurnModel
) -> tuple[float, float, list[np.ndarray], list[np.ndarray]]:
    """(total length, survey length, all samples, camera-on pieces) under the turn model.

    The camera-on pieces, per cell, are each pass (two points) and each smooth turn
    between passes.
    """
    points = route.points_m
    total, survey = 0.0, 0.0
    all_samples: list[np.ndarray] = []
    cell_samples: list[list[np.ndarray]] = []
    previous_index, previous_heading = 0, None
    last_cell = len(route.cell_spans) - 1
    for k, ((first, last), path) in enumerate(zip(route.cell_spans, route.cell_paths, strict=True)):
        poses = pass_poses(path)
        transit = _transit_poses(
            points[previous_index : first + 1], previous_heading, poses[0][0][2]
        )
        length, samples = _chain(turns, transit)
        total += length
        if k > 0:
            survey += length
        all_samples.extend(samples)
        inside: list[np.ndarray] = []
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
        previous_index, previous_heading = last, poses[-1][1][2]
        if k == last_cell:
            back = _transit_poses(points[last:], previous_heading, None)
            length, samples = _chain(turns, back)
            total += length
            all_samples.extend(samples)
    return total, survey, all_samples, cell_samples


def _corner_count(points: np.ndarray) -> int:
    deltas = np.diff(points, axis=0)
    deltas = deltas[np.hypot(*deltas.T) > GEOMETRY_TOLERANCE_M]
    if len(deltas) < 2:
        return 0
    headings = np.arctan2(deltas[:, 1], deltas[:, 0])
    change = np.abs((np.diff(headings) + math.pi) % (2.0 * math.pi) - math.pi)
    return int(np.count_nonzero(change > math.radians(SHARP_CORNER_DEG)))


def estimate(
    route: Route,
    area: Polygon | MultiPolygon,
    *,
    swath_width_m: float,
    turns: TurnModel,
    speed_m_s: float,
    acceleration_m_s2: float = 2.5,
) -> SurveyEstimates:
    """All the figures of :class:`SurveyEstimates` for ``route`` over ``area``."""
    points = route.points_m
    kinds = np.array([str(kind) for kind in route.leg_kinds])
    legs = shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))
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
    radius = turns.min_turn_radius_m
    if radius == 0.0:
        flown_total, flown_survey = route.length_m, survey_path
        footprints = [points[first : last + 1] for first, last in route.cell_spans]
        pass_legs = [
            np.array([kind == LegKind.PASS for kind in route.leg_kinds[first:last]])
            for first, last in route.cell_spans
        ]
        flown_samples = [points]
        time_s = flown_total / speed_m_s + _corner_count(points) * speed_m_s / acceleration_m_s2
    else:
        flown_total, flown_survey, flown_samples, footprints = _flown_path(route, turns)
        time_s = flown_total / speed_m_s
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
        flight_time_s=time_s,
        covered_fraction=(
            covered_fraction(footprints, area, swath_width_m, pass_legs)
            if radius == 0.0
            else covered_fraction_smooth(footprints, area, swath_width_m)
        ),
        outside_m=float(outside_each[regular].sum()),
        in_holes_m=float(in_holes_each.sum()),
        link_outside_m=float(outside_each[kinds == LegKind.LINK].sum()),
        turnaround_outside_m=float(outside_each[kinds == LegKind.TURNAROUND].sum()),
        turn_outside_m=turn_outside,
        min_turn_radius_m=radius,
    )


def _pass_segments(path) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (path.points_m[index], path.points_m[index + 1])
        for index, kind in enumerate(path.leg_kinds)
        if kind == LegKind.PASS
    ]
