"""The plumbing of the :class:`~fleet.recording.Recorder`: opening the file, the lock,
the column buffers, the time spent, and the atomic close. The public ``log_*`` vocabulary
is in :mod:`fleet.recording.recorder`.
"""

from __future__ import annotations

import functools
import os
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any, Concatenate, ParamSpec, Self, TypeVar

import numpy as np
import rerun as rr
import shapely.errors

import fleet.recording.checks as checks
import fleet.recording.schema as schema
from fleet.recording.blueprint import build_blueprint
from fleet.recording.buffers import MessageBuffer, SeriesBuffer, TrackBuffer
from fleet.recording.errors import RecordingError
from fleet.recording.legend import legend_markdown, plan_vs_flown_markdown
from fleet.recording.plan_vs_flown import FlownTrack, compare

_P = ParamSpec("_P")
_R = TypeVar("_R")
_Core = TypeVar("_Core", bound="RecorderCore")

# Rows per entity collected before one send_columns call. Each send has a fixed cost of
# tens of microseconds; batching 256 rows brought a telemetry sample from ~24 us (64 rows)
# to ~10 us of the caller's time (python -m fleet.recording.overhead).
DEFAULT_BATCH_ROWS = 256
# At most this long between sends of the buffered rows, so that a run killed from outside
# (SIGKILL, power loss) leaves a .rrd.part holding everything up to about this long before.
FLUSH_INTERVAL_S = 1.0


