"""``read_run``: a recorded run read back from its .rrd file into a typed summary.

>>> import tempfile, pathlib
>>> from fleet.recording import Recorder
>>> path = pathlib.Path(tempfile.mkdtemp()) / "plan.rrd"
>>> with Recorder(path) as recorder:
...     recorder.log_run_info("plan", "demo", [{"name": "a"}, {"name": "b"}], 3, "ground")
...     recorder.log_agreement({"a": 0.4, "b": 0.6}, {"a": 0.41, "b": 0.59},
...                            {"a": 0.4, "b": 0.6}, steps=12, outcome="agreed")
>>> review = read_run(path)
>>> review.vehicle_names, review.negotiation.agreements[-1].shares
(['a', 'b'], {'a': 0.4, 'b': 0.6})
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import fleet.recording.schema as schema
from fleet.recording.errors import RecordingError
from fleet.recording.plan_vs_flown import FlownTrack, PlanVsFlown, compare
from fleet.recording.rrd_reader import EntityRows, RecordingContents, load_recording, one

FAULT_LEVELS = ("WARN", "ERROR", "CRITICAL")
_EARTH_RADIUS_M = 6_371_008.8


@dataclass(frozen=True)
class AgreementReview:
    """One negotiation round's result."""

    round_index: int
    outcome: str
    steps: int
    shares: dict[str, float]
    predicted: dict[str, float]
    capability_shares: dict[str, float]
    t_s: float | None


@dataclass(frozen=True)
class RoundReview:
    """One negotiation round (the first, or a renegotiation after a vehicle was lost).

    ``final_claimed_shares`` are each agent's last claim in this round (fractions of this
    round's dim(T), so they sum to about 1 less the uncovered part); the agreed shares,
    after the repair that makes the pieces tile the area, are in ``agreement``.
    """

    round_index: int
    first_step: int
    last_step: int
    first_t_s: float | None
    last_t_s: float | None
    messages_count: int
    final_claimed_shares: dict[str, float]
    final_predicted_shares: dict[str, float]
    agreement: AgreementReview | None

    @property
    def claimed_sum(self) -> float:
        return float(sum(self.final_claimed_shares.values()))


@dataclass(frozen=True)
class NegotiationReview:
    """The negotiation timeline: messages, the rounds, and the last round's figures.

    ``final_claimed_shares`` and ``final_predicted_shares`` are the last round's (a
    renegotiation's shares are of what was left, so rounds are never mixed); every
    round's are in ``rounds``.
    """

    messages_count: int
    last_step: int | None
    message_kinds: dict[str, int]
    final_claimed_shares: dict[str, float]
    final_predicted_shares: dict[str, float]
    final_G_over_dim_T: float | None
    final_overlap_fraction: float | None
    final_uncovered_fraction: float | None
    agreements: list[AgreementReview]
    rounds: list[RoundReview] = field(default_factory=list)

    @property
    def final_agreement(self) -> AgreementReview | None:
        return self.agreements[-1] if self.agreements else None

    @property
    def time_span_s(self) -> tuple[float, float] | None:
        """(first, last) run time of any negotiation step, if the steps carry run times."""
        spans = [(r.first_t_s, r.last_t_s) for r in self.rounds
                 if r.first_t_s is not None and r.last_t_s is not None]
        if not spans:
            return None
        return min(s[0] for s in spans), max(s[1] for s in spans)


@dataclass(frozen=True)
class MissionReview:
    """A vehicle's latest mission (``versions`` > 1 after a renegotiation)."""

    items_count: int
    waypoints_count: int
    path_length_m: float
    flight_time_s: float
    t_s: float | None
    versions: int


@dataclass(frozen=True)
class UploadReview:
    """How a vehicle's latest upload ended; ``verified`` is None if no result was logged."""

    verified: bool | None
    attempts: int | None
    error: str | None
    t_s: float | None
    progress_samples: int
    final_progress_fraction: float | None


@dataclass(frozen=True)
class FlightReview:
    """What a vehicle's telemetry shows."""

    samples: int
    first_t_s: float | None
    last_t_s: float | None
    track_points: int
    flown_distance_m: float
    max_altitude_m: float | None
    min_battery_percent: float | None
    last_current_item: int | None


@dataclass(frozen=True)
class EventReview:
    t_s: float | None
    level: str
    text: str


