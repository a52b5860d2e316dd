"""The :class:`Recorder`: one Rerun recording (.rrd file) per run.

The composition root calls its typed methods with plain values (degrees, metres, seconds,
fractions, names); the recorder knows nothing of MAVLink, missions or negotiation types.
High-rate calls (telemetry, upload progress, negotiation steps) are buffered and sent in
column batches, so a call costs microseconds; everything is flushed on close.

The file is written as ``NAME.rrd.part`` and renamed to ``NAME.rrd`` only when the
recording has been closed cleanly, so a crashed process never leaves a half-written
``NAME.rrd``. The buffers are sent at least every ``FLUSH_INTERVAL_S``, so a process
killed outright leaves a ``.rrd.part`` that the review reads up to about then.

Map styles (what the legend, :mod:`fleet.recording.legend`, explains): the area's outline
light and thick, holes blue, each piece a wide faint band in its vehicle's colour, planned
paths solid with waypoint dots, flown tracks thinner, lighter and translucent over them, a
vehicle's private no-fly zone dashed in its own colour, gaps magenta.

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> with Recorder(folder / "run.rrd") as recorder:
...     recorder.log_run_info("plan", "demo", [{"name": "alpha"}], seed=7, mode="ground")
...     recorder.log_event(0.0, "INFO", "negotiation started")
>>> sorted(p.name for p in folder.iterdir())
['run.rrd']
"""


from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import rerun as rr

import fleet.recording.checks as checks
import fleet.recording.schema as schema
from fleet.recording.errors import RecordingError
from fleet.recording.rrd_writer import (
    DEFAULT_BATCH_ROWS,
    RecorderCore,
    closed_ring,
    dashes,
    recording_call,
)

__all__ = ["DEFAULT_BATCH_ROWS", "Recorder"]


