"""From a fleet file to one mission per vehicle: survey area, negotiation, lawnmowers.

The composition of the three domain packages, without touching a vehicle:

1. :func:`fleet.negotiation_inputs.load_survey` reads the survey area and every
   vehicle's private no-fly zones and chooses one local metric frame for all of them;
2. :func:`negotiate_ground` runs the negotiation with every agent in this process
   (on-board negotiation lives in :mod:`fleet.onboard` and yields the same agreement);
3. :func:`plan_missions` turns each agreed sub-area into a lawnmower mission in
   geodetic coordinates;
4. :func:`write_plan_files` writes each vehicle's ``.plan`` and ``.waypoints`` and the
   partition as GeoJSON, each file atomically.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from fleet.config import FleetConfig, VehicleConfig
from fleet.flight_models import flight_model_for
from fleet.fork_pool import ForkPool
from fleet.negotiation_inputs import Survey, altitude_for, spacing_for, swath_for
from missions.coverage import (
    COVERED_FLOOR,
    DEFAULT_GLIDE_RATIO,
    CameraSpacing,
    GeodesicDistances,
    MissionEnd,
    SwathSpacing,
    SwathWiderThanAreaError,
    lane_changes_m,
    narrowest_width_m,
    pass_spacing_m,
    plan_survey,
    polygons_of,
    run_ins_m,
    turn_space_m,
)
from missions.files import (
    VehicleShapes,
    write_geojson,
    write_qgc_plan,
    write_waypoints,
)
from missions.flight_model import (
    FixedWingModel,
    MultirotorModel,
    lawnmower_time_s,
)
from missions.geodesy import GeoPoint, GeoPolygon
from missions.mission import SurveyMission
from missions.outer_limit import outer_limit_m
from negotiation.area_negotiation import AreaAgreement
from negotiation.capabilities import capability_shares
from negotiation.division import (
    CutSettings,
    Division,
    DivisionAgentSpec,
    Piece,
    PieceEstimate,
    PieceSeconds,
    SideLines,
    SideProfile,
    SideSeconds,
    as_region,
    divide_area,
    hand_over_slivers,
    in_parts_beyond,
    line_stretches,
    oracle_cut,
    oracle_divide,
    trade_with_neighbours,
)
from negotiation.events import NegotiationEvent, Outcome
from negotiation.settings import NegotiationSettings
from negotiation.tasks.area import AreaSurveyTask

# QGroundControl's firmwareType / vehicleType codes (MAV_AUTOPILOT / MAV_TYPE).
_FIRMWARE_TYPE = {"ardupilot": 3, "px4": 12}
_MAV_TYPE_QUADROTOR = 2
_MAV_TYPE_FIXED_WING = 1


class PlanningError(ValueError):
    """The fleet cannot be planned (negotiation failed, a sub-area cannot be flown...)."""


@dataclass
class VehiclePlan:
    """One vehicle's part: its sub-area and its mission (``path_geo``: the mission's
    waypoints as geodetic points, converted once for the files and the recording)."""

    name: str
    start: GeoPoint
    sub_area_m: Polygon | MultiPolygon
    sub_area_geo: list[GeoPolygon]
    mission: SurveyMission
    share: float
    predicted_share: float
    capability_share: float
    path_geo: tuple[GeoPoint, ...]
    #: The survey's outer limit as this vehicle's geofence (an inclusion polygon, its own
    #: no-fly zones as exclusions), for a vehicle given turnaround room; else None.
    fence_geo: GeoPolygon | None = None


@dataclass
class FleetPlan:
    survey: Survey
    agreement: AreaAgreement
    vehicles: dict[str, VehiclePlan] = field(default_factory=dict)

    def makespan_s(self) -> float:
        """The planned time until the last vehicle is done (missions' own estimates)."""
        return max((p.mission.estimates.flight_time_s for p in self.vehicles.values()),
                   default=0.0)


ZONE_MARGIN_SWATHS = 0.5
"""How far (in swaths, plus the turn radius) a vehicle's piece keeps off its own zones."""

@dataclass(frozen=True)
class PieceLawnmower:
    """The lawnmower the planner would lay over a piece, in the piece's own frame
    (x along its long axis, the fewest passes: the planner's sweep choice on a compact
    piece): ``ceil(width / swath)`` passes ``spacing_m`` apart at ``ys_m``; for each,
    where its centre line enters and leaves the piece (``enter_m``, ``leave_m``) and how
    far the lower and upper halves of its strip reach at either end (``low_reach_m`` and
    ``high_reach_m``, columns below / above): what a multirotor's spurs and boundary
    links fly."""

    angle_rad: float
    ys_m: np.ndarray
    spacing_m: float
    enter_m: np.ndarray
    leave_m: np.ndarray
    low_reach_m: np.ndarray
    high_reach_m: np.ndarray
    inside_m: np.ndarray
    """The length of every stretch of a centre line inside the piece (a line crossing a
    hole or a bay has several)."""


class LegTimes:
    """A multirotor's leg times (its flight model's S-curve between the corner speeds at
    both ends) tabulated once per vehicle, to the metre, for legs that start and end at
    rest or at its 90° corner speed (the only speeds a lawnmower's legs and transits
    start and end at): a negotiation times thousands of pieces' legs. A leg longer than
    :attr:`long_m` cruises in its middle, so its time is the longest tabulated leg's plus
    the rest at cruise speed."""

    def __init__(self, model: MultirotorModel) -> None:
        self.model = model
        # From rest up to cruise and down again: twice the S-curve's ramp distance
        # (mean speed v/2 over v/a + a/j seconds each way).
        speed, accel = model.speed_m_s, model.acceleration_m_s2
        self.long_m = math.ceil(speed * (speed / accel + accel / model.jerk_m_s3) + 1.0)
        lengths = np.arange(self.long_m + 1, dtype=float)
        self._c90 = float(model.corner_speed_m_s(math.pi / 2.0))
        speeds = np.array([0.0, self._c90])
        grid_l, grid_in, grid_out = np.meshgrid(lengths, speeds, speeds, indexing="ij")
        self._table = model.leg_times_s(grid_l.ravel(), grid_in.ravel(),
                                        grid_out.ravel()).reshape(grid_l.shape)

    def legs_s(self, lengths_m: np.ndarray, entry_m_s: np.ndarray | float,
               exit_m_s: np.ndarray | float) -> np.ndarray:
        """Each leg's time from the table, between rest (speed 0) or the 90° corner
        speed (any other speed counts as that) at either end."""
        lengths = np.asarray(lengths_m, dtype=float)
        entry = (np.asarray(entry_m_s) > 0).astype(int)
        leave = (np.asarray(exit_m_s) > 0).astype(int)
        rows = np.minimum(np.rint(lengths).astype(int), self.long_m)
        extra = np.maximum(lengths - self.long_m, 0.0) / self.model.speed_m_s
        return self._table[rows, entry, leave] + extra

    def lawnmower_s(self, mower: PieceLawnmower) -> float:
        """The boustrophedon over ``mower`` (alternating directions, spurs included), timed
        leg by leg without building it: passes and lane changes between 90° corners,
        each spur out to a stop at its tip and back."""
        count = len(mower.enter_m)
        batch = Lawnmowers(np.zeros(count, dtype=int), np.arange(count),
                           np.array([mower.spacing_m]), mower.enter_m, mower.leave_m,
                           mower.low_reach_m, mower.high_reach_m)
        return float(self.lawnmowers_s(batch)[0])

    def lawnmowers_s(self, batch: Lawnmowers) -> np.ndarray:
        """:meth:`lawnmower_s` of every mower of ``batch`` at once (seconds, per mower)."""
        c90 = self._c90
        owner, index = batch.owner, batch.index
        enter, leave = batch.enter_m, batch.leave_m
        same = owner[1:] == owner[:-1]
        # Lane changes join the high ends after an even pass, the low ends after an odd.
        gap = np.where(index[:-1] % 2 == 0, np.abs(leave[1:] - leave[:-1]),
                       np.abs(enter[1:] - enter[:-1]))[same]
        lane_owner = owner[:-1][same]
        # Spurs: at an end the half-strip away from the pass it links to (both halves
        # where it links to none) reaching beyond the pass.
        even = index % 2 == 0
        beyond_low = enter[:, None] - batch.low_reach_m  # (below, above) at the low end
        beyond_high = batch.high_reach_m - leave[:, None]
        first = np.flatnonzero(index == 0)
        last = np.flatnonzero(np.concatenate([~same, [True]]))
        # Low end: linked below on an even pass (away: above), above on an odd (below).
        reach = np.concatenate([
            np.where(even, beyond_low[:, 1], beyond_low[:, 0]),
            np.where(even, beyond_high[:, 0], beyond_high[:, 1]),
            beyond_low[first, 0],  # the first pass's entry
            np.where(even[last], beyond_high[last, 1], beyond_low[last, 1])])  # last's exit
        reach_owner = np.concatenate([owner, owner, owner[first], owner[last]])
        spurs = reach > SPUR_MIN_M
        spur_owner = reach_owner[spurs]
        spur = np.hypot(reach[spurs], 0.5 * batch.spacing_m[spur_owner])
        # Passes and lane changes between 90° corners; each spur out to a stop and back.
        lengths = np.concatenate([np.maximum(leave - enter, 0.0),
                                  np.hypot(batch.spacing_m[lane_owner], gap), spur, spur])
        owners = np.concatenate([owner, lane_owner, spur_owner, spur_owner])
        corners = len(owner) + len(gap)
        entry = np.concatenate([np.full(corners + len(spur), c90), np.zeros(len(spur))])
        leave_at = np.concatenate([np.full(corners, c90), np.zeros(len(spur)),
                                   np.full(len(spur), c90)])
        return np.bincount(owners, weights=self.legs_s(lengths, entry, leave_at),
                           minlength=len(batch.spacing_m))


@dataclass(frozen=True)
class Lawnmowers:
    """Many :class:`PieceLawnmower` at once, their passes concatenated: pass ``i`` is
    number ``index[i]`` of mower ``owner[i]`` (a mower's passes in a row, in order);
    ``spacing_m`` per mower; the other fields per pass as in :class:`PieceLawnmower`."""

    owner: np.ndarray
    index: np.ndarray
    spacing_m: np.ndarray
    enter_m: np.ndarray
    leave_m: np.ndarray
    low_reach_m: np.ndarray
    high_reach_m: np.ndarray


@functools.lru_cache(maxsize=256)
def _leg_times(model: MultirotorModel) -> LegTimes:
    """One table per flight model (every calibration round values with the same)."""
    return LegTimes(model)


SPUR_MIN_M = 2.0
"""A strip reaching less than this beyond its pass's end needs no spur."""


def _spans_m(edges_m: tuple[np.ndarray, np.ndarray],
             levels_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where each horizontal line ``y = level`` meets the rings whose edges run from
    ``edges_m[0]`` to ``edges_m[1]`` (rows of points): ``(n, 4)`` rows
    ``(x_min, nan, x_max, nan)`` (nan everywhere when it misses), and the lengths of
    the stretches inside along the lines (:func:`negotiation.division.pieces.line_stretches`:
    every ring edge crossed at once; lines against a polygon in shapely cost a
    millisecond a piece)."""
    entries, exits = line_stretches(edges_m[0], edges_m[1], levels_m)
    finite = np.isfinite(entries)
    low = np.where(finite, entries, np.inf).min(axis=1)
    high = np.where(finite, exits, -np.inf).max(axis=1)
    missed = ~np.isfinite(low)
    low[missed], high[missed] = np.nan, np.nan
    nan = np.full_like(low, np.nan)
    return np.column_stack([low, nan, high, nan]), exits - entries


@functools.lru_cache(maxsize=4096)
def _piece_frame(piece: Piece) -> tuple[tuple[np.ndarray, np.ndarray],
                                         tuple[float, float, float, float]]:
    """The piece turned to its long axis: its ring edges (from, to) and its bounds;
    once per piece, however many members value it."""
    rotated = affinity.rotate(piece.geometry, -piece.long_axis_rad, origin=(0.0, 0.0),
                              use_radians=True)
    rings = [np.asarray(r.coords) for part in polygons_of(rotated)
             for r in (part.exterior, *part.interiors)]
    edges = (np.vstack([r[:-1] for r in rings]), np.vstack([r[1:] for r in rings]))
    minx, miny, maxx, maxy = rotated.bounds
    return edges, (float(minx), float(miny), float(maxx), float(maxy))


def piece_lawnmower(piece: Piece, swath_m: float) -> PieceLawnmower:
    """The passes the planner would lay over ``piece`` (see :class:`PieceLawnmower`)."""
    angle = piece.long_axis_rad
    piece_edges, (minx, miny, maxx, maxy) = _piece_frame(piece)
    width = maxy - miny
    passes = max(1, math.ceil(width / swath_m - 1e-9))
    spacing = max(width / passes, 1e-6)
    ys = miny + spacing * (np.arange(passes) + 0.5)
    # Each half-strip's reach taken at its centre line and its outer edge (exact on a
    # convex piece): lines intersect much faster than strips.
    offsets = np.array([0.0, -0.499, 0.499]) * spacing
    levels = (ys[None, :] + offsets[:, None]).ravel()
    spans, stretches = _spans_m(piece_edges, levels)
    spans = spans.reshape(3, passes, 4)
    inside = stretches[:passes][np.isfinite(stretches[:passes])]
    centre = spans[0]
    keep = np.isfinite(centre[:, 0])
    if not keep.any():  # a sliver between two centre lines: one pass along its middle
        spans = np.tile([[[minx, 0.0, maxx, 0.0]]], (3, 1, 1))
        centre = spans[0]
        ys, keep = np.array([0.5 * (miny + maxy)]), np.array([True])
        inside = np.array([maxx - minx])
    # A half-strip edge the piece does not reach reaches no further than the pass.
    edges = np.where(np.isfinite(spans), spans, centre[None])
    below = np.column_stack([np.minimum(centre[:, 0], edges[1, :, 0]),
                             np.maximum(centre[:, 2], edges[1, :, 2])])
    above = np.column_stack([np.minimum(centre[:, 0], edges[2, :, 0]),
                             np.maximum(centre[:, 2], edges[2, :, 2])])
    return PieceLawnmower(
        angle, ys[keep], spacing, centre[keep, 0], centre[keep, 2],
        np.column_stack([below[keep, 0], above[keep, 0]]),
        np.column_stack([below[keep, 1], above[keep, 1]]), inside)


DETAILED_PASSES = 16
"""A piece wider than this many swaths (what large coalitions value) is timed as even
passes of its mean length (:func:`even_lawnmower`): its ends' spurs and shape are a few
per cent of its time, and the detailed lines cost a millisecond a member."""


def is_wide(width_m: float | np.ndarray, swath_m: float) -> bool | np.ndarray:
    """Whether a piece (or side) this wide gets :func:`even_lawnmower`'s passes: wider
    than :data:`DETAILED_PASSES` swaths. Decided on the swath, not on the pass spacing,
    so that the one-piece estimate and the side profile switch at the same width.

    >>> is_wide(400.0, 25.0), is_wide(401.0, 25.0)
    (False, True)
    """
    return width_m > DETAILED_PASSES * swath_m


def even_lawnmower(piece: Piece, swath_m: float) -> PieceLawnmower:
    """``ceil(width / swath)`` passes of the piece's mean length (area over spacing,
    shared out), no spurs: the quick lawnmower of a large piece."""
    length_m, width_m = piece.extent_m
    passes = max(1, math.ceil(width_m / swath_m - 1e-9))
    spacing = max(width_m / passes, 1e-6)
    mean = min(piece.area_m2 / spacing / passes, length_m)
    ends = np.zeros(passes)
    return PieceLawnmower(piece.long_axis_rad, spacing * (np.arange(passes) + 0.5), spacing,
                          ends, ends + mean, np.zeros((passes, 2)),
                          np.tile([[mean, mean]], (passes, 1)), np.full(passes, mean))


@dataclass(frozen=True)
class SideMowers:
    """The lawnmowers the planner would lay over one side of a cut at many offsets (see
    :func:`side_lawnmowers`): ``mowers`` (mower ``k`` for offset ``k``), and for a fixed
    wing every stretch of a pass line inside the side (``stretch_owner``,
    ``stretch_m``)."""

    mowers: Lawnmowers
    stretch_owner: np.ndarray
    stretch_m: np.ndarray
    end_points_m: np.ndarray
    """Per offset, the first and the last pass's ends (``(offsets, 4, 2)``: first
    pass's entry and exit end, last pass's alike; local metres; NaN for a side timed
    as even passes), and :attr:`pass_counts` its passes: where the way out and home
    join it (:func:`tour_m`)."""
    pass_counts: np.ndarray


def side_lawnmowers(lines: SideLines, offsets_m: np.ndarray, spacing_m: float,
                    swath_m: float) -> SideMowers:
    """:func:`piece_lawnmower` for the side of a cut at each of ``offsets_m``, from the
    side's lines instead of its polygon: the passes run along the cut (lines
    ``x = const``) or across it (lines ``y = const``, clipped at the cut), whichever
    needs fewer (the long axis), at most ``spacing_m`` apart; a side :func:`is_wide` for
    its ``swath_m`` gets :func:`even_lawnmower`'s passes of its mean length."""
    across, along = lines.across, lines.along
    offsets = np.asarray(offsets_m, dtype=float)
    count = len(offsets)
    width_v = np.maximum(offsets - lines.x_min_m, 1e-6)
    passes_v = np.maximum(1, np.ceil(width_v / spacing_m - 1e-9)).astype(int)
    # Across the cut: the lines y = const reaching the side span its width.
    reached = along.first_m[:, None] < offsets[None, :]
    levels = along.levels_m[:, None]
    y_low = np.where(reached, levels, np.inf).min(axis=0) - 0.5 * along.step_m
    y_high = np.where(reached, levels, -np.inf).max(axis=0) + 0.5 * along.step_m
    width_h = np.where(np.isfinite(y_low), y_high - y_low, width_v)
    passes_h = np.maximum(1, np.ceil(width_h / spacing_m - 1e-9)).astype(int)
    use_v = passes_v <= passes_h
    passes = np.where(use_v, passes_v, passes_h)
    width = np.where(use_v, width_v, width_h)
    spacing = np.maximum(width / passes, 1e-6)
    low_edge = np.where(use_v, lines.x_min_m, y_low)
    even = is_wide(width, swath_m)
    detailed = np.where(even, 0, passes)
    owner = np.repeat(np.arange(count), detailed)
    index = np.arange(len(owner)) - np.repeat(np.cumsum(detailed) - detailed, detailed)
    centre = low_edge[owner] + spacing[owner] * (index + 0.5)
    v = use_v[owner]
    cut = offsets[owner]
    across_entries, across_exits, along_entries, along_exits = lines.stretches_m

    def line_at(at_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each pass line's stretches inside the side (entries, exits; NaN: none)."""
        rows_v, rows_h = across.rows(at_m), along.rows(at_m)
        e_h, x_h = along_entries[rows_h], along_exits[rows_h]
        # Across the cut a line runs up to the cut.
        keep = e_h < cut[:, None]
        e_h, x_h = np.where(keep, e_h, np.nan), np.where(keep, np.minimum(x_h, cut[:, None]),
                                                          np.nan)
        entries = np.where(v[:, None], across_entries[rows_v], e_h)
        exits = np.where(v[:, None], across_exits[rows_v], x_h)
        finite = np.isfinite(entries)
        first = np.where(finite, entries, np.inf).min(axis=1)
        last = np.where(finite, exits, -np.inf).max(axis=1)
        missed = ~np.isfinite(first)
        first[missed], last[missed] = np.nan, np.nan
        return entries, exits, first, last

    entries, exits, enter, leave = line_at(centre)
    _, _, below_enter, below_leave = line_at(centre - 0.499 * spacing[owner])
    _, _, above_enter, above_leave = line_at(centre + 0.499 * spacing[owner])
    hit = np.isfinite(enter)
    # A half-strip edge the side does not reach reaches no further than the pass.
    below_enter = np.where(np.isfinite(below_enter), below_enter, enter)
    below_leave = np.where(np.isfinite(below_leave), below_leave, leave)
    above_enter = np.where(np.isfinite(above_enter), above_enter, enter)
    above_leave = np.where(np.isfinite(above_leave), above_leave, leave)
    low_reach = np.column_stack([np.minimum(enter, below_enter), np.minimum(enter, above_enter)])
    high_reach = np.column_stack([np.maximum(leave, below_leave), np.maximum(leave, above_leave)])
    stretch = exits - entries
    # Wide sides: passes of the mean length, no spurs (:func:`even_lawnmower`).
    wide = np.flatnonzero(even)
    wide_passes = passes[wide]
    mean = lines.areas_m2(offsets[wide]) / spacing[wide] / wide_passes
    wide_owner = np.repeat(wide, wide_passes)
    wide_index = (np.arange(len(wide_owner))
                  - np.repeat(np.cumsum(wide_passes) - wide_passes, wide_passes))
    wide_mean = np.repeat(mean, wide_passes)
    zeros = np.zeros(len(wide_owner))
    keep = hit
    # Passes renumbered after the lines that miss the side (a sliver, a bay) are dropped.
    kept_owner = owner[keep]
    kept_index = (np.arange(len(kept_owner))
                  - np.repeat(np.cumsum(np.bincount(kept_owner, minlength=count))
                              - np.bincount(kept_owner, minlength=count),
                              np.bincount(kept_owner, minlength=count)))
    missing = np.setdiff1d(np.arange(count)[~even], kept_owner)
    # A side no centre line meets: one pass across its width's middle, its mean length.
    sliver_mean = lines.areas_m2(offsets[missing]) / np.maximum(width[missing], 1e-6)
    mowers = Lawnmowers(
        np.concatenate([kept_owner, wide_owner, missing]).astype(int),
        np.concatenate([kept_index, wide_index, np.zeros(len(missing))]).astype(int),
        spacing,
        np.concatenate([enter[keep], zeros, np.zeros(len(missing))]),
        np.concatenate([leave[keep], wide_mean, sliver_mean]),
        np.concatenate([low_reach[keep], np.zeros((len(wide_owner), 2)),
                        np.zeros((len(missing), 2))]),
        np.concatenate([high_reach[keep], np.column_stack([wide_mean, wide_mean]),
                        np.column_stack([sliver_mean, sliver_mean])]))
    finite = np.isfinite(stretch) & keep[:, None]
    stretch_owner = np.concatenate([np.broadcast_to(owner[:, None], stretch.shape)[finite],
                                    wide_owner, missing])
    stretch_m = np.concatenate([stretch[finite], wide_mean, sliver_mean])
    # The first and last kept pass of each detailed side: their ends in local metres.
    ends = np.full((count, 4, 2), np.nan)
    counts = np.bincount(kept_owner, minlength=count)
    if len(kept_owner):
        level, at_enter, at_leave = centre[keep], enter[keep], leave[keep]
        on_v = v[keep]

        def world(along_m: np.ndarray) -> np.ndarray:
            x = np.where(on_v, level, along_m)
            y = np.where(on_v, along_m, level)
            return x[:, None] * lines.x_axis[None, :] + y[:, None] * lines.y_axis[None, :]

        entry_points, exit_points = world(at_enter), world(at_leave)
        first = kept_index == 0
        last = kept_index == counts[kept_owner] - 1
        ends[kept_owner[first], 0], ends[kept_owner[first], 1] = (entry_points[first],
                                                                  exit_points[first])
        ends[kept_owner[last], 2], ends[kept_owner[last], 3] = (entry_points[last],
                                                                exit_points[last])
    return SideMowers(mowers, stretch_owner, stretch_m, ends, counts)


def tour_m(start_m: tuple[float, float], end_points_m: np.ndarray,
           pass_counts: np.ndarray) -> np.ndarray:
    """The straight way from ``start_m`` to a lawnmower and home from where it ends, the
    shorter of its patterns: entered at an end of its first pass (or its last, the same
    ways reversed), a boustrophedon of an odd number of passes ends at the other end of
    the last pass, of an even number at the same end. ``end_points_m`` ``(k, 4, 2)``:
    the first pass's two ends, the last pass's two (NaN: unknown, the result NaN).

        >>> ends = np.array([[[0.0, 0.0], [100.0, 0.0], [0.0, 40.0], [100.0, 40.0]]])
        >>> tour_m((-30.0, 0.0), ends, np.array([2])).round(1).tolist()  # home from (0, 40)
        [80.0]
        >>> tour_m((-30.0, 0.0), ends, np.array([3])).round(1).tolist()  # from (100, 40)
        [166.0]
    """
    return _tour(start_m, end_points_m, pass_counts)[0]


def _tour(start_m: tuple[float, float], end_points_m: np.ndarray,
          pass_counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tour_m`, and the straight distance from ``start_m`` to the end the tour
    leaves for home: of its pattern's two ends it enters at the one nearer the start
    (the route's tie-break, missions/coverage/route.py) and leaves from the other."""
    d = np.hypot(end_points_m[..., 0] - start_m[0], end_points_m[..., 1] - start_m[1])
    odd = np.asarray(pass_counts) % 2 == 1
    # The patterns: odd, ends 0-3 or 1-2; even, ends 0-2 or 1-3.
    far_a = np.where(odd, d[:, 3], d[:, 2])
    far_b = np.where(odd, d[:, 2], d[:, 3])
    tour_a, tour_b = d[:, 0] + far_a, d[:, 1] + far_b
    use_a = tour_a <= tour_b
    home = np.where(use_a, np.maximum(d[:, 0], far_a), np.maximum(d[:, 1], far_b))
    return np.minimum(tour_a, tour_b), home


def _beyond_m(tour_m: np.ndarray, straight_m: np.ndarray) -> np.ndarray:
    """How much longer than twice the straight distance to a lawnmower its tour is
    (:func:`tour_m`; 0 where the tour is unknown)."""
    return np.where(np.isfinite(tour_m), np.maximum(tour_m - 2.0 * straight_m, 0.0), 0.0)


class VehicleTimes:
    """The vehicle's private valuation of a piece: seconds to fly it from ``start_m``.

    The missions planner's flight model (``flight_model_for(vehicle)``) over the
    lawnmower it would lay (:func:`piece_lawnmower`): the passes, the airframe's lane
    changes (a multirotor's corners and spurs, a wing's run-ins and U-turns by
    :func:`missions.flight_model.lawnmower_time_s`), the transit from the start and
    back, the climb and the descent (the part that does not shrink with the piece:
    ``fixed_s``). :meth:`estimate` times one piece; :meth:`profile` times one side of a
    cut at many offsets at once (:func:`side_lawnmowers`), what the bargains use. A
    piece reaching into one of its own ``no_fly_m`` zones is valued for the part outside
    them and marked partial: the vehicle alone never takes it; so is a piece whose way in
    from the start would cross a zone (:meth:`profile` marks a side partial from the cut
    where it reaches a zone, valued whole).
    """

    def __init__(self, config: FleetConfig, vehicle: VehicleConfig,
                 start_m: tuple[float, float],
                 no_fly_m: Sequence[Polygon | MultiPolygon] = (),
                 transit_area_m: Polygon | MultiPolygon | None = None) -> None:
        self.swath_m = swath_for(config, vehicle)
        self.radius_m = vehicle.min_turn_radius_m
        self.model = flight_model_for(vehicle)
        # The planner's passes, inside the vehicle's line error (pipeline.pass_spacing_m).
        self.pass_m = pass_spacing_m(self.model, self.swath_m)
        # A swath and a turn of margin: the planner's links and turns run along the
        # piece's boundary, so a piece touching the zone could still lead the path into it.
        self.zones = (shapely.union_all(list(no_fly_m)).buffer(
            ZONE_MARGIN_SWATHS * self.swath_m + self.radius_m) if no_fly_m else None)
        altitude = altitude_for(config, vehicle)
        wing = isinstance(self.model, FixedWingModel)
        self.wing = wing
        # A wing's run-ins and run-outs: at its lane changes, before its first pass and
        # after its last (missions/coverage/wing_paths.py).
        self.run_ins_m = (run_ins_m(self.radius_m, self.model.settle_distance_m,
                                    vehicle.turnaround_m)
                          if isinstance(self.model, FixedWingModel) else (0.0, 0.0, 0.0))
        self.start_m = (float(start_m[0]), float(start_m[1]))
        self.start = shapely.points(start_m[0], start_m[1])
        blocked = shapely.union_all(list(no_fly_m)) if no_fly_m else None
        # A wing's way out and home run over its outer limit, the area and its turn room
        # (plan_vehicle_mission's way_out_area): from a start outside it, home is the leg
        # in from the limit's nearest point, the way in (missions/coverage/route.py:
        # WaysOut); from inside it, straight where the limit allows.
        ways_area = transit_area_m
        self.way_in_leg_m: float | None = None
        if wing and transit_area_m is not None:
            room = turn_space_m(transit_area_m, vehicle.turnaround_m, blocked)
            if isinstance(room, Polygon | MultiPolygon) and not room.is_empty:
                ways_area = room
                way_in = float(shapely.distance(self.start, room))
                self.way_in_leg_m = way_in if way_in > 0 else None
        # The planner's transits go round the survey's bends and holes: the way to a
        # piece beyond a bay is longer than the straight line to it.
        self.reach = (GeodesicDistances(ways_area, self.start_m, blocked=blocked)
                      if ways_area is not None else None)
        self.approach_m = 0.0
        if wing and config.end_for(vehicle) == MissionEnd.LAND.value:
            self.approach_m = (vehicle.approach_m if vehicle.approach_m is not None
                               else DEFAULT_GLIDE_RATIO * altitude)
        self.ends_s = self.model.climb_time_s(altitude) + (
            0.0 if wing else self.model.descent_time_s(altitude))
        self._transits: dict[tuple[int, int], float] = {}
        self.legs = _leg_times(self.model) if isinstance(self.model, MultirotorModel) else None

    def transit_s(self, distance_m: float, home_m: float | None = None) -> float:
        """Out to the piece and back, ``home_m`` the way back if not the same (to the
        metre: thousands of pieces, few distances)."""
        key = (round(distance_m), round(distance_m if home_m is None else home_m))
        if key not in self._transits:
            self._transits[key] = (
                float(self.legs.legs_s(np.array(key, dtype=float), 0.0, 0.0).sum())
                if self.legs is not None else
                self.model.path_time_s(np.array([[0.0, 0.0], [key[0], 0.0],
                                                 [key[0] - key[1], 0.0]])))
        return self._transits[key]

    def _reached_through_zone(self, piece: Piece) -> bool:
        """Would the way in, the leg from the start to the piece's nearest point, cross a
        zone?"""
        return bool(shapely.shortest_line(self.start, piece.geometry).crosses(self.zones))

    def estimate(self, piece: Piece) -> PieceSeconds:
        if (self.zones is not None and not piece.geometry.is_empty
                and self._reached_through_zone(piece)):
            t = self._estimate_outside_zones(piece)
            return PieceSeconds(t.total_s, t.fixed_s, partial=True)
        return self._estimate_outside_zones(piece)

    def _estimate_outside_zones(self, piece: Piece) -> PieceSeconds:
        zones = self.zones
        if zones is not None and piece.geometry.intersects(zones):
            outside = piece.geometry.difference(zones)
            if piece.area_m2 - outside.area > 1.0:
                t = (self._estimate_outside_zones(Piece(as_region(outside))) if outside.area > 1.0
                     else PieceSeconds(0.0))
                return PieceSeconds(t.total_s, t.fixed_s, partial=True)
        if piece.geometry.is_empty:
            return PieceSeconds(0.0)
        distance = self._distance_m(piece)
        width_m = piece.extent_m[1]
        wide = is_wide(width_m, self.swath_m)
        mower = (even_lawnmower(piece, self.pass_m) if wide
                 else piece_lawnmower(piece, self.pass_m))
        home = distance
        home_end_m = None
        if not wide and len(mower.ys_m):
            # Home from where the lawnmower ends, not from its nearest point.
            tour, home_end_m = _tour(self.start_m, self._mower_ends_m(mower),
                                     np.array([len(mower.ys_m)]))
            home += float(_beyond_m(tour, np.array([float(shapely.distance(piece.geometry,
                                                                           self.start))]))[0])
        if self.wing:
            last_leg = (float(self._last_legs_m(home_end_m)[0])
                        if home_end_m is not None and self.approach_m > 0 else None)
            lanes = len(mower.ys_m) - 1
            turns = ((float(lane_changes_m(mower.ys_m, mower.enter_m, mower.leave_m,
                                           self.radius_m, mower.spacing_m)), lanes)
                     if lanes > 0 else None)
            return self._wing_seconds(mower.inside_m, mower.spacing_m, distance, home,
                                      turns, last_leg)
        # The way home beyond the way out grows with the piece (it is the lawnmower's
        # length): a coalition member flying a share of the piece does not pay it whole.
        fixed_s = self.ends_s + self.transit_s(distance)
        total_s = self.ends_s + self.transit_s(distance, home)
        assert self.legs is not None
        return PieceSeconds(total_s + self.legs.lawnmower_s(mower), fixed_s)

    @staticmethod
    def _mower_ends_m(mower: PieceLawnmower) -> np.ndarray:
        """The ends of ``mower``'s first and last passes in local metres, ``(1, 4, 2)``
        as :func:`tour_m` takes them: home is from where the lawnmower ends, not from
        the piece's nearest point (after an odd number of passes a multirotor is at the
        far end of its piece; convex-16: its quads' ways home were 2.7x what twice the
        distance to their pieces gave, their estimates 26 % short)."""
        c, s_ = math.cos(mower.angle_rad), math.sin(mower.angle_rad)
        ys = mower.ys_m[[0, 0, -1, -1]]
        xs = np.array([mower.enter_m[0], mower.leave_m[0], mower.enter_m[-1],
                       mower.leave_m[-1]])
        return np.column_stack([xs * c - ys * s_, xs * s_ + ys * c])[None]

    def _last_legs_m(self, home_end_m: np.ndarray) -> np.ndarray:
        """The last straight leg of the way home from each lawnmower, along which a fixed
        wing's landing approach lies, from the straight distance to the end it leaves for
        home (:func:`_tour`; NaN: unknown, inf): from a start outside the wing's outer
        limit the way in (:attr:`way_in_leg_m`), else that straight way. Taken as the
        whole way home, a wing landing at a start 160 m off the area was 30-40 s short
        (bench_division's C-03; missions/coverage/build.py: ``mission_end_for``)."""
        known = np.isfinite(home_end_m)
        leg = home_end_m if self.way_in_leg_m is None else self.way_in_leg_m
        return np.where(known, leg, np.inf)

    DETOUR_SPACING_M = 25.0
    """Outline points this far apart (or :data:`DETOUR_POINTS_MAX` of them) are where a
    piece's way round is measured, when the straight way in is not flyable."""

    def _detour_m(self, points_m: np.ndarray) -> float:
        """How much longer than straight the way to the nearest of ``points_m`` is (0
        without a transit area, or when no way round is found)."""
        if self.reach is None or len(points_m) == 0:
            return 0.0
        way = self.reach.distances_m(points_m)
        straight = np.hypot(*(np.asarray(points_m) - np.asarray(self.start_m)).T)
        finite = np.isfinite(way)
        if not finite.any():
            return 0.0
        return max(float(way[finite].min()) - float(straight.min()), 0.0)

    def _distance_m(self, piece: Piece) -> float:
        """From the start to the piece the way the planner's transits go."""
        straight = float(shapely.distance(piece.geometry, self.start))
        if self.reach is None or straight == 0.0:
            return straight
        if self.reach.sees(shapely.shortest_line(self.start, piece.geometry)):
            return straight  # the straight way in is flyable: no detour
        outline = shapely.boundary(piece.geometry)
        spacing = max(self.DETOUR_SPACING_M, float(outline.length) / DETOUR_POINTS_MAX)
        return straight + self._detour_m(shapely.get_coordinates(
            shapely.segmentize(outline, spacing)))

    def _wing_seconds(self, stretches_m: np.ndarray, spacing_m: float,
                      distance_m: float, home_m: float | None = None,
                      lane_changes: tuple[float, int] | None = None,
                      last_leg_m: float | None = None) -> PieceSeconds:
        """A fixed wing's time: each stretch of a line inside the piece is a pass of its
        own (around a hole, into a bay: the planner's cells); without turnaround room
        it turns inside the piece, so each pass ends a turn radius short of the edge
        (missions/coverage/wing_paths.py). ``home_m``: the way home from where its
        passes end, if not ``distance_m``. ``lane_changes``: how long the lane changes
        between the pass lines are in all, and how many, timed in the planner's pass
        order between their staggered ends (:func:`missions.coverage.lane_changes_m`);
        any further stretches' are the mean U-turn.
        ``last_leg_m``: the way home's last straight leg (:meth:`_last_legs_m`), if
        known, else the whole way home."""
        model = self.model
        home = distance_m if home_m is None else home_m
        fixed_s = self.ends_s + self.transit_s(distance_m)  # (see _estimate_outside_zones)
        # Run on past both ends of each pass (or turned inside: the pass shorter), and the
        # first run-in and last run-out as the room allows.
        run_in, first, last = self.run_ins_m
        lengths = stretches_m + 2.0 * min(run_in, 0.0)
        leads_m = first + last - 2.0 * max(run_in, 0.0)
        # Landing: an approach longer than the leg home costs the run back out, a
        # turn and the run in again (missions/coverage/build.py: end_time_s).
        last_leg = home if last_leg_m is None or not math.isfinite(last_leg_m) else last_leg_m
        beyond = self.approach_m - min(last_leg, home)
        landing_s = ((2.0 * beyond + math.pi * self.radius_m) / model.speed_m_s
                     if beyond > 0 else 0.0)
        timed_m, timed = lane_changes if lane_changes is not None else (0.0, 0)
        total_s = self.ends_s + landing_s + lawnmower_time_s(
            model, np.maximum(lengths, 0.0), spacing_m, transit_m=distance_m + home + leads_m,
            run_in_m=max(run_in, 0.0), timed_lane_changes_m=timed_m,
            timed_lane_changes=timed)
        return PieceSeconds(max(total_s, fixed_s), fixed_s)

    def profile(self, lines: SideLines, offsets_m: np.ndarray) -> SideSeconds:
        """:meth:`estimate` of the side of a cut at each of ``offsets_m`` (see
        :data:`negotiation.division.time_model.SideProfile`)."""
        offsets = np.asarray(offsets_m, dtype=float)
        sides = side_lawnmowers(lines, offsets, self.pass_m, self.swath_m)
        distance, straight = self._side_distances_m(lines, offsets)
        # Home from where each side's lawnmower ends (:meth:`_mower_ends_m`).
        tour, home_end_m = _tour(self.start_m, sides.end_points_m, sides.pass_counts)
        home = distance + _beyond_m(tour, straight)
        if self.wing:
            per_offset = np.split(sides.stretch_m[np.argsort(sides.stretch_owner, kind="stable")],
                                  np.cumsum(np.bincount(sides.stretch_owner,
                                                        minlength=len(offsets)))[:-1])
            turns = self._side_lane_changes_m(sides.mowers, len(offsets))
            last_legs = (self._last_legs_m(home_end_m) if self.approach_m > 0
                         else np.full(len(offsets), np.inf))
            times = [self._wing_seconds(st, float(sp), float(d), float(h), t, float(g))
                     for st, sp, d, h, t, g
                     in zip(per_offset, sides.mowers.spacing_m, distance, home, turns,
                            last_legs, strict=True)]
            total = np.array([t.total_s for t in times])
            fixed = np.array([t.fixed_s for t in times])
        else:
            assert self.legs is not None
            # transit_s's legs for every offset at once (to the metre as it does).
            out_s = self.legs.legs_s(np.rint(distance), 0.0, 0.0)
            fixed = self.ends_s + 2.0 * out_s
            total = (self.ends_s + out_s + self.legs.legs_s(np.rint(home), 0.0, 0.0)
                     + self.legs.lawnmowers_s(sides.mowers))
        partial = np.zeros(len(offsets), dtype=bool)
        if self.zones is not None:
            near = lines.region.intersection(self.zones)
            if not near.is_empty:
                points = shapely.get_coordinates(near.boundary)
                partial = offsets > float((points @ lines.x_axis).min())
        return SideSeconds(total, fixed, partial)

    def _side_lane_changes_m(self, mowers: Lawnmowers,
                             count: int) -> list[tuple[float, int] | None]:
        """Each of ``count`` side lawnmowers' lane changes between its pass lines, as
        :meth:`_wing_seconds` takes them (:func:`missions.coverage.lane_changes_m`, the
        mowers of as many passes at once)."""
        passes = np.bincount(mowers.owner, minlength=count)
        order = np.lexsort((mowers.index, mowers.owner))  # each mower's passes in a row
        first = np.cumsum(passes) - passes
        result: list[tuple[float, int] | None] = [None] * count
        for lines in np.unique(passes[passes > 1]):
            owners = np.flatnonzero(passes == lines)
            at = order[first[owners][:, None] + np.arange(lines)[None, :]]
            spacing = mowers.spacing_m[owners]
            metres = lane_changes_m((mowers.index[at] + 0.5) * spacing[:, None],
                                    mowers.enter_m[at], mowers.leave_m[at], self.radius_m,
                                    spacing)
            for k, m in zip(owners, metres, strict=True):
                result[k] = (float(m), int(lines) - 1)
        return result

    def _side_distances_m(self, lines: SideLines,
                          offsets_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """From the start to the side at each offset: the nearest of the lines
        ``x = const`` up to the cut, the way the transits go and straight."""
        across = lines.across
        sx, sy = lines.to_frame(self.start_m)
        entries, exits = across.entries_m, across.exits_m
        off = np.where(sy < entries, entries - sy, np.where(sy > exits, sy - exits, 0.0))
        dy = np.min(np.where(np.isfinite(entries), off, np.inf), axis=1)
        dx = np.maximum(np.abs(across.levels_m - sx) - 0.5 * across.step_m, 0.0)
        nearest = np.hypot(dx, dy)
        nearest_straight = nearest
        if self.reach is not None:
            # Round the bends: each line's detour measured at its ends, on every
            # DETOUR_EVERY-th line (the rest take their neighbours').
            sampled = np.arange(0, len(nearest), DETOUR_EVERY)
            ends = np.stack([across.first_m[sampled], across.last_m[sampled]], axis=1)
            level = np.repeat(across.levels_m[sampled, None], 2, axis=1)
            ok = np.isfinite(ends)
            frame = np.column_stack([level[ok], ends[ok]])
            points = frame @ np.vstack([lines.x_axis, lines.y_axis])
            if len(points):
                way = self.reach.distances_m(points)
                straight = np.hypot(*(points - np.asarray(self.start_m)).T)
                excess = np.full(ends.shape, np.inf)
                excess[ok] = np.where(np.isfinite(way), way - straight, 0.0)
                line_excess = np.maximum(np.min(excess, axis=1), 0.0)
                line_excess = np.where(np.isfinite(line_excess), line_excess, 0.0)
                nearest = nearest + np.interp(np.arange(len(nearest)), sampled, line_excess)
        rows = np.clip(np.searchsorted(across.levels_m - 0.5 * across.step_m, offsets_m,
                                       side="right") - 1, 0, len(nearest) - 1)

        def up_to_cut(per_line: np.ndarray) -> np.ndarray:
            per_line = np.minimum.accumulate(per_line)
            distance = per_line[rows]
            return np.where(np.isfinite(distance), distance, per_line[-1])

        return up_to_cut(nearest), up_to_cut(nearest_straight)


DETOUR_EVERY = 8
"""A side's lines whose way round is measured: every eighth (:meth:`VehicleTimes.profile`)."""

DETOUR_POINTS_MAX = 96
"""A polygon's way round is measured at this many outline points at most."""


def piece_time_estimate(config: FleetConfig, vehicle: VehicleConfig,
                        start_m: tuple[float, float],
                        no_fly_m: Sequence[Polygon | MultiPolygon] = (),
                        transit_area_m: Polygon | MultiPolygon | None = None) -> PieceEstimate:
    """The vehicle's private valuation of a piece (:meth:`VehicleTimes.estimate`)."""
    return VehicleTimes(config, vehicle, start_m, no_fly_m, transit_area_m).estimate


def transit_area_for(survey: Survey, name: str) -> Polygon | MultiPolygon:
    """Where vehicle ``name``'s transits may run: the survey area less its own no-fly
    zones."""
    zones = survey.no_fly_m.get(name, ())
    if not zones:
        return survey.area_m
    return as_region(survey.area_m.difference(shapely.union_all(list(zones))))


def negotiation_settings(config: FleetConfig) -> NegotiationSettings:
    return NegotiationSettings(seed=config.negotiation.seed,
                               max_steps=config.negotiation.max_steps,
                               timeout_s=config.negotiation.agent_timeout_s)


CALIBRATION_ROUNDS = 3
"""Divisions at most per plan: after each, every vehicle's closed-form estimate is scaled
by the planner's own time for the piece it got (its private calibration), and the team
divides again while the planned finish times are more than :data:`BALANCED_WITHIN` apart."""

BALANCED_WITHIN = 0.01

CALIBRATED_TEAM_MAX = 32
"""Larger teams divide once (then the local adjustments): at 100 vehicles every round
re-cuts every piece and the factors learnt on the old pieces miss the new ones by more
(planned makespan / T* 1.36, 1.50, 1.58 over three rounds on a 4.6 km² star)."""


class Valuations:
    """Every vehicle's :class:`VehicleTimes` for one negotiation, each built once: a
    negotiation divides again and again (calibration, rebalance, adjustments) with the
    same vehicles, starts and area, and building one (its way round the area's bends, a
    visibility graph) took a fifth of a 100-vehicle division's time, each time."""

    def __init__(self, config: FleetConfig, survey: Survey,
                 starts: Mapping[str, GeoPoint]) -> None:
        self._config, self._survey, self._starts = config, survey, starts
        self._times: dict[str, VehicleTimes] = {}

    def times(self, name: str) -> VehicleTimes:
        times = self._times.get(name)
        if times is None:
            survey = self._survey
            times = VehicleTimes(self._config, self._config.vehicle(name),
                                 survey.frame.point_to_local(self._starts[name]),
                                 survey.no_fly_m[name], transit_area_for(survey, name))
            self._times[name] = times
        return times


DEFAULT_DISCOUNT_FACTOR = 0.95
"""A vehicle's discount factor in its bargains when its fleet file gives none."""


def discount_factor(vehicle: VehicleConfig) -> float:
    """The vehicle's private discount factor (:data:`DEFAULT_DISCOUNT_FACTOR` unless its
    fleet file gives one)."""
    return (vehicle.discount_factor if vehicle.discount_factor is not None
            else DEFAULT_DISCOUNT_FACTOR)


def division_specs(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                   names: Sequence[str],
                   calibration: Mapping[str, float] | None = None,
                   valuations: Valuations | None = None) -> list[DivisionAgentSpec]:
    """One division agent per named vehicle (fleet-file order) with its private estimate,
    scaled by its ``calibration`` factor (planned seconds over estimated seconds);
    ``valuations``: the negotiation's, else built for this call."""
    valuations = valuations or Valuations(config, survey, starts)
    specs = []
    for v in config.vehicles:
        if v.name not in names:
            continue
        times = valuations.times(v.name)
        start_m = times.start_m
        factor = (calibration or {}).get(v.name, 1.0)
        specs.append(DivisionAgentSpec(
            v.name, start_m, _scaled(times.estimate, factor), v.endurance_s,
            discount_factor(v), _scaled_profile(times.profile, factor)))
    return specs


def _scaled(estimate: PieceEstimate, factor: float) -> PieceEstimate:
    if factor == 1.0:
        return estimate

    def scaled(piece: Piece) -> PieceSeconds:
        t = estimate(piece)
        return PieceSeconds(t.total_s * factor, t.fixed_s * factor, t.partial)

    return scaled


def _scaled_profile(profile: SideProfile, factor: float) -> SideProfile:
    if factor == 1.0:
        return profile

    def scaled(lines: SideLines, offsets_m: np.ndarray) -> SideSeconds:
        t = profile(lines, offsets_m)
        return SideSeconds(t.total_s * factor, t.fixed_s * factor, t.partial)

    return scaled


def negotiate_ground(
    config: FleetConfig,
    survey: Survey,
    starts: Mapping[str, GeoPoint],
    *,
    area_m: Polygon | MultiPolygon | None = None,
    names: Sequence[str] | None = None,
    observer: Callable[[NegotiationEvent], None] | None = None,
    silent_after_step: Mapping[str, int] | None = None,
    divider: Callable[..., Division] = divide_area,
) -> AreaAgreement:
    """The division at the ground station (every vehicle's agent in this process).

    Recursive cuts bargained between coalitions (:mod:`negotiation.division`); each
    vehicle values a piece by its own time. ``silent_after_step`` names vehicles whose
    agents do not answer: they are left out and the others divide the whole area. One
    vehicle left takes the whole area (outcome ``ok``). A division that fails, or leaves
    a vehicle a piece it cannot fly within its endurance, is a :class:`PlanningError`.
    ``divider`` is :func:`negotiation.division.recursive.divide_area` (the negotiation)
    or, for benchmarks, ``oracle_divide`` (the centralised optimiser).
    """
    chosen = [v.name for v in config.vehicles if names is None or v.name in names]
    dropped = sorted(n for n in (silent_after_step or {}) if n in chosen)
    active = [n for n in chosen if n not in dropped]
    area = survey.area_m if area_m is None else area_m
    if not active:
        raise PlanningError("no vehicle is left to fly the survey")
    for name in active:
        start = shapely.points(*survey.frame.point_to_local(starts[name]))
        if any(zone.covers(start) for zone in survey.no_fly_m[name]):
            raise PlanningError(
                f"vehicle {name!r}: its start is inside its own no-fly zone, so its path "
                "would fly inside its own no-fly zone; move its start")
    if len(active) == 1 and survey.no_fly_m[active[0]]:
        # Alone, it flies all but its own zones (nobody else could fly them).
        area = as_region(area.difference(shapely.union_all(list(survey.no_fly_m[active[0]]))))
    # A large team plans a hundred missions a round: on every core (see fleet.fork_pool).
    pool = (ForkPool(functools.partial(_plan_task, config, survey, starts))
            if len(active) > PARALLEL_PLANNING_MIN_VEHICLES else None)
    valuations = Valuations(config, survey, starts)
    ahead = (PlannedAhead(config, survey, starts, pool)
             if pool is not None and pool.forked else None)
    try:
        settings = CutSettings(seed=config.negotiation.seed)
        calibration = {n: 1.0 for n in active}
        coalitions: dict[frozenset[str], float] = {}
        best: tuple[float, Division, dict[str, float]] | None = None
        total_wall_s = 0.0
        events: dict[int, list[NegotiationEvent]] = {}
        rounds = CALIBRATION_ROUNDS if 1 < len(active) <= CALIBRATED_TEAM_MAX else 1
        for _ in range(rounds):
            specs = division_specs(config, survey, starts, active, calibration, valuations)
            recorded: list[NegotiationEvent] = []
            division = divider(area, specs, settings, recorded.append, coalitions,
                               on_piece=ahead)
            events[id(division)] = recorded
            total_wall_s += division.wall_time_s
            if division.failure is not None:
                raise PlanningError(f"the division failed: {division.failure}; check the "
                                    "vehicles' endurance and the area")
            planned = _planned_times(config, survey, starts, division, pool, ahead)
            makespan = max(planned.values())
            if best is not None and makespan >= best[0]:
                # Calibrated by the pieces they had, the estimates missed the new pieces by
                # more (large teams: every piece changes): no further round.
                break
            best = (makespan, division, planned)
            areas = {n: division.pieces[n].area for n in planned}
            if makespan <= (1.0 + BALANCED_WITHIN) * balanced_bound_s(areas, planned):
                break
            _learn(division, planned, areas, calibration, coalitions)
        assert best is not None
        _, division, planned = best
        if len(active) > 1:
            rounds = rebalance_rounds(len(active))
            division, planned, wall_s = _rebalance(
                config, survey, starts, area, division, planned, settings, divider, events,
                rounds, profiled=len(active) > CALIBRATED_TEAM_MAX, pool=pool,
                valuations=valuations, ahead=ahead)
            total_wall_s += wall_s
        if len(active) > 1:
            total_wall_s += _adjust_last_cuts(config, survey, starts, division, planned, settings,
                                              divider, pool, valuations, ahead)
        if len(active) > 1:
            # A small team's trades plan two missions at a time: on both cores too.
            trading = len(active) <= TRADE_TEAM_MAX
            side_pool = pool if pool is not None or not trading else ForkPool(
                functools.partial(_plan_task, config, survey, starts), processes=2)
            try:
                began = time.perf_counter()
                if trading:
                    _trade_with_neighbours(config, survey, starts, division, planned, settings,
                                           valuations, oracle=divider is oracle_divide,
                                           pool=side_pool)
                _hand_over_slivers(config, survey, starts, division, planned, valuations,
                                   side_pool)
                total_wall_s += time.perf_counter() - began
            finally:
                if side_pool is not pool and side_pool is not None:
                    side_pool.close()
        division.wall_time_s = total_wall_s
        for event in events[id(division)]:  # the observer sees the division that is kept
            if observer is not None:
                observer(event)
        return division_agreement(area, config, active, dropped, division, planned)
    finally:
        if pool is not None:
            # Missions still started (a division that failed) are not waited for.
            pool.close(discard=ahead is not None and ahead.waiting)


class PlannedRate:
    """A vehicle's valuation learnt from its last planned mission: any piece at that
    mission's ``fixed_s`` (its way there and back and its climb, as its estimate has them
    for the piece it had; at most :data:`REBALANCE_FIXED_MAX` of the mission) plus the
    seconds per square metre the rest of the mission took, with the closed-form
    estimate's word on what it may not fly (its zones; ``estimate`` None for a vehicle
    without any). Spread over the area too, the fixed time made a vehicle far from its
    piece look as if half the piece took it half the time, and the rounds moved too
    little area off a late vehicle and too much onto an early one.

        >>> from shapely.geometry import box
        >>> flat = lambda p: PieceSeconds(100.0 + p.area_m2 / 100.0, 100.0)
        >>> rate = PlannedRate(flat, None, Piece(box(0, 0, 100, 100)), 300.0, 100.0)
        >>> rate.estimate(Piece(box(0, 0, 50, 100))).total_s
        200.0
    """

    def __init__(self, estimate: PieceEstimate | None, profile: SideProfile | None,
                 piece: Piece, planned_s: float, fixed_s: float = 0.0) -> None:
        self._estimate = estimate
        self._profile = profile
        self.fixed_s = min(max(fixed_s, 0.0), REBALANCE_FIXED_MAX * planned_s)
        self.seconds_per_m2 = (planned_s - self.fixed_s) / max(piece.area_m2, 1e-9)

    def estimate(self, piece: Piece) -> PieceSeconds:
        partial = (self._estimate is not None and not piece.geometry.is_empty
                   and self._estimate(piece).partial)
        return PieceSeconds(self.fixed_s + self.seconds_per_m2 * piece.area_m2,
                            self.fixed_s, partial)

    def profile(self, lines: SideLines, offsets_m: np.ndarray) -> SideSeconds:
        """:meth:`estimate` of a side at many cuts (its areas from the lines; partial
        from the closed-form profile where the vehicle has zones)."""
        offsets = np.asarray(offsets_m, dtype=float)
        total = self.fixed_s + self.seconds_per_m2 * lines.areas_m2(offsets)
        partial = (self._profile(lines, offsets).partial if self._profile is not None
                   else np.zeros(len(offsets), dtype=bool))
        return SideSeconds(total, np.full(len(offsets), self.fixed_s), partial)


def _score(areas_m2: Mapping[str, float], planned: Mapping[str, float]) -> float:
    """How a division is judged, from its pieces' areas and planned times (by vehicle):
    its planned makespan, times the square root of its makespan over its balanced bound
    (a division a little quicker but far out of balance, one vehicle done long before
    the others, does not win)."""
    makespan = max(planned.values())
    bound = balanced_bound_s({n: areas_m2[n] for n in planned}, planned)
    return makespan * math.sqrt(makespan / bound) if bound > 0 else makespan


def _areas_m2(division: Division) -> dict[str, float]:
    return {n: p.area for n, p in division.pieces.items()}


REBALANCE_ROUNDS = 5
"""Rebalance rounds at most for a team of up to :data:`CALIBRATED_TEAM_MAX`."""

REBALANCE_FIXED_MAX = 0.8
"""The largest share of a planned mission :class:`PlannedRate` counts as fixed time: the
rest scales with the area (the estimate's fixed time is its own; a piece is never all
transit)."""

REBALANCE_PATIENCE = 2
"""Rounds in a row without a better score after which the rebalance stops."""

LARGE_TEAM_REBALANCE_ROUNDS = 3
"""Rebalance rounds at most for a team of up to :data:`HUNDRED_TEAM_MIN` - 1 vehicles
beyond :data:`CALIBRATED_TEAM_MAX` (a team divided once): on bench_division's six
teams of 64, three rounds left makespans 4.4 % shorter (geometric mean; none longer)
than one, for about 3 s more."""

HUNDRED_TEAM_MIN = 65
"""From this many vehicles a team has :data:`HUNDRED_TEAM_REBALANCE_ROUNDS`."""

HUNDRED_TEAM_REBALANCE_ROUNDS = 1
"""Rebalance rounds at most for a team of :data:`HUNDRED_TEAM_MIN` or more: each round
plans every vehicle's mission again (a hundred plans), and a hundred vehicles agree in
under 10 s."""


def rebalance_rounds(vehicles: int) -> int:
    """Rebalance rounds at most for a team of ``vehicles``.

    >>> rebalance_rounds(16), rebalance_rounds(64), rebalance_rounds(100)
    (5, 3, 1)
    """
    if vehicles <= CALIBRATED_TEAM_MAX:
        return REBALANCE_ROUNDS
    return (LARGE_TEAM_REBALANCE_ROUNDS if vehicles < HUNDRED_TEAM_MIN
            else HUNDRED_TEAM_REBALANCE_ROUNDS)


def _rebalance(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
               area: Polygon | MultiPolygon, division: Division, planned: dict[str, float],
               settings: CutSettings, divider: Callable[..., Division],
               events: dict[int, list[NegotiationEvent]], rounds: int,
               profiled: bool, pool: ForkPool | None = None,
               valuations: Valuations | None = None, ahead: PlannedAhead | None = None
               ) -> tuple[Division, dict[str, float], float]:
    """Bargain every cut of the division's tree again (same directions, same
    coalitions), each vehicle valuing a piece at the rate its last planned mission
    flew (:class:`PlannedRate`): a coalition then values a side at its area over its
    members' summed rates, so each cut moves to where the coalitions' planned rates
    finish together. The tree stays, so each round's pieces are near the last's and
    the rates learnt on them fit. At most ``rounds`` rounds, none once the planned
    finish times are within :data:`BALANCED_WITHIN` of T*, and none after
    :data:`REBALANCE_PATIENCE` rounds without a better score; returns the best division
    by :func:`_score`, its planned times and the bargains' wall time (each division's
    events into ``events``, by its id). ``profiled``: the bargains value sides from
    the rates' profiles (lines, not polygons: what a large team needs to agree in
    seconds; on 2-16 vehicles the polygons balanced a little better)."""
    wall_s = 0.0
    valuations = valuations or Valuations(config, survey, starts)
    best = (_score(_areas_m2(division), planned), division, planned)
    current, times = division, planned
    stale = 0
    for _ in range(rounds):
        areas = {n: current.pieces[n].area for n in times}
        if max(times.values()) <= (1.0 + BALANCED_WITHIN) * balanced_bound_s(areas, times):
            break  # balanced already: nothing to move
        specs = []
        for spec in division_specs(config, survey, starts, list(times), None, valuations):
            # A vehicle without zones is never partial: its valuation needs no polygon.
            zoned = bool(survey.no_fly_m[spec.name])
            piece = Piece(current.pieces[spec.name])
            fixed_s = valuations.times(spec.name).estimate(piece).fixed_s
            rate = PlannedRate(spec.estimate if zoned else None,
                               spec.profile if zoned else None,
                               piece, times[spec.name], fixed_s)
            specs.append(DivisionAgentSpec(spec.name, spec.position_m, rate.estimate,
                                           spec.endurance_s, spec.discount_factor,
                                           rate.profile if profiled else None))
        if len(specs) < 2:
            break
        # Vehicles left without a piece stay out; the tree's nodes without them.
        recorded: list[NegotiationEvent] = []
        again = divider(area, specs, settings, recorded.append, tree=current.tree_of(times),
                        on_piece=ahead)
        events[id(again)] = recorded
        wall_s += again.wall_time_s
        if again.failure is not None:
            break
        try:
            retimed = _planned_times(config, survey, starts, again, pool, ahead)
        except PlanningError:
            break
        score = _score(_areas_m2(again), retimed)
        if score < best[0]:
            best, stale = (score, again, retimed), 0
        else:
            stale += 1
            if stale >= REBALANCE_PATIENCE:
                break
        current, times = again, retimed
    return best[1], best[2], wall_s


PARALLEL_PLANNING_MIN_VEHICLES = 16
"""A team larger than this plans its missions on every core while it negotiates."""

ADJUSTMENTS = 4
"""Local adjustments at least allowed after the calibration rounds (one per ten vehicles
in a larger team; see :func:`_adjust_last_cuts`)."""

ADJUSTED_GROUP_MAX = 16
"""The most vehicles a local adjustment divides again (each one's mission is re-planned)."""

STRAGGLER_FIXED_FRACTION = 0.5
"""A vehicle planned last whose estimate for its piece is at least this much fixed time
(transit, climb) is a straggler: its group's adjustment also tries dividing the group's
pieces without it, and keeps the better of the two."""


def _adjust_last_cuts(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                      division: Division, planned: dict[str, float], settings: CutSettings,
                      divider: Callable[..., Division], pool: ForkPool | None = None,
                      valuations: Valuations | None = None,
                      ahead: PlannedAhead | None = None) -> float:
    """Finish the division locally: the vehicle planned to finish last and the coalition
    it was cut from last (the deepest cut where it stood alone; once that group was
    tried, the cut above it; at most :data:`ADJUSTED_GROUP_MAX` vehicles in all) divide
    their pieces again by the same recursive bargains, each valuing with its estimate
    calibrated by the planner's time for the piece it has; kept when the whole
    division's :func:`_score` drops. The rest of the division stands. At most :data:`ADJUSTMENTS`
    adjustments, or one per ten vehicles. Returns the bargains' wall time (seconds)."""
    wall_s = 0.0
    valuations = valuations or Valuations(config, survey, starts)
    # The last cut of each vehicle: the one where it is a coalition by itself.
    # Every cut's coalitions together, smallest first: the groups a vehicle was cut in.
    nodes = sorted({frozenset(c.low + c.high) for c in division.cuts}, key=len)
    tried: set[frozenset[str]] = set()
    stood_down: set[str] = set()  # stragglers an adjustment left without a piece
    for _ in range(max(ADJUSTMENTS, len(planned) // 10)):
        worst = max(planned, key=lambda n: planned[n])
        # Its last cut first; once that was tried, the cut above it.
        group = next((g for g in nodes if worst in g and g not in tried
                      and len(g) <= ADJUSTED_GROUP_MAX), None)
        if group is None:
            return wall_s
        tried.add(group)
        holding = [n for n in sorted(group) if n in division.pieces]
        region = as_region(shapely.union_all([division.pieces[n] for n in holding]))
        if in_parts_beyond(region, polygons_of(survey.area_m)):
            # A group inside one an earlier adjustment divided again: its pieces need not
            # meet any more, and dividing them would leave a vehicle a piece in parts
            # (holed-34, 64 vehicles: two pieces in two parts each).
            continue
        raw = {}
        for n in holding:  # a vehicle left idle has nothing to calibrate by
            raw[n] = valuations.times(n).estimate(Piece(division.pieces[n]))
        members = [n for n in sorted(group) if n not in stood_down]
        candidates = [members]
        if (len(holding) > 1
                and raw[worst].fixed_s >= STRAGGLER_FIXED_FRACTION * raw[worst].total_s):
            # A straggler, its time mostly its way there and back: the group also
            # divides without it, and the better of the two is kept (a far, slow vehicle
            # was left a sliver: 92 m² in 647 s beside the others' 400 s).
            candidates.append([n for n in members if n != worst])
        best: tuple[float, Division, dict[str, float], list[str]] | None = None
        for names in candidates:
            calibration = {n: planned[n] / raw[n].total_s if raw[n].total_s > 0 else 1.0
                           for n in holding if n in names}
            specs = division_specs(config, survey, starts, names, calibration, valuations)
            local = divider(region, specs, settings, on_piece=ahead)
            wall_s += local.wall_time_s
            if local.failure is not None or not local.pieces:
                continue
            try:
                retimed = _planned_times(config, survey, starts, local, pool, ahead)
            except PlanningError:
                # A piece of the new division the planner cannot fly (e.g. a sliver hole
                # left where the group's pieces met): not a candidate.
                continue
            # Judged on the whole division: a group better balanced but later than the
            # others' makespan is no gain.
            after_areas = {n: a for n, a in _areas_m2(division).items() if n not in holding}
            after_areas.update(_areas_m2(local))
            after_planned = {n: t for n, t in planned.items() if n not in holding}
            after_planned.update(retimed)
            score = _score(after_areas, after_planned)
            if best is None or score < best[0]:
                best = (score, local, retimed, names)
        if best is None or best[0] >= _score(_areas_m2(division), planned) - 1e-6:
            continue
        _, local, retimed, names = best
        for n in holding:
            division.pieces.pop(n, None)
            division.seconds.pop(n, None)
            planned.pop(n, None)
        division.pieces.update(local.pieces)
        division.seconds.update(local.seconds)
        stood_down.update(n for n in members if n not in names)
        # Its messages count; its moves are not StepSummaries of the kept division's
        # recording (steps stay the tree's).
        division.messages += local.messages
        division.wire_bytes += local.wire_bytes
        planned.update(retimed)
    return wall_s


TRADE_TEAM_MAX = 64
"""The largest team whose neighbours trade area after the cuts
(:mod:`negotiation.division.trades`): each trade plans a few missions of two vehicles
(a hundred vehicles agree in under 10 s without them)."""

TRADE_ATTEMPTS_MAX = 24
"""Trades tried at most (fewer in a team of under 12: two per vehicle,
:data:`negotiation.division.trades.TRADES_PER_VEHICLE`)."""


def _seconds_of(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                valuations: Valuations, pool: ForkPool | None = None
                ) -> Callable[[Mapping[str, Polygon | MultiPolygon]], dict[str, float]]:
    """Each vehicle's planned seconds for a piece it is offered (``{vehicle: piece}``, on
    ``pool``'s workers when it has forked): infinite for a piece it cannot fly (its
    planner fails, its estimate has it in its zones, it outlasts its endurance, or its
    mission covers less of it than :data:`missions.coverage.COVERED_FLOOR`)."""

    def seconds_of(sides: Mapping[str, Polygon | MultiPolygon]) -> dict[str, float]:
        flyable = {n: p for n, p in sides.items() if not (
            survey.no_fly_m[n] and valuations.times(n).estimate(Piece(p)).partial)}
        missions = _planned_missions(config, survey, starts, flyable, pool,
                                     skip_unflyable=True)
        timed = {}
        for name in sides:
            mission = missions.get(name)
            figures = None if mission is None else mission.estimates
            timed[name] = (math.inf if figures is None
                           or figures.covered_fraction < COVERED_FLOOR
                           or figures.flight_time_s > config.vehicle(name).endurance_s
                           else figures.flight_time_s)
        return timed

    return seconds_of


def _trade_with_neighbours(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                           division: Division, planned: dict[str, float],
                           settings: CutSettings, valuations: Valuations,
                           oracle: bool = False, pool: ForkPool | None = None) -> None:
    """The division's last stage but one: the vehicle planned last and its neighbours
    trade area, each valuing a side by its own planned missions (:func:`_seconds_of`; the
    pieces and ``planned`` are updated in place; the oracle trades by root finding)."""
    rates = {}
    for name, seconds in planned.items():
        piece = Piece(division.pieces[name])
        fixed_s = valuations.times(name).estimate(piece).fixed_s
        rates[name] = PlannedRate(None, None, piece, seconds, fixed_s).seconds_per_m2
    discount = {v.name: discount_factor(v) for v in config.vehicles}
    report = trade_with_neighbours(division.pieces, planned,
                                   _seconds_of(config, survey, starts, valuations, pool),
                                   discount, settings,
                                   attempts_max=TRADE_ATTEMPTS_MAX,
                                   finder=oracle_cut if oracle else None,
                                   seconds_per_m2=rates)
    division.messages += report.messages
    division.wire_bytes += report.wire_bytes


def _hand_over_slivers(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                       division: Division, planned: dict[str, float], valuations: Valuations,
                       pool: ForkPool | None = None) -> None:
    """The last stage: a vehicle left a sliver hands it to a neighbour that flies both
    by the time the last vehicle is done (:func:`negotiation.division.hand_over_slivers`);
    it stays on the ground."""
    for name in hand_over_slivers(division.pieces, planned,
                                  _seconds_of(config, survey, starts, valuations, pool)):
        division.seconds.pop(name, None)


def _learn(division: Division, planned: Mapping[str, float], areas: Mapping[str, float],
           calibration: dict[str, float], coalitions: dict[frozenset[str], float]) -> None:
    """What each vehicle and each coalition learns from a division's planned missions:
    its measured time (a coalition's: the balanced bound of its members' pieces) over what
    it estimated, folded into its private factor for the next division."""
    for n, seconds in planned.items():
        estimated = division.seconds[n]
        if estimated > 0:
            calibration[n] *= seconds / estimated
    for cut in division.cuts:
        for members, estimated in ((cut.low, cut.low_s), (cut.high, cut.high_s)):
            if len(members) < 2 or not math.isfinite(estimated) or estimated <= 0:
                continue
            flown = {n: planned[n] for n in members if n in planned}
            measured = balanced_bound_s({n: areas[n] for n in flown}, flown)
            key = frozenset(members)
            if measured > 0:
                coalitions[key] = coalitions.get(key, 1.0) * measured / estimated


def balanced_bound_s(areas_m2: Mapping[str, float], seconds: Mapping[str, float]) -> float:
    """T* = A / Σᵢ (areaᵢ / timeᵢ): the makespan if every vehicle kept its own effective
    rate and all finished together."""
    total = sum(areas_m2.values())
    rate = sum(areas_m2[n] / seconds[n] for n in areas_m2 if seconds[n] > 0)
    return total / rate if rate > 0 else 0.0


def division_agreement(area: Polygon | MultiPolygon, config: FleetConfig,
                       names: Sequence[str], dropped: Sequence[str], division: Division,
                       planned: Mapping[str, float]) -> AreaAgreement:
    """The division as the :class:`AreaAgreement` the rest of the fleet layer reads."""
    task = AreaSurveyTask(area)
    # The pieces tile the area up to the micrometre grid their cuts are snapped to.
    total = sum(p.area for p in division.pieces.values()) or area.area
    shares = {n: division.pieces[n].area / total for n in division.pieces}
    vehicles = [config.vehicle(n) for n in names]
    capability = capability_shares([(v.cruise_speed_m_s, swath_for(config, v), v.endurance_s)
                                    for v in vehicles])
    # The time-balanced share each vehicle would get if all kept their effective rates.
    rates = {n: division.pieces[n].area / planned[n] for n in planned if planned[n] > 0}
    rate_sum = sum(rates.values()) or 1.0
    return AreaAgreement(
        outcome=division.outcome, steps=division.steps, wall_time_s=division.wall_time_s,
        messages=division.messages, wire_bytes=division.wire_bytes, names=tuple(names),
        dropped=tuple(dropped), claims={}, sub_areas=dict(division.pieces), shares=shares,
        repaired_shares=dict(shares),
        predicted_shares={n: rates.get(n, 0.0) / rate_sum for n in names},
        capability_shares={n: float(c) for n, c in zip(names, capability, strict=True)},
        discount_factors={v.name: discount_factor(v) for v in vehicles},
        dim_total_m2=total, global_coverage_m2=sum(p.area for p in division.pieces.values()),
        global_coverage_repaired_m2=sum(p.area for p in division.pieces.values()), task=task)


_MISSIONS: dict[tuple[object, ...], SurveyMission] = {}
"""Missions planned while calibrating, reused by :func:`plan_missions` (same inputs)."""


class PlannedAhead:
    """Missions started on a :class:`ForkPool`'s workers while the bargains go on: the
    division's ``on_piece`` (:data:`negotiation.division.recursive.PieceSettled`) hands
    each piece over as soon as it is settled, and :func:`_planned_times` collects the
    missions. A 100-vehicle division bargains on one core for seconds while the other
    idles; its hundred plans then waited for the last cut."""

    def __init__(self, config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                 pool: ForkPool) -> None:
        self._config, self._survey, self._starts, self._pool = config, survey, starts, pool
        self._pending: dict[tuple[object, ...], Callable[[], SurveyMission]] = {}

    def __call__(self, name: str, piece: Polygon | MultiPolygon) -> None:
        key = _mission_key(self._config, self._survey, name, self._starts[name], piece)
        if key not in _MISSIONS and key not in self._pending:
            # The key ends with the piece's WKB: what a worker rebuilds it from.
            self._pending[key] = self._pool.submit((name, key[-1]))

    def started(self, key: tuple[object, ...]) -> bool:
        return key in self._pending

    @property
    def waiting(self) -> bool:
        """Whether some mission started was never collected (a division that failed)."""
        return bool(self._pending)

    def collect(self, key: tuple[object, ...]) -> SurveyMission:
        """The mission :meth:`started` for ``key`` (waits for it; raises what its
        planning raised)."""
        return self._pending.pop(key)()


def _planned_times(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                   division: Division, pool: ForkPool | None = None,
                   ahead: PlannedAhead | None = None) -> dict[str, float]:
    """Each piece's planned flight time (seconds), by vehicle; a piece the planner cannot
    fly raises :class:`PlanningError` (:func:`_planned_missions`)."""
    missions = _planned_missions(config, survey, starts, division.pieces, pool, ahead)
    return {n: missions[n].estimates.flight_time_s for n in division.pieces}


def _planned_missions(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                      pieces: Mapping[str, Polygon | MultiPolygon],
                      pool: ForkPool | None = None, ahead: PlannedAhead | None = None, *,
                      skip_unflyable: bool = False) -> dict[str, SurveyMission]:
    """Each piece's mission, by vehicle (those planned before from the cache). ``pool``:
    plans the missions not planned yet on every core (the same missions: the pool's
    workers run :func:`plan_vehicle_mission` on the same inputs); ``ahead``: those
    already started while the division went on. A piece the planner cannot fly raises
    :class:`PlanningError`, or with ``skip_unflyable`` is left out."""
    keys = {n: _mission_key(config, survey, n, starts[n], p) for n, p in pieces.items()}
    missions = {n: _MISSIONS[k] for n, k in keys.items() if k in _MISSIONS}
    missing = [n for n in keys if n not in missions]
    pending: dict[str, Callable[[], SurveyMission]] = {}
    if pool is not None and pool.forked:
        for n in missing:
            pending[n] = (functools.partial(ahead.collect, keys[n])
                          if ahead is not None and ahead.started(keys[n])
                          else pool.submit((n, keys[n][-1])))
    for n in missing:
        try:
            mission = (pending[n]() if n in pending else
                       plan_vehicle_mission(config, survey, config.vehicle(n), pieces[n],
                                            starts[n]))
        except ValueError:  # PlanningError, or what the planner raised before it
            if not skip_unflyable:
                raise
            continue
        _remember(keys[n], mission)
        missions[n] = mission
    return missions


def _mission_key(config: FleetConfig, survey: Survey, name: str, start: GeoPoint,
                 area_m: Polygon | MultiPolygon) -> tuple[object, ...]:
    return (id(config), id(survey), name, start, shapely.to_wkb(area_m))


def _remember(key: tuple[object, ...], mission: SurveyMission) -> None:
    if len(_MISSIONS) > 1024:
        _MISSIONS.clear()
    _MISSIONS[key] = mission


def _planned_mission(config: FleetConfig, survey: Survey, vehicle: VehicleConfig,
                     area_m: Polygon | MultiPolygon, start: GeoPoint) -> SurveyMission:
    key = _mission_key(config, survey, vehicle.name, start, area_m)
    mission = _MISSIONS.get(key)
    if mission is None:
        mission = plan_vehicle_mission(config, survey, vehicle, area_m, start)
        _remember(key, mission)
    return mission


def agreement_missions(config: FleetConfig, survey: Survey, agreement: AreaAgreement,
                       starts: Mapping[str, GeoPoint]) -> dict[str, SurveyMission]:
    """The mission of every vehicle that got a sub-area, by name (those planned while
    negotiating are reused)."""
    return {name: _planned_mission(config, survey, config.vehicle(name), sub_area,
                                   starts[name])
            for name, sub_area in agreement.sub_areas.items()
            if not sub_area.is_empty and sub_area.area > 0}


def _plan_task(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
               task: tuple[str, bytes]) -> SurveyMission:
    """One mission for a :class:`ForkPool` worker: (vehicle name, its piece as WKB)."""
    name, wkb = task
    piece = shapely.from_wkb(wkb)
    assert isinstance(piece, Polygon | MultiPolygon), piece.geom_type
    return plan_vehicle_mission(config, survey, config.vehicle(name), piece, starts[name])


def plan_missions(config: FleetConfig, survey: Survey, agreement: AreaAgreement,
                  starts: Mapping[str, GeoPoint],
                  missions: Mapping[str, SurveyMission] | None = None) -> FleetPlan:
    """A lawnmower mission for every vehicle that got a sub-area (``missions``: the
    :func:`agreement_missions` of this agreement, already planned, e.g. by
    :class:`fleet.planning_worker.PlanningWorker`)."""
    if missions is None:
        missions = agreement_missions(config, survey, agreement, starts)
    plan = FleetPlan(survey, agreement)
    for name, mission in missions.items():
        sub_area = agreement.sub_areas[name]
        vehicle = config.vehicle(name)
        start = starts[name]
        if mission.estimates.flight_time_s > vehicle.endurance_s:
            raise PlanningError(
                f"vehicle {name!r} needs {mission.estimates.flight_time_s:.0f} s to fly its "
                f"part, more than its endurance of {vehicle.endurance_s:.0f} s; add vehicles "
                "or raise its endurance_s")
        plan.vehicles[name] = VehiclePlan(
            name=name, start=start, sub_area_m=sub_area,
            sub_area_geo=survey.frame.geometry_to_geodetic(sub_area), mission=mission,
            path_geo=tuple(survey.frame.points_to_geodetic(mission.waypoints_m)),
            share=agreement.repaired_shares.get(name, 0.0),
            predicted_share=agreement.predicted_shares.get(name, 0.0),
            capability_share=agreement.capability_shares.get(name, 0.0),
            fence_geo=fence_for(survey, vehicle, start, mission),
        )
    return plan


FENCE_MARGIN_M = 20.0
"""How far outside its planned path and its turnaround room a vehicle's fence lies at
least (a wing: its turn radius if larger; what it may drift in a gust or a late turn)."""


def fence_for(survey: Survey, vehicle: VehicleConfig, start: GeoPoint,
              mission: SurveyMission) -> GeoPolygon | None:
    """The survey's outer limit as ``vehicle``'s geofence (see
    :mod:`missions.outer_limit`), for a vehicle given turnaround room; None otherwise."""
    if vehicle.turnaround_m <= 0:
        return None
    start_m = survey.frame.point_to_local(start)
    path = [(float(start_m[0]), float(start_m[1]))] + [
        (float(x), float(y)) for x, y in mission.waypoints_m]
    try:
        limit = outer_limit_m(survey.area_m, vehicle.turnaround_m, path,
                              margin_m=max(FENCE_MARGIN_M, vehicle.min_turn_radius_m),
                              keep_out_m=survey.no_fly_m.get(vehicle.name, ()))
    except ValueError as exc:
        raise PlanningError(f"vehicle {vehicle.name!r}: {exc}") from None
    (fence,) = survey.frame.geometry_to_geodetic(limit)
    return fence


def plan_vehicle_mission(config: FleetConfig, survey: Survey, vehicle: VehicleConfig,
                         area_m: Polygon | MultiPolygon, start: GeoPoint) -> SurveyMission:
    """One vehicle's lawnmower over ``area_m`` (local metres), starting from ``start``."""
    spacing: SwathSpacing | CameraSpacing = spacing_for(vehicle)
    altitude = altitude_for(config, vehicle)

    def plan(spacing: SwathSpacing | CameraSpacing, turnaround_m: float,
             sweep_angle_deg: float | None = config.survey.sweep_angle_deg) -> SurveyMission:
        return plan_survey(
            area_m, spacing, survey.frame.point_to_local(start), survey.frame,
            altitude_m=altitude, speed_m_s=vehicle.cruise_speed_m_s,
            min_turn_radius_m=vehicle.min_turn_radius_m,
            sweep_angle_deg=sweep_angle_deg, turnaround_m=turnaround_m,
            end=MissionEnd(config.end_for(vehicle)), max_items=vehicle.max_items,
            flight_model=flight_model_for(vehicle), approach_m=vehicle.approach_m,
            land_start=vehicle.land_start,
            keep_out_m=shapely.union_all(list(zones)) if zones else None,
            transit_area_m=transit_area,
            way_out_area_m=way_out_area,
        )

    def plan_any_width(turnaround_m: float) -> SurveyMission:
        try:
            return plan(spacing, turnaround_m)
        except SwathWiderThanAreaError:
            # A negotiated strip (or a renegotiated remainder) narrower than the sensor's
            # swath is still covered by passes spaced at its width: one pass suffices.
            resolved = spacing.resolve(altitude)
            width = max(narrowest_width_m(p) for p in polygons_of(area_m)) * 0.999
            # Along its long axis: one pass (across it, passes as close as its
            # narrowest width would be many).
            along = (config.survey.sweep_angle_deg if config.survey.sweep_angle_deg is not None
                     else math.degrees(Piece(area_m).long_axis_rad))
            return plan(SwathSpacing(width, trigger_distance_m=resolved.trigger_distance_m),
                        turnaround_m, along)

    zones = survey.no_fly_m.get(vehicle.name, ())
    # A multirotor's way in, between cells and home runs over the whole survey (other
    # vehicles' pieces included), round its bends, never through its own zones. A fixed
    # wing's transits between cells stay in its piece where they can: its run-ins and
    # turns are laid against the piece, and over the survey its chosen pattern covered
    # 99.0 % instead of 100 % on bench_flight's L-shaped field. Its way out and home run
    # over the survey and its turnaround room round it (its outer limit, the fence):
    # straight to its piece, a wing's way home crossed a bay of a U-shaped survey
    # (bench_division's U-20, 42.8 m outside the limit); kept inside the survey itself,
    # a start beside a strip went in and along it, and its landing approach had a last
    # leg of 35 m to line up on (40 s more).
    survey_transits = transit_area_for(survey, vehicle.name)
    wing = vehicle.min_turn_radius_m > 0
    transit_area = None if wing else survey_transits
    way_out_area = None
    if wing:
        room = turn_space_m(survey_transits, vehicle.turnaround_m,
                            shapely.union_all(list(zones)) if zones else None)
        way_out_area = room if isinstance(room, Polygon | MultiPolygon) else survey_transits
    try:
        mission = plan_any_width(vehicle.turnaround_m)
        if vehicle.turnaround_m > 0 and _into_zones_m(mission, zones) > 0:
            # Overshoot legs leave the sub-area and may reach the vehicle's own no-fly
            # zone (which is not a hole of its strip): turn inside instead.
            mission = plan_any_width(0.0)
    except ValueError as exc:
        raise PlanningError(f"vehicle {vehicle.name!r}: {exc}") from None
    inside = _into_zones_m(mission, zones)
    if inside > 0:
        raise PlanningError(
            f"vehicle {vehicle.name!r}: its path would fly {inside:.0f} m inside its own no-fly "
            "zone (the leg from its start to its sub-area crosses it); move its start")
    return mission


def _into_zones_m(mission: SurveyMission, zones: Sequence[BaseGeometry]) -> float:
    """Metres of the mission's waypoint path inside any of ``zones`` (0 when none)."""
    if not zones or len(mission.waypoints_m) < 2:
        return 0.0
    path = LineString(mission.waypoints_m)
    return sum(path.intersection(z).length for z in zones)


def write_plan_files(config: FleetConfig, plan: FleetPlan, folder: Path) -> list[Path]:
    """Each vehicle's ``NAME.plan`` and ``NAME.waypoints`` and ``partition.geojson``."""
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    shapes = []
    for name, vp in plan.vehicles.items():
        v = config.vehicle(name)
        items = vp.mission.items
        firmware = _FIRMWARE_TYPE[v.autopilot]
        mav_type = _MAV_TYPE_FIXED_WING if v.min_turn_radius_m > 0 else _MAV_TYPE_QUADROTOR
        plan_path = folder / f"{name}.plan"
        write_qgc_plan(plan_path, items, vp.start, capacity_items=v.max_items,
                       firmware_type=firmware, vehicle_type=mav_type,
                       cruise_speed_m_s=v.cruise_speed_m_s, hover_speed_m_s=v.cruise_speed_m_s,
                       fence_polygons=[vp.fence_geo] if vp.fence_geo is not None else [])
        wp_path = folder / f"{name}.waypoints"
        write_waypoints(wp_path, items, vp.start, capacity_items=v.max_items)
        written += [plan_path, wp_path]
        shapes.append(VehicleShapes(
            vehicle=name, areas=tuple(vp.sub_area_geo), path=vp.path_geo,
            properties={
                "share": round(vp.share, 6), "predicted_share": round(vp.predicted_share, 6),
                "capability_share": round(vp.capability_share, 6),
                "path_length_m": round(vp.mission.estimates.path_length_m, 1),
                "flight_time_s": round(vp.mission.estimates.flight_time_s, 1),
                "items": len(items),
            }))
    partition = folder / "partition.geojson"
    write_geojson(partition, shapes)
    written.append(partition)
    return written


def plan_summary(plan: FleetPlan, dropped: Sequence[str] = ()) -> dict[str, object]:
    """The plan as plain values (the CLI's ``--json`` and the recording's summary)."""
    a = plan.agreement
    return {
        "outcome": a.outcome.value,
        "steps": a.steps,
        "negotiation_wall_time_s": round(a.wall_time_s, 4),
        "G_over_dim_T": round(a.coverage_ratio, 6),
        "G_repaired_over_dim_T": round(a.global_coverage_repaired_m2 / a.dim_total_m2, 9),
        "dropped": sorted(set(a.dropped) | set(dropped)),
        "makespan_s": round(plan.makespan_s(), 1),
        "vehicles": [
            {
                "name": name,
                "share": round(vp.share, 6),
                "predicted_share": round(vp.predicted_share, 6),
                "capability_share": round(vp.capability_share, 6),
                "area_m2": round(vp.sub_area_m.area, 1),
                "items": len(vp.mission.items),
                "passes": vp.mission.estimates.passes,
                "path_length_m": round(vp.mission.estimates.path_length_m, 1),
                "flight_time_s": round(vp.mission.estimates.flight_time_s, 1),
                "covered_fraction": round(vp.mission.estimates.covered_fraction, 6),
            }
            for name, vp in plan.vehicles.items()
        ],
    }


def whole_area_agreement(survey: Survey, name: str) -> AreaAgreement:
    """The agreement when one vehicle is left: it takes the whole area (nothing to
    negotiate; outcome ``ok``)."""
    task = AreaSurveyTask(survey.area_m)
    return AreaAgreement(
        outcome=Outcome.OK, steps=0, wall_time_s=0.0, messages=0, wire_bytes=0,
        names=(name,), dropped=(), claims={name: (0.0, 1.0)}, sub_areas={name: survey.area_m},
        shares={name: 1.0}, repaired_shares={name: 1.0}, predicted_shares={name: 1.0},
        capability_shares={name: 1.0}, discount_factors={name: 1.0},
        dim_total_m2=task.dim_total, global_coverage_m2=task.dim_total,
        global_coverage_repaired_m2=task.dim_total, task=task)