@dataclass(frozen=True)
class RunReview:
    """Everything ``fleet review`` reports about one recorded run."""

    path: str
    recording_id: str
    complete: bool  # closed cleanly (False for a crashed run's .rrd.part)
    kind: str
    fleet_name: str
    mode: str
    seed: int | None
    vehicles: list[dict[str, Any]]
    has_area: bool
    no_fly_zones: dict[str, int]
    sub_areas: list[str]
    negotiation: NegotiationReview
    missions: dict[str, MissionReview]
    uploads: dict[str, UploadReview]
    flights: dict[str, FlightReview]
    covered_fraction: float | None
    events: list[EventReview]
    summary: dict[str, Any] | None
    recording_busy_s: float | None
    recording_wall_s: float | None
    has_blueprint: bool
    blueprint_views: list[tuple[str, str]]
    timelines: list[str]
    entity_paths: list[str] = field(repr=False)
    plan_vs_flown: PlanVsFlown | None = None
    area_rings_latlon: list[list[list[float]]] = field(default_factory=list, repr=False)

    @property
    def vehicle_names(self) -> list[str]:
        return [str(vehicle["name"]) for vehicle in self.vehicles]

    @property
    def faults(self) -> list[EventReview]:
        """Events at WARN or above: faults, lost vehicles, failed uploads, ..."""
        return [event for event in self.events if event.level in FAULT_LEVELS]

    @property
    def recording_overhead_fraction(self) -> float | None:
        """Time spent recording over the recorder's lifetime (the run's wall time)."""
        if not self.recording_busy_s or not self.recording_wall_s:
            return None
        return self.recording_busy_s / self.recording_wall_s

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("entity_paths")
        data.pop("area_rings_latlon")
        data["plan_vs_flown"] = None if self.plan_vs_flown is None \
            else self.plan_vs_flown.to_dict()
        data["faults_count"] = len(self.faults)
        data["recording_overhead_fraction"] = self.recording_overhead_fraction
        return data

    def to_json(self, indent: int | None = 2) -> str:
        """The review as JSON (what ``fleet review --json`` prints)."""
        return json.dumps(self.to_dict(), indent=indent, sort_keys=True)


def _float(value: Any) -> float | None:
    return None if value is None else float(value)


def _scalar_values(rows: EntityRows | None) -> list[float]:
    return [] if rows is None else rows.series()[1].tolist()


def _last_scalar(rows: EntityRows | None) -> float | None:
    values = _scalar_values(rows)
    return values[-1] if values else None


def _name_of(rows: EntityRows, depth: int) -> str:
    return schema.split_entity_path(rows.path)[depth]


def _run_info(contents: RecordingContents) -> dict[str, Any]:
    rows = contents.entity(schema.RUN_INFO)
    row = rows.latest_static() if rows else None
    if one(row, "info_json") is None:
        raise RecordingError(f"{contents.path}: a Rerun file, but not a fleet-bridge run "
                             f"recording (no {schema.RUN_INFO}); record runs with "
                             "fleet.recording.Recorder")
    info = json.loads(one(row, "info_json"))
    if info.get("format_version", 0) > schema.FORMAT_VERSION:
        raise RecordingError(f"{contents.path}: recorded in format "
                             f"{info['format_version']}, newer than this reader "
                             f"({schema.FORMAT_VERSION}); update fleet-bridge")
    return info


def _last_in(series: dict[str, tuple[np.ndarray, np.ndarray]], low: float, high: float
             ) -> dict[str, float]:
    """Each name's last value at a step in [low, high]."""
    last: dict[str, float] = {}
    for name, (steps, values) in series.items():
        inside = np.flatnonzero((steps >= low) & (steps <= high))
        if len(inside):
            last[name] = float(values[inside[-1]])
    return last