class Recorder(RecorderCore):
    """Records one run (``plan``, ``run``, ``agent`` or ``demo``) to an .rrd file.

    Use it as a context manager; it flushes and closes the file atomically on exit (also
    when the block raises: the exception is logged as an ERROR event first, so a failed
    run still leaves a complete recording). Safe to call from several threads.

    ``Recorder(path, *, recording_id=None, batch_rows=256)``: ``path`` must end in .rrd and
    its folder exist; ``recording_id`` defaults to a random one (pass one derived from the
    run's seed for a stable id); ``batch_rows`` is how many rows per entity are buffered
    before they are sent.

    Times ``t_s`` are seconds since the run started, on the ``time`` timeline; negotiation
    steps go on the ``negotiation_step`` timeline. Latitudes and longitudes are degrees.

    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "demo.rrd"
    >>> with Recorder(path) as recorder:
    ...     recorder.log_telemetry("alpha", 1.0, 48.1, 11.5, 30.0, 12.0, 97.0, 3)
    >>> path.exists()
    True
    """

    # -- run-level ---------------------------------------------------------------------

    @recording_call
    def log_run_info(self, kind: str, fleet_name: str, vehicles: Sequence[Mapping[str, Any]],
                     seed: int | None, mode: str) -> None:
        """What run this is. ``vehicles`` are dicts with at least ``"name"``; their order
        fixes each vehicle's colour. A ``"swath_m"`` key (metres) lets the recording
        compare each vehicle's coverage with its piece. ``mode`` is ``"ground"`` or
        ``"onboard"``.

        >>> import tempfile, pathlib
        >>> with Recorder(pathlib.Path(tempfile.mkdtemp()) / "r.rrd") as recorder:
        ...     recorder.log_run_info("run", "survey", [{"name": "a", "speed_m_s": 12.0}],
        ...                           seed=1, mode="onboard")
        """
        method = "log_run_info"
        checks.name(method, "kind", kind)
        checks.text(method, "fleet_name", fleet_name)
        if mode not in ("ground", "onboard"):
            raise RecordingError(f"{method}: mode={mode!r} must be 'ground' or 'onboard'")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise RecordingError(f"{method}: seed={seed!r} must be an integer or None")
        if isinstance(vehicles, str | bytes) or not isinstance(vehicles, Sequence):
            raise RecordingError(f"{method}: vehicles must be a list of dicts")
        names: list[str] = []
        for index, vehicle in enumerate(vehicles):
            if not isinstance(vehicle, Mapping) or "name" not in vehicle:
                raise RecordingError(f"{method}: vehicles[{index}] must be a dict with a "
                                     "'name' key")
            names.append(checks.name(method, f"vehicles[{index}]['name']", vehicle["name"]))
        if len(set(names)) != len(names):
            raise RecordingError(f"{method}: vehicle names repeat ({', '.join(names)}); "
                                 "names must be unique")
        info = {"format_version": schema.FORMAT_VERSION, "kind": kind,
                "fleet_name": fleet_name, "mode": mode, "seed": seed,
                "vehicles": [dict(vehicle) for vehicle in vehicles]}
        info_json = checks.to_json(method, "vehicles", info)
        for name, vehicle in zip(names, vehicles, strict=True):
            self._vehicle_index.setdefault(name, len(self._vehicle_index))
            swath = vehicle.get("swath_m")
            if isinstance(swath, int | float) and not isinstance(swath, bool) and swath > 0:
                self._swath_m[name] = float(swath)
        self._stream.log(schema.RUN_INFO, rr.AnyValues(
            info_json=info_json, kind=kind, fleet_name=fleet_name, mode=mode,
            vehicle_names=", ".join(names)), static=True)
        self._log_legend()

    @recording_call
    def log_summary(self, summary: Mapping[str, Any]) -> None:
        """The run's outcome as a dict of plain values (it is stored as JSON)."""
        if not isinstance(summary, Mapping):
            raise RecordingError(f"log_summary: summary must be a dict, got "
                                 f"{type(summary).__name__}")
        summary_json = checks.to_json("log_summary", "summary", dict(summary))
        lines = "\n".join(f"- **{key}**: {value}" for key, value in sorted(summary.items()))
        self._stream.log(schema.RUN_SUMMARY, rr.AnyValues(summary_json=summary_json),
                         rr.TextDocument(f"# Run summary\n\n{lines}\n",
                                         media_type=rr.MediaType.MARKDOWN), static=True)

    @recording_call
    def log_event(self, t_s: float, level: str, text: str) -> None:
        """A line of the run's event log: faults, lost vehicles, renegotiation, ...

        ``level`` is one of TRACE, DEBUG, INFO, WARN, ERROR, CRITICAL; WARN and above count
        as faults in the review.
        """
        self._event(checks.time_s("log_event", t_s), checks.level("log_event", level),
                    checks.text("log_event", "text", text))

    # -- geometry on the map ------------------------------------------------------------

    @recording_call
    def log_area(self, exterior_latlon: Sequence[Sequence[float]],
                 holes_latlon: Sequence[Sequence[Sequence[float]]] = ()) -> None:
        """The survey area: its exterior ring and holes, (latitude_deg, longitude_deg)."""
        exterior = checks.latlon_array("log_area", "exterior_latlon", exterior_latlon,
                                       minimum_points=3)
        holes = checks.latlon_rings("log_area", "holes_latlon", holes_latlon)
        # Static: the latest log holds every ring logged so far (an area of several parts).
        self._area_rings.append(exterior)
        self._stream.log(schema.MAP_AREA, rr.GeoLineStrings(
            lat_lon=[closed_ring(ring) for ring in self._area_rings],
            colors=[schema.AREA_COLOR], radii=rr.Radius.ui_points(3.0)), static=True)
        if holes:
            self._hole_rings.extend(holes)
            self._stream.log(schema.MAP_HOLES, rr.GeoLineStrings(
                lat_lon=[closed_ring(ring) for ring in self._hole_rings],
                colors=[schema.HOLE_COLOR], radii=rr.Radius.ui_points(2.5)), static=True)
            self._log_legend()

    @recording_call
    def log_no_fly_zone(self, vehicle: str, polygon_latlon: Sequence[Sequence[float]]) -> None:
        """One private no-fly zone of ``vehicle`` (a ring); call once per zone."""
        checks.name("log_no_fly_zone", "vehicle", vehicle)
        ring = checks.latlon_array("log_no_fly_zone", "polygon_latlon", polygon_latlon,
                                   minimum_points=3)
        zones = self._no_fly.setdefault(vehicle, [])
        zones.append(closed_ring(ring))
        # Static: the latest log holds all of this vehicle's zones. Dashed, in the owner's
        # colour: it binds that vehicle only, so another's lane across it is no violation.
        self._stream.log(schema.no_fly_path(vehicle), rr.GeoLineStrings(
            lat_lon=[dash for zone in zones for dash in dashes(zone)],
            colors=[self._color(vehicle)], radii=rr.Radius.ui_points(3.0)),
            rr.AnyValues(zones_count=len(zones), owner=vehicle), static=True)
        self._log_legend()

    @recording_call
    def log_sub_area(self, vehicle: str, polygons_latlon: Sequence[Sequence[Sequence[float]]],
                     t_s: float = 0.0) -> None:
        """The part of the area assigned to ``vehicle``: its rings (exteriors and holes).

        Log again with a later ``t_s`` after a renegotiation; the map shows the latest.
        """
        method = "log_sub_area"
        checks.name(method, "vehicle", vehicle)
        t = self._time(method, t_s)
        rings = checks.latlon_rings(method, "polygons_latlon", polygons_latlon)
        self._pieces.setdefault(vehicle, []).append(rings)
        # A wide, faint band: the piece reads as a region, not as another path. Where the
        # piece's edge is a hole of the area (a pond), the hole's own line shows it.
        holes = {_ring_key(hole) for hole in self._hole_rings}
        self._log_at(t, schema.sub_area_path(vehicle), rr.GeoLineStrings(
            lat_lon=[closed_ring(ring) for ring in rings if _ring_key(ring) not in holes],
            colors=[(*self._color(vehicle), 60)], radii=rr.Radius.ui_points(4.0)))

    @recording_call
    def log_mission(self, vehicle: str, waypoints_latlon_alt: Sequence[Sequence[float]],
                    items_count: int, path_length_m: float, flight_time_s: float,
                    t_s: float = 0.0) -> None:
        """``vehicle``'s mission: its waypoints (latitude_deg, longitude_deg, altitude_m),
        the number of mission items, the path length and the estimated flight time."""
        method = "log_mission"
        checks.name(method, "vehicle", vehicle)
        t = self._time(method, t_s)
        waypoints = checks.latlon_array(method, "waypoints_latlon_alt", waypoints_latlon_alt,
                                        columns=3)
        items = checks.non_negative_int(method, "items_count", items_count)
        length_m = checks.in_range(method, "path_length_m", path_length_m, 0.0, 1e9)
        flight_s = checks.in_range(method, "flight_time_s", flight_time_s, 0.0, 1e9)
        color = self._color(vehicle)
        latlon = waypoints[:, :2]
        self._planned.setdefault(vehicle, []).append(waypoints)
        self._predicted_flight_s[vehicle] = flight_s
        if len(waypoints) >= 2:
            self._log_at(t, schema.mission_path_path(vehicle), rr.GeoLineStrings(
                lat_lon=[latlon], colors=[color], radii=rr.Radius.ui_points(1.8)))
        self._log_at(t, schema.waypoints_path(vehicle), rr.GeoPoints(
            lat_lon=latlon, colors=[color], radii=rr.Radius.ui_points(2.5)))
        altitudes = waypoints[:, 2]
        self._log_at(t, schema.mission_stats_path(vehicle), rr.AnyValues(
            items_count=items, waypoints_count=len(waypoints), path_length_m=length_m,
            flight_time_s=flight_s,
            altitude_min_m=float(altitudes.min()) if len(altitudes) else 0.0,
            altitude_max_m=float(altitudes.max()) if len(altitudes) else 0.0))

    # -- negotiation ---------------------------------------------------------------------

    @recording_call
    def log_negotiation_step(self, step: int, agent: str, claimed_shares: Mapping[str, float],
                             predicted_shares: Mapping[str, float], G_over_dim_T: float,
                             overlap_fraction: float, uncovered_fraction: float,
                             message_kind: str, t_s: float | None = None) -> None:
        """One negotiation message: who sent it (``agent``), its kind (offer, counteroffer,
        accept, ...), every agent's claimed share and predicted equilibrium share, G/dim(T),
        and the overlap and uncovered fractions of dim(T).

        Steps count from 0 in each negotiation round; after :meth:`log_agreement` the next
        round is laid after the previous one on the ``negotiation_step`` timeline. Each step
        is on the ``time`` timeline too, at ``t_s`` (default: now, by :meth:`elapsed_s`).
        """
        method = "log_negotiation_step"
        local_step = checks.non_negative_int(method, "step", step)
        checks.name(method, "agent", agent)
        checks.name(method, "message_kind", message_kind)
        claimed = checks.share_map(method, "claimed_shares", claimed_shares)
        predicted = checks.share_map(method, "predicted_shares", predicted_shares)
        g = checks.fraction(method, "G_over_dim_T", G_over_dim_T)
        overlap = checks.fraction(method, "overlap_fraction", overlap_fraction)
        uncovered = checks.fraction(method, "uncovered_fraction", uncovered_fraction)
        t = self._time(method, self.elapsed_s() if t_s is None else t_s)
        timeline_step = self._step_offset + local_step
        self._last_step = max(self._last_step, timeline_step)
        if len(self._round_times) <= self._round:
            self._round_times.append([t, t])
        span = self._round_times[self._round]
        span[0], span[1] = min(span[0], t), max(span[1], t)
        for name, value in claimed.items():
            self._append_series(schema.claimed_share_path(name), schema.TIMELINE_STEP,
                                timeline_step, value, style_as=(name, f"{name} claimed", 2.5),
                                run_time_s=t)
        for name, value in predicted.items():
            self._append_series(schema.predicted_share_path(name), schema.TIMELINE_STEP,
                                timeline_step, value, style_as=(name, f"{name} predicted", 1.0),
                                run_time_s=t)
        for path, value, label, color in (
                (schema.NEG_G_OVER_DIM_T, g, "G / dim(T)", schema.G_COLOR),
                (schema.NEG_OVERLAP, overlap, "overlap", schema.OVERLAP_COLOR),
                (schema.NEG_UNCOVERED, uncovered, "uncovered", schema.UNCOVERED_COLOR)):
            if path not in self._styled:
                self._styled.add(path)
                self._stream.log(path, rr.SeriesLines(colors=[color], names=[label],
                                                      widths=[2.0]), static=True)
            self._append_series(path, schema.TIMELINE_STEP, timeline_step, value, run_time_s=t)
        self._messages.append(timeline_step, agent, message_kind, t)
        if len(self._messages) >= self._batch_rows:
            self._messages.send(self._stream)

    @recording_call
    def log_agreement(self, shares: Mapping[str, float], predicted: Mapping[str, float],
                      capability_shares: Mapping[str, float], steps: int, outcome: str,
                      t_s: float | None = None) -> None:
        """The end of a negotiation round: agreed shares (after the repair that makes them
        tile the area: what the vehicles fly), the predicted equilibrium shares, the
        capability-proportional shares, the number of steps and the outcome (``"agreed"``,
        ``"step_limit"``, ...). Also writes an event line.

        ``t_s`` defaults to now (:meth:`elapsed_s`); an agreement is never stamped before
        the last step of its round.
        """
        method = "log_agreement"
        agreed = checks.share_map(method, "shares", shares)
        agreement = {
            "shares": agreed,
            "predicted": checks.share_map(method, "predicted", predicted),
            "capability_shares": checks.share_map(method, "capability_shares",
                                                  capability_shares),
            "steps": checks.non_negative_int(method, "steps", steps),
            "outcome": checks.name(method, "outcome", outcome),
            "round": self._round,
        }
        t = self._time(method, self.elapsed_s() if t_s is None else t_s)
        # The dots go where the negotiation ended (the agreement row and event at ``t``,
        # when the caller had the repaired shares), so they sit at the end of its lines.
        reached = t
        if len(self._round_times) > self._round:
            reached = self._round_times[self._round][1]
            t = max(t, reached)
        step = self._last_step if self._last_step >= self._step_offset \
            else self._step_offset + steps
        for name, value in agreed.items():
            path = schema.agreed_share_path(name)
            if path not in self._styled:
                self._styled.add(path)
                self._stream.log(path, rr.SeriesPoints(
                    colors=[self._color(name)], names=[f"{name} agreed (after repair)"],
                    marker_sizes=[5.0]), static=True)
            self._append_series(path, schema.TIMELINE_STEP, step, value, run_time_s=reached)
        self._agreed = dict(agreed)
        self._send_negotiation()
        self._stream.reset_time()
        self._stream.set_time(schema.TIMELINE_STEP, sequence=step)
        self._stream.set_time(schema.TIMELINE_TIME, duration=t)
        self._stream.log(schema.NEG_AGREEMENT, rr.AnyValues(
            agreement_json=checks.to_json(method, "agreement", agreement), outcome=outcome,
            round=self._round))
        self._stream.reset_time()
        shares_text = ", ".join(f"{name} {value:.3f}" for name, value in
                                sorted(agreed.items()))
        self._event(t, "INFO" if outcome == "agreed" else "WARN",
                    f"negotiation round {self._round}: {outcome} after {steps} steps "
                    f"({shares_text})")
        self._round += 1
        self._step_offset = step + 1
        self._log_legend()

    @recording_call
    def begin_round(self) -> None:
        """A new negotiation round starts. If the current round logged steps but no
        :meth:`log_agreement` (a renegotiation whose agreement is logged later, or never),
        the new round's steps are laid after them, so rounds never mix. Otherwise nothing
        changes (the agreement already started the next round)."""
        if self._last_step >= self._step_offset:
            self._round += 1
            self._step_offset = self._last_step + 1

    # -- uploads, telemetry, coverage ----------------------------------------------------

    @recording_call
    def log_upload_progress(self, vehicle: str, sent: int, total: int, t_s: float) -> None:
        """``sent`` of ``total`` mission items have been transferred to ``vehicle``."""
        method = "log_upload_progress"
        checks.name(method, "vehicle", vehicle)
        total = checks.non_negative_int(method, "total", total)
        sent = checks.non_negative_int(method, "sent", sent)
        if total == 0 or sent > total:
            raise RecordingError(f"{method}: sent={sent} of total={total} items; total must "
                                 "be > 0 and sent <= total")
        self._append_series(schema.upload_progress_path(vehicle), schema.TIMELINE_TIME,
                            self._time(method, t_s), sent / total,
                            style_as=(vehicle, vehicle, 2.0))

    @recording_call
    def log_upload_result(self, vehicle: str, verified: bool, attempts: int,
                          error: str | None, t_s: float) -> None:
        """How ``vehicle``'s upload ended: verified by read-back or not, after how many
        attempts, and the last error. Also writes an event line (ERROR if not verified)."""
        method = "log_upload_result"
        checks.name(method, "vehicle", vehicle)
        if not isinstance(verified, bool):
            raise RecordingError(f"{method}: verified={verified!r} must be True or False")
        attempts = checks.non_negative_int(method, "attempts", attempts)
        if error is not None:
            checks.text(method, "error", error)
        t = self._time(method, t_s)
        buffer = self._series.get(schema.upload_progress_path(vehicle))
        if buffer is not None:
            buffer.send(self._stream)
        self._log_at(t, schema.upload_result_path(vehicle), rr.AnyValues(
            verified=verified, attempts=attempts, error=error or ""))
        plural = "attempt" if attempts == 1 else "attempts"
        if verified:
            self._event(t, "INFO", f"{vehicle}: mission uploaded and verified "
                                   f"({attempts} {plural})")
        else:
            self._event(t, "ERROR", f"{vehicle}: upload not verified after {attempts} "
                                    f"{plural}: {error or 'no error given'}")

    @recording_call
    def log_telemetry(self, vehicle: str, t_s: float, latitude_deg: float, longitude_deg: float,
                      relative_altitude_m: float, ground_speed_m_s: float,
                      battery_percent: float | None, current_item: int | None) -> None:
        """One telemetry sample of ``vehicle``; the position also extends its flown track.

        ``battery_percent`` and ``current_item`` may be None (or -1, MAVLink's "unknown")
        and are then left out of their plots.
        """
        method = "log_telemetry"
        streams = self._vehicles.get(vehicle)
        if streams is None:
            checks.name(method, "vehicle", vehicle)
            streams = self._vehicle_streams(vehicle)
        t = self._time(method, t_s)
        latitude = checks.latitude(method, "latitude_deg", latitude_deg)
        longitude = checks.longitude(method, "longitude_deg", longitude_deg)
        altitude_m = checks.finite(method, "relative_altitude_m", relative_altitude_m)
        speed_m_s = checks.finite(method, "ground_speed_m_s", ground_speed_m_s)
        streams.altitude.append(t, altitude_m)
        streams.speed.append(t, speed_m_s)
        if battery_percent is not None and battery_percent != -1:
            streams.battery.append(t, checks.in_range(method, "battery_percent",
                                                      battery_percent, 0.0, 100.0))
        if current_item is not None and current_item != -1:
            streams.item.append(t, checks.non_negative_int(method, "current_item",
                                                           current_item))
        streams.track.append(t, latitude, longitude)
        flight = streams.flight
        flight[0].append(t)
        flight[1].append(latitude)
        flight[2].append(longitude)
        flight[3].append(altitude_m)
        flight[4].append(speed_m_s)
        self._telemetry_samples += 1
        if len(streams.track) >= self._batch_rows:
            streams.send(self._stream)

    @recording_call
    def log_coverage(self, t_s: float, covered_fraction: float) -> None:
        """The fraction of the survey area covered by the flown tracks so far."""
        self._append_series(schema.COVERED_FRACTION, schema.TIMELINE_TIME,
                            self._time("log_coverage", t_s),
                            checks.in_range("log_coverage", "covered_fraction",
                                            covered_fraction, 0.0, 1.0 + 1e-9,
                                            "pass a fraction, not percent"))


def _ring_key(ring: np.ndarray) -> frozenset[tuple[float, float]]:
    """A ring's vertices to the centimetre, whatever vertex it starts at."""
    return frozenset((round(float(lat), 7), round(float(lon), 7)) for lat, lon in ring[:, :2])
