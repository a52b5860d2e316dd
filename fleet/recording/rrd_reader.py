"""Reads an .rrd file with Rerun's own reader (``rerun.chunk.RrdReader``) into plain rows.

The review needs a handful of values per entity, not a query engine, so every chunk of the
recording store is turned into rows: one dict per logged row with the timeline values
(``time`` in seconds, ``negotiation_step``), whether it is static, and its components
(each a list: Rerun stores every component as a batch; see :func:`one`).

>>> try:
...     load_recording("missing.rrd")
... except RecordingError as error:
...     print(error)
missing.rrd: no such file; pass the path of a recorded run (NAME.rrd)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from rerun.chunk import RrdReader

import fleet.recording.schema as schema
from fleet.recording.errors import RecordingError

_NS_PER_S = 1e9


class EntityRows:
    """The rows logged to one entity path: static rows in log order, temporal rows ordered
    by their timeline value. Rows are built from the chunks only when first asked for, so
    entities the review never reads (per-sample positions, say) cost nothing."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._chunks: list[tuple[pa.RecordBatch, frozenset[str], bool]] = []
        self._static: list[dict[str, Any]] | None = None
        self._temporal: list[dict[str, Any]] | None = None

    def add_chunk(self, batch: pa.RecordBatch, timelines: frozenset[str], static: bool) -> None:
        self._chunks.append((batch, timelines, static))
        self._static = self._temporal = None

    @property
    def static(self) -> list[dict[str, Any]]:
        if self._static is None:
            rows = [row for batch, names, static in self._chunks if static
                    for row in _rows_of_batch(batch, names)]
            rows.sort(key=lambda row: row.get(schema.COL_ROW_ID) or b"")
            self._static = rows
        return self._static

    @property
    def temporal(self) -> list[dict[str, Any]]:
        if self._temporal is None:
            rows = [row for batch, names, static in self._chunks if not static
                    for row in _rows_of_batch(batch, names)]
            rows.sort(key=_sort_key)
            self._temporal = rows
        return self._temporal

    def latest(self) -> dict[str, Any] | None:
        """The last temporal row, else the last static row (Rerun's latest-at, at the end)."""
        if self.temporal:
            return self.temporal[-1]
        return self.static[-1] if self.static else None

    def latest_static(self) -> dict[str, Any] | None:
        return self.static[-1] if self.static else None

    def values(self, component: str) -> list[Any]:
        """The component's single value in each temporal row that has it, in timeline
        order (for components logged one value per row: text, AnyValues)."""
        return [batch[0] for row in self.temporal if (batch := row.get(component))]

    def series(self, component: str = schema.COL_SCALARS, timeline: str | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of a one-value-per-row numeric component, in timeline order,
        read column-wise (a telemetry series of 10^5 samples takes milliseconds). Times are
        on ``timeline`` (rows without it are left out); by default seconds on ``time``,
        else steps on ``negotiation_step``."""
        times: list[np.ndarray] = []
        values: list[np.ndarray] = []
        for column, keep, index in self._columns(component, timeline):
            times.append(np.asarray(_time_values(pc.filter(index, keep)), dtype=np.float64))
            values.append(pc.list_flatten(pc.filter(column, keep)).to_numpy(
                zero_copy_only=False).astype(np.float64))
        return _ordered(times, values)

    def positions(self, component: str = schema.COL_GEO_POSITIONS
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(times on ``time``, (n, 2) latitude/longitude) of a one-point-per-row position
        component (a vehicle's position marker), in time order."""
        times: list[np.ndarray] = []
        values: list[np.ndarray] = []
        for column, keep, index in self._columns(component, schema.TIMELINE_TIME):
            times.append(np.asarray(_time_values(pc.filter(index, keep)), dtype=np.float64))
            points = pc.list_flatten(pc.filter(column, keep))
            values.append(np.asarray(pc.list_flatten(points).to_numpy(zero_copy_only=False),
                                     dtype=np.float64).reshape(-1, 2))
        return _ordered(times, values, empty_shape=(0, 2))

    def _columns(self, component: str, timeline: str | None
                 ) -> list[tuple[pa.Array, pa.Array, pa.Array]]:
        """(component column, rows with one value, timeline column) of each chunk."""
        found: list[tuple[pa.Array, pa.Array, pa.Array]] = []
        for batch, names, static in self._chunks:
            if static or component not in batch.schema.names:
                continue
            name = timeline or (schema.TIMELINE_TIME if schema.TIMELINE_TIME in names
                                else schema.TIMELINE_STEP)
            if name not in names:
                continue
            column = batch.column(component)
            index = batch.column(name)
            one_value = pc.equal(pc.list_value_length(column), pa.scalar(1))
            keep = pc.and_(pc.fill_null(one_value, False), pc.is_valid(index))
            found.append((column, keep, index))
        return found


def _ordered(times: list[np.ndarray], values: list[np.ndarray],
             empty_shape: tuple[int, ...] = (0,)) -> tuple[np.ndarray, np.ndarray]:
    if not times:
        return np.empty(0), np.empty(empty_shape)
    all_times = np.concatenate(times)
    order = np.argsort(all_times, kind="stable")
    return all_times[order], np.concatenate(values)[order]


@dataclass
class RecordingContents:
    """Everything the review reads from one file."""

    path: Path
    application_id: str
    recording_id: str
    entities: dict[str, EntityRows]
    timelines: set[str]
    blueprint_views: list[tuple[str, str]]  # (view class, display name)
    has_footer: bool

    def entity(self, path: str) -> EntityRows | None:
        return self.entities.get(path)

    def under(self, prefix: str) -> list[EntityRows]:
        """Entities strictly below ``prefix`` (an entity path without trailing slash)."""
        start = prefix.rstrip("/") + "/"
        return [rows for path, rows in sorted(self.entities.items()) if path.startswith(start)]


def _open(path: Path) -> tuple[RrdReader, bool]:
    if not path.exists():
        raise RecordingError(f"{path}: no such file; pass the path of a recorded run "
                             "(NAME.rrd)")
    if not path.is_file():
        raise RecordingError(f"{path}: is not a file; pass the path of a recorded run "
                             "(NAME.rrd)")
    if path.stat().st_size == 0:
        raise RecordingError(f"{path}: the file is empty; the run that wrote it recorded "
                             "nothing (was it interrupted?)")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = RrdReader(path)
        except (RuntimeError, ValueError, OSError) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise RecordingError(f"{path}: not a readable Rerun recording ({reason})") from None
    # A recording that was not closed (a crashed run's .rrd.part) has no footer; it can
    # still be streamed, which is all the review needs.
    has_footer = not any("no footer" in str(warning.message) for warning in caught)
    return reader, has_footer


def one(row: dict[str, Any] | None, component: str, default: Any = None) -> Any:
    """The single value of ``component`` in ``row`` (components are stored as batches)."""
    if row is None:
        return default
    batch = row.get(component)
    if isinstance(batch, list):
        return batch[0] if batch else default
    return default if batch is None else batch


def _time_values(column: pa.Array) -> list[float | int | None]:
    """Durations and timestamps in seconds (from nanoseconds); sequences as integers."""
    if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
        nanoseconds = column.cast(pa.int64()).to_pylist()
        return [None if ns is None else ns / _NS_PER_S for ns in nanoseconds]
    return column.to_pylist()


def _rows_of_batch(batch: pa.RecordBatch,
                   timeline_names: frozenset[str] | set[str]) -> list[dict[str, Any]]:
    columns: dict[str, list[Any]] = {}
    for index, name in enumerate(batch.schema.names):
        column = batch.column(index)
        if name in timeline_names:
            columns[name] = _time_values(column)
        else:
            columns[name] = column.to_pylist()
    return [dict(zip(columns, row, strict=True)) for row in zip(*columns.values(), strict=True)]


def _sort_key(row: dict[str, Any]) -> tuple[float, bytes]:
    time_value = row.get(schema.TIMELINE_TIME)
    if time_value is None:
        time_value = row.get(schema.TIMELINE_STEP)
    return (float(time_value) if time_value is not None else 0.0,
            row.get(schema.COL_ROW_ID) or b"")


def _blueprint_views(reader: RrdReader) -> list[tuple[str, str]]:
    views: list[tuple[str, str]] = []
    stores = reader.blueprints()
    # A recording is laid out from its start and again on close; the viewer shows the
    # last blueprint sent, so that is the one that counts.
    for store in stores[-1:]:
        for chunk in reader.stream(store=store):
            if not chunk.entity_path.startswith("/view/") or chunk.entity_path.count("/") != 2:
                continue
            batch = chunk.to_record_batch()
            names = batch.schema.names
            if "ViewBlueprint:class_identifier" not in names:
                continue
            rows = _rows_of_batch(batch, set(chunk.timeline_names))
            views.extend((str(one(row, "ViewBlueprint:class_identifier")),
                          str(one(row, "ViewBlueprint:display_name", ""))) for row in rows)
    return sorted(views)


def load_recording(path: str | Path) -> RecordingContents:
    """Read every row of the first recording store in ``path``.

    Raises :class:`RecordingError` (one line) for a missing, empty or non-Rerun file.
    """
    file_path = Path(path)
    reader, has_footer = _open(file_path)
    try:
        recordings = reader.recordings()
        if not recordings:
            raise RecordingError(f"{file_path}: the Rerun file holds no recording (only a "
                                 "blueprint?); pass the .rrd a run wrote")
        store = recordings[0]
        entities: dict[str, EntityRows] = {}
        timelines: set[str] = set()
        for chunk in reader.stream(store=store):
            names = set(chunk.timeline_names)
            timelines |= names
            rows = entities.get(chunk.entity_path)
            if rows is None:
                rows = entities[chunk.entity_path] = EntityRows(chunk.entity_path)
            rows.add_chunk(chunk.to_record_batch(), frozenset(names), chunk.is_static)
        views = _blueprint_views(reader)
    except RuntimeError as error:
        raise RecordingError(f"{file_path}: the Rerun file is damaged "
                             f"({str(error).splitlines()[0]})") from None
    return RecordingContents(path=file_path, application_id=store.application_id,
                             recording_id=store.recording_id, entities=entities,
                             timelines=timelines, blueprint_views=views,
                             has_footer=has_footer)
