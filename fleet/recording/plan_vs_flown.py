"""Planned against flown: what ``fleet review`` adds beyond the viewer.

Per vehicle: the cross-track error of its flown track against its planned path during the
survey phase (median and 95th percentile, metres), the predicted flight time against the
flown one, and the fraction of its own piece its track covered (the track at survey
altitude, buffered by half the swath, clipped to the piece). For the whole area: the gaps,
parts no vehicle covered, each with its area in m².

Inputs are plain latitude/longitude arrays (what the recorder holds and what an .rrd holds),
projected once into a local frame (:class:`missions.geodesy.LocalFrame`); footprints and
gaps come from :mod:`fleet.coverage`, the functions the run itself uses.

>>> import numpy as np
>>> lane = np.array([[40.0, -3.7, 30.0], [40.0, -3.69, 30.0]])  # ~850 m east along 40 N
>>> t = np.linspace(0.0, 85.0, 86)
>>> lat = np.full_like(t, 40.0 + 5.0 / 111_000)  # flown 5 m north of the lane
>>> flown = FlownTrack(t, lat, np.linspace(-3.7, -3.69, 86), np.full_like(t, 30.0),
...                    np.full_like(t, 10.0))
>>> result = compare([], [], {"a": [lane]}, {"a": flown}, {}, {"a": 20.0}, {"a": 90.0})
>>> round(result.vehicles["a"].cross_track_median_m, 1)
5.0
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TypeAlias

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from fleet.coverage import SURVEY_ALTITUDE_FRACTION, footprint, uncovered_parts
from missions.geodesy import GeoPoint, LocalFrame

# Above this relative altitude a vehicle counts as flying (for the flown flight time).
AIRBORNE_ALTITUDE_M = 1.0
# The survey phase starts when a vehicle comes this close to its first planned waypoint
# (or half its swath, if wider) and ends when it last leaves its last one.
WAYPOINT_REACHED_M = 10.0
# The cross-track figures are taken over at most this many survey samples per vehicle.
CROSS_TRACK_SAMPLES = 3000
# A vehicle whose telemetry speed, integrated, falls this far short of the distance it
# moved, flew on a faster clock than the recording's (a simulator's time scale).
_CLOCK_RATIO_NOTICE = 1.2

Rows: TypeAlias = Sequence[Sequence[float]] | np.ndarray
"""A ring or path: rows of (latitude_deg, longitude_deg[, altitude_m]), or such an array."""


@dataclass(frozen=True)
class FlownTrack:
    """One vehicle's telemetry samples (arrays of equal length, in time order)."""

    times_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    ground_speed_m_s: np.ndarray


@dataclass(frozen=True)
class VehicleComparison:
    """One vehicle's plan against its flight; None where the data does not say."""

    survey_samples: int
    cross_track_median_m: float | None
    cross_track_p95_m: float | None
    predicted_flight_time_s: float | None
    flown_flight_time_s: float | None  # airborne, on the recording's clock
    vehicle_clock_ratio: float | None  # > 1: the vehicle's clock ran faster (simulation)
    flown_flight_time_vehicle_s: float | None  # the flown time on the vehicle's clock
    piece_area_m2: float | None
    covered_fraction_of_piece: float | None


@dataclass(frozen=True)
class Gap:
    """A part of the area no flown track covered."""

    area_m2: float
    centroid_latlon: tuple[float, float]
    rings_latlon: list[list[tuple[float, float]]] = field(repr=False)