def _rounds(messages: list[dict[str, Any]], agreements: list[tuple[int, AgreementReview]],
            claimed: dict[str, tuple[np.ndarray, np.ndarray]],
            predicted: dict[str, tuple[np.ndarray, np.ndarray]]) -> list[RoundReview]:
    """Split the step timeline at each agreement's step: round k is the steps after
    agreement k-1 up to agreement k (and an unfinished round after the last one)."""
    bounds: list[tuple[float, float, AgreementReview | None]] = []
    low = -np.inf
    agreement: AgreementReview | None  # the unfinished round after the last has none
    for step, agreement in agreements:
        bounds.append((low, step, agreement))
        low = step + 0.5
    last_message = max((row[schema.TIMELINE_STEP] for row in messages), default=None)
    if last_message is not None and last_message >= low:
        bounds.append((low, np.inf, None))
    rounds = []
    for index, (low, high, agreement) in enumerate(bounds):
        inside = [row for row in messages if low <= row[schema.TIMELINE_STEP] <= high]
        steps = [row[schema.TIMELINE_STEP] for row in inside]
        times = [t for row in inside if (t := row.get(schema.TIMELINE_TIME)) is not None]
        rounds.append(RoundReview(
            round_index=agreement.round_index if agreement else index,
            first_step=int(min(steps)) if steps else int(max(low, 0)),
            last_step=int(max(steps)) if steps else int(max(low, 0)),
            first_t_s=min(times) if times else None, last_t_s=max(times) if times else None,
            messages_count=len(inside), final_claimed_shares=_last_in(claimed, low, high),
            final_predicted_shares=_last_in(predicted, low, high), agreement=agreement))
    return rounds


def _negotiation(contents: RecordingContents) -> NegotiationReview:
    messages = contents.entity(schema.NEG_MESSAGES)
    kinds = Counter(messages.values("message_kind")) if messages else Counter()
    message_rows = [row for row in messages.temporal
                    if row.get(schema.TIMELINE_STEP) is not None] if messages else []
    steps = [row[schema.TIMELINE_STEP] for row in message_rows]
    claimed = {_name_of(rows, 2): rows.series(timeline=schema.TIMELINE_STEP)
               for rows in contents.under("/negotiation/claimed_share")}
    predicted = {_name_of(rows, 2): rows.series(timeline=schema.TIMELINE_STEP)
                 for rows in contents.under("/negotiation/predicted_share")}
    agreements: list[tuple[int, AgreementReview]] = []
    agreement_rows = contents.entity(schema.NEG_AGREEMENT)
    for row in agreement_rows.temporal if agreement_rows else []:
        data = json.loads(one(row, "agreement_json"))
        agreements.append((int(row.get(schema.TIMELINE_STEP) or 0), AgreementReview(
            round_index=int(data["round"]), outcome=str(data["outcome"]),
            steps=int(data["steps"]), shares=data["shares"], predicted=data["predicted"],
            capability_shares=data["capability_shares"], t_s=row.get(schema.TIMELINE_TIME))))
    agreements.sort(key=lambda pair: pair[1].round_index)
    rounds = _rounds(message_rows, agreements, claimed, predicted)
    last_round = rounds[-1] if rounds else None
    return NegotiationReview(
        messages_count=len(steps), last_step=max(steps) if steps else None,
        message_kinds=dict(sorted(kinds.items())),
        final_claimed_shares=last_round.final_claimed_shares if last_round else {},
        final_predicted_shares=last_round.final_predicted_shares if last_round else {},
        final_G_over_dim_T=_last_scalar(contents.entity(schema.NEG_G_OVER_DIM_T)),
        final_overlap_fraction=_last_scalar(contents.entity(schema.NEG_OVERLAP)),
        final_uncovered_fraction=_last_scalar(contents.entity(schema.NEG_UNCOVERED)),
        agreements=[agreement for _step, agreement in agreements], rounds=rounds)


def _missions(contents: RecordingContents) -> dict[str, MissionReview]:
    missions: dict[str, MissionReview] = {}
    for rows in contents.under("/missions"):
        row = rows.latest()
        if row is None or one(row, "items_count") is None:
            continue
        missions[_name_of(rows, 1)] = MissionReview(
            items_count=int(one(row, "items_count")),
            waypoints_count=int(one(row, "waypoints_count")),
            path_length_m=float(one(row, "path_length_m")),
            flight_time_s=float(one(row, "flight_time_s")),
            t_s=row.get(schema.TIMELINE_TIME), versions=len(rows.temporal))
    return missions