def recording_call(
    method: Callable[Concatenate[_Core, _P], _R],
) -> Callable[Concatenate[_Core, _P], _R]:
    """Serialise the call, refuse it after close, and add its duration to the overhead."""

    @functools.wraps(method)
    def wrapper(self: _Core, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        start = time.perf_counter()
        with self._lock:
            if self._closed:
                raise RecordingError(f"{method.__name__}: the recording {self.path} is already "
                                     "closed; open a new Recorder for a new run")
            try:
                return method(self, *args, **kwargs)
            finally:
                self._calls += 1
                now = time.perf_counter()
                if now - self._sent_at > FLUSH_INTERVAL_S and not self._closed:
                    self._send_all()
                    self._sent_at = now
                self._busy_s += time.perf_counter() - start

    return wrapper


class _VehicleStreams:
    """One vehicle's telemetry buffers, looked up once per telemetry call, and its whole
    flight kept for the plan-against-flown comparison written on close."""

    def __init__(self, vehicle: str, color: tuple[int, int, int]) -> None:
        self.flight: tuple[list[float], ...] = ([], [], [], [], [])  # t, lat, lon, alt, speed
        self.altitude = SeriesBuffer(schema.telemetry_path(schema.ALTITUDE_M, vehicle),
                                     schema.TIMELINE_TIME, is_sequence=False)
        self.speed = SeriesBuffer(schema.telemetry_path(schema.GROUND_SPEED_M_S, vehicle),
                                  schema.TIMELINE_TIME, is_sequence=False)
        self.battery = SeriesBuffer(schema.telemetry_path(schema.BATTERY_PERCENT, vehicle),
                                    schema.TIMELINE_TIME, is_sequence=False)
        self.item = SeriesBuffer(schema.telemetry_path(schema.CURRENT_ITEM, vehicle),
                                 schema.TIMELINE_TIME, is_sequence=False)
        self.track = TrackBuffer(vehicle, color)

    def send(self, stream: rr.RecordingStream) -> None:
        for buffer in (self.altitude, self.speed, self.battery, self.item):
            buffer.send(stream)
        self.track.send(stream)


class RecorderCore:
    """File, lock, buffers and bookkeeping shared by the ``log_*`` methods."""

    def __init__(self, path: str | os.PathLike[str], *, recording_id: str | None = None,
                 batch_rows: int = DEFAULT_BATCH_ROWS) -> None:
        final = Path(path)
        if final.suffix != ".rrd":
            raise RecordingError(f"Recorder: {final} does not end in .rrd; name the recording "
                                 "file NAME.rrd")
        if not final.parent.is_dir():
            raise RecordingError(f"Recorder: folder {final.parent} does not exist; create it "
                                 "or choose another output folder")
        if isinstance(batch_rows, bool) or not isinstance(batch_rows, int) or batch_rows < 1:
            raise RecordingError(f"Recorder: batch_rows={batch_rows!r} must be an integer "
                                 ">= 1")
        self.path = final
        self.part_path = final.with_name(final.name + ".part")
        self._batch_rows = batch_rows
        self._lock = threading.RLock()
        self._closed = False
        self._calls = 0
        self._busy_s = 0.0
        self._opened_at = time.perf_counter()
        self._sent_at = self._opened_at
        self._wall_s: float | None = None
        self._vehicle_index: dict[str, int] = {}
        self._styled: set[str] = set()
        self._series: dict[str, SeriesBuffer] = {}
        self._messages = MessageBuffer()
        self._vehicles: dict[str, _VehicleStreams] = {}
        self._no_fly: dict[str, list[np.ndarray]] = {}
        # What the legend and the plan-against-flown comparison need, kept as logged.
        self._area_rings: list[np.ndarray] = []
        self._hole_rings: list[np.ndarray] = []
        self._pieces: dict[str, list[list[np.ndarray]]] = {}  # every piece given, in order
        self._planned: dict[str, list[np.ndarray]] = {}
        self._predicted_flight_s: dict[str, float] = {}
        self._swath_m: dict[str, float] = {}
        self._agreed: dict[str, float] = {}
        self._round_times: list[list[float]] = []  # [first, last] time of each round's steps
        self._step_offset = 0
        self._last_step = -1
        self._round = 0
        self._last_t_s = 0.0
        self._telemetry_samples = 0

        start = time.perf_counter()
        self._stream = rr.RecordingStream(schema.APPLICATION_ID,
                                          recording_id=recording_id or uuid.uuid4().hex)
        if not rr.is_enabled(self._stream):  # the method's own function (typed as one)
            raise RecordingError("Recorder: Rerun logging is disabled (RERUN=off in the "
                                 "environment); unset RERUN to record runs")
        # Only the two timelines of the schema: the wall-clock log_time would make every
        # recording differ and clutters the viewer's time panel.
        self._stream.set_log_time_enabled(False)
        self._stream.set_log_tick_enabled(False)
        try:
            self._stream.save(self.part_path)
        except Exception as error:  # the bindings raise plain exceptions for I/O errors
            raise RecordingError(f"Recorder: cannot write {self.part_path}: {error}") from None
        # A layout from the start, so a killed run's .rrd.part opens laid out too; close
        # sends the final one (zoomed on the negotiation, opened on the right timeline).
        self._stream.send_blueprint(build_blueprint())
        self._busy_s += time.perf_counter() - start

    # -- context manager -------------------------------------------------------------

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self._closed:
            return
        if exc is None:
            self.close()
            return
        try:
            with self._lock:
                # Stamped when it happened: the recorder's clock started with the run.
                self._event(max(self._last_t_s, self.elapsed_s()), "ERROR",
                            f"run aborted: {type(exc).__name__}: {exc}".splitlines()[0])
            self.close()
        except Exception:  # never hide the exception that ended the run
            pass

    # -- closing -------------------------------------------------------------------------

    def flush(self) -> None:
        """Write every buffered row to the file now, and wait until it is written.

        Not needed for a complete recording (close does it); useful before a risky step,
        so that a crash loses nothing logged so far from the ``.rrd.part``.
        """
        with self._lock:
            if not self._closed:
                start = time.perf_counter()
                self._send_all()
                self._stream.flush()
                self._busy_s += time.perf_counter() - start

    def close(self) -> None:
        """Flush, write the blueprint, finalise the file and rename ``.rrd.part`` to ``.rrd``.

        Calling it again does nothing.
        """
        with self._lock:
            if self._closed:
                return
            start = time.perf_counter()
            self._send_all()
            self._log_plan_vs_flown()
            # Always on the run's `time` (everything is on it, the negotiation too; on
            # `negotiation_step` the map would lose the pieces and missions); the plots
            # open on the flight if there was one, else on the negotiation.
            flew = self._telemetry_samples > 0 or any(
                path.startswith(schema.UPLOAD) for path in self._series)
            spans = [tuple(span) for span in self._round_times]
            self._stream.send_blueprint(build_blueprint(
                negotiation_time_s=(min(s[0] for s in spans), max(s[1] for s in spans))
                if spans else None, area_rings_latlon=self._area_rings,
                plots_tab="Telemetry" if flew or not spans else "Negotiation"))
            self._busy_s += time.perf_counter() - start
            start = time.perf_counter()  # counted once: the rest is added below
            self._wall_s = time.perf_counter() - self._opened_at
            self._stream.log(schema.RUN_RECORDER, rr.AnyValues(
                busy_s=self._busy_s, wall_s=self._wall_s, calls=self._calls,
                telemetry_samples=self._telemetry_samples), static=True)
            self._stream.flush()
            self._stream.disconnect()
            self._closed = True
            os.replace(self.part_path, self.path)
            self._busy_s += time.perf_counter() - start

    @property
    def closed(self) -> bool:
        return self._closed

    def elapsed_s(self) -> float:
        """Seconds since the recorder was opened: the run's clock for callers that have
        none of their own (a run opens its recorder as it starts)."""
        return time.perf_counter() - self._opened_at

    @property
    def telemetry_samples(self) -> int:
        return self._telemetry_samples

    @property
    def busy_s(self) -> float:
        """Seconds the calling threads spent inside the recorder so far."""
        return self._busy_s

    @property
    def overhead_fraction(self) -> float:
        """``busy_s`` over the time since the recorder was opened (until close)."""
        wall_s = self._wall_s if self._wall_s is not None else \
            time.perf_counter() - self._opened_at
        return self._busy_s / wall_s if wall_s > 0 else 0.0

    # -- internals (called with the lock held) -----------------------------------------

    def _time(self, method: str, t_s: float) -> float:
        t = checks.time_s(method, t_s)
        if t > self._last_t_s:
            self._last_t_s = t
        return t

    def _color(self, vehicle: str) -> tuple[int, int, int]:
        return schema.vehicle_color(self._vehicle_index.get(vehicle), vehicle)

    def _log_at(self, t: float, path: str, *archetypes: Any) -> None:
        self._stream.reset_time()
        self._stream.set_time(schema.TIMELINE_TIME, duration=t)
        self._stream.log(path, *archetypes)
        self._stream.reset_time()

    def _event(self, t: float, level: str, text: str) -> None:
        # The run time leads the line: the viewer's own time column is cut to a few
        # characters (the reader takes the prefix off again: schema.event_text).
        self._log_at(t, schema.EVENTS, rr.TextLog(schema.stamped(t, text), level=level))

    def _style_series(self, path: str, vehicle: str, label: str, width: float,
                      step: bool = False) -> None:
        if path in self._styled:
            return
        self._styled.add(path)
        self._stream.log(path, rr.SeriesLines(
            colors=[self._color(vehicle)], names=[label], widths=[width],
            interpolation_mode="StepAfter" if step else None), static=True)

    def _append_series(self, path: str, timeline: str, time_value: float, value: float,
                       style_as: tuple[str, str, float] | None = None,
                       run_time_s: float | None = None) -> None:
        buffer = self._series.get(path)
        if buffer is None:
            buffer = SeriesBuffer(path, timeline, is_sequence=timeline == schema.TIMELINE_STEP)
            self._series[path] = buffer
            if style_as is not None:
                self._style_series(path, *style_as)
        buffer.append(time_value, value, run_time_s)
        if len(buffer) >= self._batch_rows:
            buffer.send(self._stream)

    def _vehicle_streams(self, vehicle: str) -> _VehicleStreams:
        color = self._color(vehicle)
        streams = _VehicleStreams(vehicle, color)
        self._vehicles[vehicle] = streams
        for quantity in schema.TELEMETRY_QUANTITIES:
            self._style_series(schema.telemetry_path(quantity, vehicle), vehicle, vehicle, 2.0,
                               step=quantity == schema.CURRENT_ITEM)
        self._stream.log(schema.position_path(vehicle), rr.GeoPoints.from_fields(
            colors=[color], radii=rr.Radius.ui_points(7.0)), static=True)
        return streams

    def _log_legend(self) -> None:
        """The legend beside the map (re-logged when the shares or zones change)."""
        self._stream.log(schema.RUN_LEGEND, rr.TextDocument(
            legend_markdown([(name, self._color(name)) for name in self._vehicle_index],
                            {name: len(zones) for name, zones in self._no_fly.items()},
                            has_holes=bool(self._hole_rings), shares=self._agreed),
            media_type=rr.MediaType.MARKDOWN), static=True)

    def _log_plan_vs_flown(self) -> None:
        """Planned against flown, from what was logged: a document, values and the gaps."""
        flights = {name: FlownTrack(*(np.asarray(column, dtype=np.float64)
                                      for column in streams.flight))
                   for name, streams in self._vehicles.items() if streams.flight[0]}
        if not flights:
            self._stream.log(schema.PLAN_VS_FLOWN, rr.TextDocument(
                "# Planned against flown\n\nNo flight was recorded in this run (a plan, or "
                "a run that did not start): nothing to compare yet.\n",
                media_type=rr.MediaType.MARKDOWN), static=True)
            return
        try:
            result = compare(self._area_rings, self._hole_rings, self._planned, flights,
                             self._pieces, self._swath_m, self._predicted_flight_s)
        except (ValueError, shapely.errors.ShapelyError) as error:
            # A comparison that cannot be made must not cost the run its recording.
            self._event(self._last_t_s, "WARN", f"plan against flown not computed: {error}")
            return
        self._stream.log(schema.PLAN_VS_FLOWN, rr.TextDocument(
            plan_vs_flown_markdown(result), media_type=rr.MediaType.MARKDOWN),
            rr.AnyValues(plan_vs_flown_json=checks.to_json(
                "close", "plan_vs_flown", result.to_dict())), static=True)
        if result.gaps:
            self._stream.log(schema.MAP_GAPS, rr.GeoLineStrings(
                lat_lon=[ring for gap in result.gaps for ring in gap.rings_latlon],
                colors=[schema.GAP_COLOR], radii=rr.Radius.ui_points(2.0)), static=True)

    def _send_negotiation(self) -> None:
        self._messages.send(self._stream)
        for buffer in self._series.values():
            if buffer.is_sequence:
                buffer.send(self._stream)

    def _send_all(self) -> None:
        self._messages.send(self._stream)
        for buffer in self._series.values():
            buffer.send(self._stream)
        for streams in self._vehicles.values():
            streams.send(self._stream)


def dashes(ring: np.ndarray, pieces: int = 48) -> list[np.ndarray]:
    """The closed ring cut into ``pieces`` dashes with gaps between (every other piece of
    its length), so the map draws it dashed.

    >>> square = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    >>> [dash.tolist() for dash in dashes(square, pieces=4)]
    [[[0.0, 0.0], [0.0, 1.0]], [[1.0, 1.0], [1.0, 0.0]]]
    """
    ring = closed_ring(ring)
    steps = np.hypot(*np.diff(ring, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    if along[-1] <= 0.0:
        return [ring]
    marks = np.linspace(0.0, along[-1], pieces + 1)
    points = np.column_stack([np.interp(marks, along, ring[:, 0]),
                              np.interp(marks, along, ring[:, 1])])
    result = []
    for index in range(0, pieces, 2):
        inside = (along > marks[index]) & (along < marks[index + 1])
        result.append(np.vstack([points[index], ring[inside], points[index + 1]]))
    return result


def closed_ring(ring: np.ndarray) -> np.ndarray:
    """The ring with its first point repeated at the end, so the map draws it closed."""
    if len(ring) and not np.array_equal(ring[0], ring[-1]):
        return np.vstack([ring, ring[:1]])
    return ring