@dataclass(frozen=True)
class PlanVsFlown:
    vehicles: dict[str, VehicleComparison]
    gaps: list[Gap]
    area_m2: float | None

    @property
    def gaps_area_m2(self) -> float:
        return float(sum(gap.area_m2 for gap in self.gaps))

    def to_dict(self) -> dict:
        """Plain values (what ``--json`` prints and the recording stores)."""
        return {
            "vehicles": {name: vars(v) for name, v in self.vehicles.items()},
            "gaps": [{"area_m2": g.area_m2, "centroid_latlon": list(g.centroid_latlon),
                      "rings_latlon": [[list(p) for p in ring] for ring in g.rings_latlon]}
                     for g in self.gaps],
            "area_m2": self.area_m2, "gaps_area_m2": self.gaps_area_m2,
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> PlanVsFlown:
        return cls(
            vehicles={name: VehicleComparison(**values)
                      for name, values in data["vehicles"].items()},
            gaps=[Gap(float(g["area_m2"]), (float(g["centroid_latlon"][0]),
                                             float(g["centroid_latlon"][1])),
                      [[(float(p[0]), float(p[1])) for p in ring] for ring in g["rings_latlon"]])
                  for g in data["gaps"]],
            area_m2=data.get("area_m2"))


def _frame(rings: Sequence[np.ndarray]) -> LocalFrame | None:
    points = [GeoPoint(float(lat), float(lon)) for ring in rings for lat, lon in ring[:, :2]]
    return LocalFrame.for_points(points) if points else None


def _xy(frame: LocalFrame, latlon: np.ndarray) -> np.ndarray:
    x, y = frame.to_local(latlon[:, 0], latlon[:, 1])
    return np.column_stack([x, y])


def even_odd_polygon(frame: LocalFrame, rings_latlon: Sequence[np.ndarray]) -> BaseGeometry:
    """The region inside an odd number of ``rings`` (exteriors and holes in any order)."""
    region: BaseGeometry = Polygon()
    for ring in rings_latlon:
        if len(ring) >= 3:
            region = region.symmetric_difference(Polygon(_xy(frame, ring)).buffer(0))
    return region


def _to_rings(frame: LocalFrame, geometry: Polygon) -> list[list[tuple[float, float]]]:
    rings = []
    for ring in (geometry.exterior, *geometry.interiors):
        xs, ys = np.asarray(ring.coords).T
        lat, lon = frame.to_geodetic(xs, ys)
        rings.append([(float(a), float(b)) for a, b in zip(lat, lon, strict=True)])
    return rings


def _survey_phase(xy: np.ndarray, altitude_m: np.ndarray, planned_xy: np.ndarray,
                  survey_altitude_m: float, reach_m: float) -> np.ndarray:
    """Indices of the samples between reaching the first waypoint and leaving the last,
    at survey altitude (all samples at survey altitude if a waypoint was never reached)."""
    at_altitude = altitude_m >= SURVEY_ALTITUDE_FRACTION * survey_altitude_m
    near_first = np.flatnonzero(np.hypot(*(xy - planned_xy[0]).T) <= reach_m)
    near_last = np.flatnonzero(np.hypot(*(xy - planned_xy[-1]).T) <= reach_m)
    keep = at_altitude.copy()
    if len(near_first) and len(near_last) and near_last[-1] > near_first[0]:
        window = np.zeros_like(keep)
        window[near_first[0]:near_last[-1] + 1] = True
        keep &= window
    return np.flatnonzero(keep)


def _distances_to_paths(points_xy: np.ndarray, paths_xy: list[np.ndarray]) -> np.ndarray:
    """Each point's distance to the nearest segment of any path (an R-tree of segments:
    O(log n) per point, where a distance to the whole line is O(n))."""
    segments = [LineString(pair) for path in paths_xy
                for pair in zip(path[:-1], path[1:], strict=True) if not np.array_equal(*pair)]
    if not segments:
        segments = [shapely.points(path[0]) for path in paths_xy]
    tree = shapely.STRtree(segments)
    _, distances = tree.query_nearest(shapely.points(points_xy), return_distance=True,
                                      all_matches=False)
    return np.asarray(distances, dtype=np.float64)


def _flight_times(track: FlownTrack, xy: np.ndarray
                  ) -> tuple[float | None, float | None, float | None]:
    airborne = np.flatnonzero(track.altitude_m > AIRBORNE_ALTITUDE_M)
    if len(airborne) < 2:
        return None, None, None
    first, last = airborne[0], airborne[-1]
    flown_s = float(track.times_s[last] - track.times_s[first])
    steps = np.diff(track.times_s[first:last + 1])
    moved_m = float(np.sum(np.hypot(*np.diff(xy[first:last + 1], axis=0).T)))
    by_speed_m = float(np.sum(steps * track.ground_speed_m_s[first + 1:last + 1]))
    if by_speed_m <= 0.0 or moved_m <= 0.0:
        return flown_s, None, flown_s
    ratio = moved_m / by_speed_m
    return flown_s, ratio, flown_s * ratio if ratio > _CLOCK_RATIO_NOTICE else flown_s


def compare(area_rings_latlon: Sequence[Rows],
            hole_rings_latlon: Sequence[Rows],
            planned_latlon_alt: Mapping[str, Sequence[Rows]],
            flown: Mapping[str, FlownTrack],
            pieces_latlon: Mapping[str, Sequence[Sequence[Rows]]],
            swath_m: Mapping[str, float],
            predicted_flight_time_s: Mapping[str, float]) -> PlanVsFlown:
    """Compare each vehicle's plan with its flight.

    ``planned_latlon_alt[name]`` lists every version of the vehicle's planned path (after
    a renegotiation it flew parts of two), each rows of (lat, lon, altitude_m); its last
    version's altitude is the survey altitude. ``pieces_latlon[name]`` lists the rings of
    every piece it was given (its own piece is their union: a renegotiation adds one),
    ``area_rings_latlon`` and ``hole_rings_latlon`` those of the survey area.
    A vehicle without a swath gets no coverage figures, and gaps need the area and a swath.
    """
    area_rings = [np.asarray(r, dtype=np.float64) for r in area_rings_latlon]
    holes = [np.asarray(r, dtype=np.float64) for r in hole_rings_latlon]
    paths = {name: [np.asarray(p, dtype=np.float64) for p in versions if len(p) >= 2]
             for name, versions in planned_latlon_alt.items()}
    # The frame's centre from the area and the plans (a few hundred points); the tracks
    # only when there is nothing else (tens of thousands of points, one GeoPoint each).
    frame = _frame([*area_rings, *(p for versions in paths.values() for p in versions)]) or \
        _frame([np.column_stack([t.latitude_deg, t.longitude_deg])[::100]
                for t in flown.values() if len(t.times_s)])
    if frame is None:
        return PlanVsFlown({}, [], None)
    area = even_odd_polygon(frame, area_rings)
    for hole in holes:
        area = area.difference(Polygon(_xy(frame, hole)).buffer(0))
    vehicles: dict[str, VehicleComparison] = {}
    footprints: list[BaseGeometry] = []
    for name in sorted(set(paths) | set(flown)):
        track = flown.get(name)
        versions = paths.get(name, [])
        swath = swath_m.get(name)
        given = [even_odd_polygon(frame, [np.asarray(r, dtype=np.float64) for r in rings])
                 for rings in pieces_latlon.get(name, []) if len(rings)]
        piece = shapely.union_all(given) if given else None
        if piece is not None and area_rings:
            # A piece lies in the area; this also takes out the holes a drawing left out.
            piece = piece.intersection(area)
        xy = _xy(frame, np.column_stack([track.latitude_deg, track.longitude_deg])) \
            if track is not None and len(track.times_s) else np.empty((0, 2))
        median = p95 = None
        survey_count = 0
        covered = None
        flown_s = ratio = flown_vehicle_s = None
        if track is not None and len(xy) and versions:  # (xy is empty without a track)
            latest = versions[-1]
            survey_altitude = float(np.max(latest[:, 2])) if latest.shape[1] > 2 else 0.0
            # From the first plan's first waypoint to the last plan's last one.
            ends_xy = _xy(frame, np.vstack([versions[0][:1], latest[-1:]]))
            reach = max(WAYPOINT_REACHED_M, (swath or 0.0) / 2.0)
            survey = _survey_phase(xy, track.altitude_m, ends_xy, survey_altitude, reach)
            survey_count = len(survey)
            if survey_count:
                # At most CROSS_TRACK_SAMPLES, evenly spaced: the median and 95th percentile
                # of 20 minutes at 10 Hz do not need all 12 000 (close stays fast).
                picked = survey[np.unique(np.linspace(0, survey_count - 1, min(
                    survey_count, CROSS_TRACK_SAMPLES)).astype(int))]
                errors = _distances_to_paths(xy[picked], [_xy(frame, p) for p in versions])
                median, p95 = float(np.median(errors)), float(np.percentile(errors, 95))
            if swath:
                at_altitude = np.flatnonzero(
                    track.altitude_m >= SURVEY_ALTITUDE_FRACTION * survey_altitude)
                # Runs of samples at altitude, so a climb or landing leaves no bridge.
                own = [footprint([tuple(p) for p in xy[run]], swath)
                       for run in np.split(at_altitude,
                                           np.flatnonzero(np.diff(at_altitude) > 1) + 1)
                       if len(run)]
                own = [f for f in own if not f.is_empty]
                footprints.extend(own)
                if piece is not None and piece.area > 0:
                    swept = shapely.union_all(own) if own else Polygon()
                    covered = float(swept.intersection(piece).area / piece.area)
        if track is not None and len(xy):
            flown_s, ratio, flown_vehicle_s = _flight_times(track, xy)
        vehicles[name] = VehicleComparison(
            survey_samples=survey_count, cross_track_median_m=median, cross_track_p95_m=p95,
            predicted_flight_time_s=predicted_flight_time_s.get(name),
            flown_flight_time_s=flown_s, vehicle_clock_ratio=ratio,
            flown_flight_time_vehicle_s=flown_vehicle_s,
            piece_area_m2=None if piece is None else float(piece.area),
            covered_fraction_of_piece=covered)
    gaps: list[Gap] = []
    swaths = [s for s in swath_m.values() if s]
    if area_rings and swaths and flown:
        covered_all = shapely.union_all(footprints) if footprints else Polygon()
        parts = uncovered_parts(area, covered_all, min(swaths))
        for part in sorted(parts, key=lambda poly: poly.area, reverse=True):  # largest first
            lat, lon = frame.to_geodetic(part.centroid.x, part.centroid.y)
            gaps.append(Gap(float(part.area), (float(lat), float(lon)), _to_rings(frame, part)))
    return PlanVsFlown(vehicles, gaps, float(area.area) if area_rings else None)
