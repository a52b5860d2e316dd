"""Column buffers: rows are collected in plain Python lists and sent to Rerun in batches
with ``send_columns``, which costs a few microseconds per row instead of the ~60 us of one
``log`` call. This is what keeps telemetry and upload progress out of the hot path.

>>> buffer = SeriesBuffer("/telemetry/altitude_m/alpha", "time", is_sequence=False)
>>> buffer.append(0.5, 42.0)
>>> len(buffer)
1
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import rerun as rr

import fleet.recording.schema as schema


@dataclass
class SeriesBuffer:
    """Scalars of one entity on one timeline, waiting to be sent.

    A sequence (``negotiation_step``) may carry run times as well (``run_times_s``, one per
    row): each row is then on both timelines, so the plot follows either.
    """

    entity_path: str
    timeline: str
    is_sequence: bool
    times: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)
    run_times_s: list[float] = field(default_factory=list)

    def append(self, time: float, value: float, run_time_s: float | None = None) -> None:
        self.times.append(time)
        self.values.append(value)
        if run_time_s is not None:
            self.run_times_s.append(run_time_s)

    def __len__(self) -> int:
        return len(self.times)

    def send(self, stream: rr.RecordingStream) -> int:
        """Send the buffered rows and empty the buffer; returns how many were sent."""
        count = len(self.times)
        if count == 0:
            return 0
        indexes = [_time_column(self.timeline, self.is_sequence, self.times)]
        if len(self.run_times_s) == count:
            indexes.append(rr.TimeColumn(schema.TIMELINE_TIME,
                                         duration=_durations(self.run_times_s)))
        stream.send_columns(
            self.entity_path, indexes=indexes,
            columns=rr.Scalars.columns(scalars=np.asarray(self.values, dtype=np.float64)),
        )
        self.times.clear()
        self.values.clear()
        self.run_times_s.clear()
        return count


@dataclass
class MessageBuffer:
    """Negotiation messages (agent, kind) per step, shown as a text log and kept as values."""

    steps: list[int] = field(default_factory=list)
    agents: list[str] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    run_times_s: list[float] = field(default_factory=list)

    def append(self, step: int, agent: str, kind: str, run_time_s: float) -> None:
        self.steps.append(step)
        self.agents.append(agent)
        self.kinds.append(kind)
        self.run_times_s.append(run_time_s)

    def __len__(self) -> int:
        return len(self.steps)

    def send(self, stream: rr.RecordingStream) -> int:
        count = len(self.steps)
        if count == 0:
            return 0
        # A negotiation takes a fraction of a second: hundredths tell its steps apart.
        texts = [schema.stamped(t_s, f"step {step}  {agent}: {kind}", digits=2)
                 for step, agent, kind, t_s
                 in zip(self.steps, self.agents, self.kinds, self.run_times_s, strict=True)]
        stream.send_columns(
            schema.NEG_MESSAGES,
            indexes=[rr.TimeColumn(schema.TIMELINE_STEP,
                                   sequence=np.asarray(self.steps, dtype=np.int64)),
                     rr.TimeColumn(schema.TIMELINE_TIME, duration=_durations(self.run_times_s))],
            columns=[
                *rr.TextLog.columns(text=texts, level=["INFO"] * count),
                *rr.AnyValues.columns(agent=self.agents, message_kind=self.kinds),
            ],
        )
        self.steps.clear()
        self.agents.clear()
        self.kinds.clear()
        self.run_times_s.clear()
        return count


@dataclass
class TrackBuffer:
    """One vehicle's positions: the current-position marker and the flown track.

    The track is cut into segment entities of at most ``TRACK_SEGMENT_POINTS`` points.
    Each send re-logs only the open segment (which grew), so the total cost stays linear
    in the track length while the map's latest-at view still draws every point flown.
    """

    vehicle: str
    color: tuple[int, int, int]
    times: list[float] = field(default_factory=list)
    points: list[tuple[float, float]] = field(default_factory=list)
    segment_index: int = 0
    segment: list[tuple[float, float]] = field(default_factory=list)

    def append(self, time: float, latitude_deg: float, longitude_deg: float) -> None:
        self.times.append(time)
        self.points.append((latitude_deg, longitude_deg))

    def __len__(self) -> int:
        return len(self.times)

    def send(self, stream: rr.RecordingStream) -> int:
        count = len(self.times)
        if count == 0:
            return 0
        stream.send_columns(
            schema.position_path(self.vehicle),
            indexes=[rr.TimeColumn(schema.TIMELINE_TIME, duration=_durations(self.times))],
            columns=rr.GeoPoints.columns(positions=np.asarray(self.points, dtype=np.float64)),
        )
        last_time = self.times[-1]
        pending = list(self.points)
        self.times.clear()
        self.points.clear()
        while pending:
            room = schema.TRACK_SEGMENT_POINTS - len(self.segment)
            self.segment.extend(pending[:room])
            pending = pending[room:]
            self._log_segment(stream, last_time)
            if len(self.segment) >= schema.TRACK_SEGMENT_POINTS:
                # The next segment starts where this one ends, so the drawn track has no gap.
                self.segment = [self.segment[-1]]
                self.segment_index += 1
        return count

    def _log_segment(self, stream: rr.RecordingStream, time: float) -> None:
        if len(self.segment) < 2:
            return
        stream.reset_time()
        stream.set_time(schema.TIMELINE_TIME, duration=time)
        stream.log(schema.track_segment_path(self.vehicle, self.segment_index),
                   rr.GeoLineStrings(lat_lon=[self.segment], colors=[track_color(self.color)],
                                     radii=rr.Radius.ui_points(TRACK_RADIUS_PT)))
        stream.reset_time()


# The flown track: thinner than the planned path, lighter and translucent, so that the plan
# stays visible under it.
TRACK_RADIUS_PT = 1.0


def track_color(color: tuple[int, int, int]) -> tuple[int, int, int, int]:
    """A vehicle's colour, halfway to white and translucent: its flown track.

    >>> track_color((0, 114, 178))
    (128, 184, 216, 200)
    """
    red, green, blue = (round((c + 255) / 2) for c in color)
    return (red, green, blue, 200)


def _durations(times_s: list[float]) -> np.ndarray:
    # A timedelta64[ns] array takes Rerun's vectorised path (a list of floats is converted
    # one by one); rounding, not truncation, keeps 0.3 s at 300000000 ns.
    return np.rint(np.asarray(times_s, dtype=np.float64) * 1e9).astype(np.int64) \
        .astype("timedelta64[ns]")


def _time_column(timeline: str, is_sequence: bool, times: list[float]) -> rr.TimeColumn:
    if is_sequence:
        return rr.TimeColumn(timeline, sequence=np.asarray(times, dtype=np.int64))
    return rr.TimeColumn(timeline, duration=_durations(times))