def _uploads(contents: RecordingContents) -> dict[str, UploadReview]:
    progress = {_name_of(rows, 2): _scalar_values(rows)
                for rows in contents.under("/upload/progress_fraction")}
    results = {_name_of(rows, 2): rows.latest() for rows in contents.under("/upload/result")}
    uploads: dict[str, UploadReview] = {}
    for vehicle in sorted(set(progress) | set(results)):
        row = results.get(vehicle) or {}
        values = progress.get(vehicle, [])
        verified, attempts = one(row, "verified"), one(row, "attempts")
        uploads[vehicle] = UploadReview(
            verified=None if verified is None else bool(verified),
            attempts=None if attempts is None else int(attempts),
            error=one(row, "error") or None, t_s=row.get(schema.TIMELINE_TIME),
            progress_samples=len(values), final_progress_fraction=values[-1] if values else None)
    return uploads


def _haversine_m(points: list[list[float]]) -> float:
    """Length of the polyline through (lat, lon) points on a sphere of the Earth's mean
    radius (within 0.5 % of the WGS84 ellipsoid at survey scales)."""
    if len(points) < 2:
        return 0.0
    lat, lon = np.radians(np.asarray(points, dtype=np.float64)).T
    a = np.sin(np.diff(lat) / 2) ** 2 + \
        np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(np.diff(lon) / 2) ** 2
    return float(np.sum(2 * _EARTH_RADIUS_M * np.arcsin(np.minimum(1.0, np.sqrt(a)))))


def _flown_track(contents: RecordingContents, vehicle_part: str) -> list[list[float]]:
    """The vehicle's whole track: the latest row of each segment, joined in order."""
    track: list[list[float]] = []
    for rows in contents.under(f"/map/track/{vehicle_part}"):
        segment = one(rows.latest(), schema.COL_LINE_STRINGS)
        if not segment:
            continue
        # Segments share their joining point; keep it once.
        track.extend(segment[1:] if track and segment and track[-1] == segment[0] else segment)
    return track


def _flights(contents: RecordingContents) -> dict[str, FlightReview]:
    flights: dict[str, FlightReview] = {}
    for rows in contents.under(f"{schema.TELEMETRY}/{schema.ALTITUDE_M}"):
        times, altitudes = rows.series()
        if not len(times):
            continue
        vehicle = _name_of(rows, 2)
        part = rows.path.rsplit("/", 1)[-1]  # still escaped, as in every other path
        battery = _scalar_values(contents.entity(
            f"{schema.TELEMETRY}/{schema.BATTERY_PERCENT}/{part}"))
        item = _last_scalar(contents.entity(f"{schema.TELEMETRY}/{schema.CURRENT_ITEM}/{part}"))
        track = _flown_track(contents, part)
        flights[vehicle] = FlightReview(
            samples=len(times), first_t_s=float(times[0]), last_t_s=float(times[-1]),
            track_points=len(track), flown_distance_m=_haversine_m(track),
            max_altitude_m=float(altitudes.max()),
            min_battery_percent=min(battery) if battery else None,
            last_current_item=None if item is None else int(item))
    return flights


def _line_strings(rows: EntityRows | None) -> list[np.ndarray]:
    row = rows.latest() if rows else None
    return [np.asarray(ring, dtype=np.float64) for ring in
            (row is not None and one(row, schema.COL_LINE_STRINGS, None)
             and row[schema.COL_LINE_STRINGS]) or []]


def _plan_vs_flown(contents: RecordingContents, info: dict[str, Any],
                   missions: dict[str, MissionReview]) -> PlanVsFlown | None:
    """What the recording says (written on close), else computed from what it holds
    (a run killed before it closed its recording)."""
    stored = contents.entity(schema.PLAN_VS_FLOWN)
    stored_row = stored.latest_static() if stored else None
    if one(stored_row, "plan_vs_flown_json") is not None:
        return PlanVsFlown.from_dict(json.loads(one(stored_row, "plan_vs_flown_json")))
    flown: dict[str, FlownTrack] = {}
    for rows in contents.under("/map/position"):
        times, latlon = rows.positions()
        if not len(times):
            continue
        part = rows.path.rsplit("/", 1)[-1]
        quantities = []
        for quantity in (schema.ALTITUDE_M, schema.GROUND_SPEED_M_S):
            q_times, values = (contents.entity(f"{schema.TELEMETRY}/{quantity}/{part}")
                               or EntityRows("")).series()
            quantities.append(np.interp(times, q_times, values) if len(q_times)
                              else np.zeros_like(times))
        flown[_name_of(rows, 2)] = FlownTrack(times, latlon[:, 0], latlon[:, 1], *quantities)
    if not flown:
        return None
    planned: dict[str, list[np.ndarray]] = {}
    for rows in contents.under("/map/mission"):
        name = _name_of(rows, 2)
        stats = contents.entity(schema.mission_stats_path(name))
        altitude = float(one(stats.latest() if stats else None, "altitude_max_m", 0.0))
        planned[name] = [np.column_stack([np.asarray(line, dtype=np.float64),
                                          np.full(len(line), altitude)])
                         for row in rows.temporal
                         for line in (row.get(schema.COL_LINE_STRINGS) or [])]
    swath = {str(v["name"]): float(v["swath_m"]) for v in info.get("vehicles", [])
             if isinstance(v.get("swath_m"), int | float) and v["swath_m"] > 0}
    return compare(_line_strings(contents.entity(schema.MAP_AREA)),
                   _line_strings(contents.entity(schema.MAP_HOLES)), planned, flown,
                   {_name_of(rows, 2): [[np.asarray(ring, dtype=np.float64)
                                         for ring in row.get(schema.COL_LINE_STRINGS) or []]
                                        for row in rows.temporal]
                    for rows in contents.under("/map/sub_area")},
                   swath, {name: m.flight_time_s for name, m in missions.items()})


def _zones_count(row: dict[str, Any] | None) -> int:
    count = one(row, "zones_count")
    if count is not None:
        return int(count)
    return len((row or {}).get(schema.COL_LINE_STRINGS) or [])  # before zones were dashed


def _events(contents: RecordingContents) -> list[EventReview]:
    rows = contents.entity(schema.EVENTS)
    return [EventReview(t_s=row.get(schema.TIMELINE_TIME), level=str(one(row, schema.COL_LEVEL)),
                        text=schema.unstamped(str(one(row, schema.COL_TEXT, ""))))
            for row in (rows.temporal if rows else [])]


def read_run(path: str | Path) -> RunReview:
    """Read a recorded run back with Rerun's reader and summarise it.

    Raises :class:`~fleet.recording.RecordingError` (a ``ValueError``) with one line for a
    missing, empty, damaged or non-Rerun file, or a Rerun file that is not a fleet run.
    """
    file_path = Path(path)
    part_path = file_path.with_name(file_path.name + ".part")
    if not file_path.exists() and file_path.suffix == ".rrd" and part_path.is_file():
        # The run was killed before it could close its recording: read what it wrote.
        file_path = part_path
    contents = load_recording(file_path)
    info = _run_info(contents)
    missions = _missions(contents)
    summary_rows = contents.entity(schema.RUN_SUMMARY)
    summary_row = summary_rows.latest_static() if summary_rows else None
    recorder_rows = contents.entity(schema.RUN_RECORDER)
    recorder_row = recorder_rows.latest_static() if recorder_rows else None
    return RunReview(
        path=str(contents.path), recording_id=contents.recording_id,
        complete=recorder_row is not None and contents.has_footer,
        kind=str(info["kind"]), fleet_name=str(info["fleet_name"]), mode=str(info["mode"]),
        seed=info.get("seed"), vehicles=list(info.get("vehicles", [])),
        has_area=contents.entity(schema.MAP_AREA) is not None,
        no_fly_zones={_name_of(rows, 2): _zones_count(rows.latest_static())
                      for rows in contents.under("/map/no_fly")},
        sub_areas=[_name_of(rows, 2) for rows in contents.under("/map/sub_area")],
        negotiation=_negotiation(contents), missions=missions,
        uploads=_uploads(contents), flights=_flights(contents),
        covered_fraction=_last_scalar(contents.entity(schema.COVERED_FRACTION)),
        events=_events(contents),
        summary=json.loads(one(summary_row, "summary_json")) if summary_row else None,
        recording_busy_s=_float(one(recorder_row, "busy_s")),
        recording_wall_s=_float(one(recorder_row, "wall_s")),
        has_blueprint=bool(contents.blueprint_views),
        blueprint_views=contents.blueprint_views, timelines=sorted(contents.timelines),
        entity_paths=sorted(contents.entities),
        area_rings_latlon=[ring.tolist() for ring in
                           _line_strings(contents.entity(schema.MAP_AREA))],
        plan_vs_flown=_plan_vs_flown(contents, info, missions))
