"""A run recorded with the Recorder, read back with Rerun's own reader, and checked."""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest
from pyproj import Geod
from rerun.chunk import RrdReader

from fleet.recording import Recorder, format_review, read_run, schema

CENTER_LAT, CENTER_LON = 40.4168, -3.7038
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(CENTER_LAT))
VEHICLES = [
    {"name": "alpha", "cruise_speed_m_s": 12.0, "swath_m": 40.0},
    {"name": "bravo", "cruise_speed_m_s": 6.0, "swath_m": 25.0, "config": Path("b.toml")},
    {"name": "hexa 2/β", "cruise_speed_m_s": 9.0, "swath_m": 30.0},  # needs escaping
]
NAMES = [v["name"] for v in VEHICLES]
SAMPLES = 600  # > 2 track segments of 256 points, > 2 batches of 256 rows
PREDICTED = {"alpha": 0.45, "bravo": 0.22, "hexa 2/β": 0.33}


def offset(east_m: float, north_m: float) -> tuple[float, float]:
    return CENTER_LAT + north_m / M_PER_DEG_LAT, CENTER_LON + east_m / M_PER_DEG_LON


def lawnmower(index: int) -> np.ndarray:
    points = []
    for row in range(10):
        xs = (index * 300.0, index * 300.0 + 280.0)
        for east in (xs if row % 2 == 0 else xs[::-1]):
            points.append((*offset(east, row * 30.0), 40.0 + index))
    return np.asarray(points)


def claimed_at(step: int) -> dict[str, float]:
    """Claims start at 1 (everything) and shrink towards the prediction."""
    return {name: share + (1.0 - share) * 0.9 ** step for name, share in PREDICTED.items()}


def record_run(path: Path) -> dict[str, list[tuple[float, float]]]:
    """A three-vehicle run with a renegotiation; returns each vehicle's flown positions."""
    flown: dict[str, list[tuple[float, float]]] = {name: [] for name in NAMES}
    with Recorder(path) as recorder:
        recorder.log_run_info("demo", "madrid-survey", VEHICLES, seed=7, mode="ground")
        recorder.log_area([offset(0, 0), offset(900, 0), offset(900, 300), offset(450, 150),
                           offset(0, 300)], [[offset(100, 50), offset(150, 50),
                                              offset(150, 80)]])
        recorder.log_no_fly_zone("bravo", [offset(500, 100), offset(550, 100),
                                           offset(550, 140), offset(500, 140)])
        for step in range(30):
            recorder.log_negotiation_step(
                step, NAMES[step % 3], claimed_at(step), PREDICTED, 0.97 + step * 0.0005,
                0.3 * 0.9 ** step, 0.02, "offer" if step == 0 else "counteroffer")
        recorder.log_agreement(claimed_at(29), PREDICTED, {"alpha": 0.44, "bravo": 0.23,
                                                           "hexa 2/β": 0.33}, 30, "agreed")
        for index, name in enumerate(NAMES):
            waypoints = lawnmower(index)
            recorder.log_sub_area(name, [[offset(index * 300, 0), offset(index * 300 + 290, 0),
                                          offset(index * 300 + 290, 290)]])
            recorder.log_mission(name, waypoints, len(waypoints) + 3, 3100.0 + index,
                                 400.0 + 10 * index)
        for index, name in enumerate(NAMES):
            total = len(lawnmower(index)) + 3
            for sent in range(1, total + 1):
                recorder.log_upload_progress(name, sent, total, 1.0 + 0.01 * sent)
        recorder.log_upload_result("alpha", True, 1, None, 2.0)
        recorder.log_upload_result("bravo", True, 2, None, 2.5)
        recorder.log_upload_result("hexa 2/β", False, 3, "MISSION_ACK timeout", 3.0)
        for sample in range(SAMPLES):
            t_s = 5.0 + 0.1 * sample
            for index, name in enumerate(("alpha", "bravo")):
                lat, lon = offset(index * 300 + sample * 0.5, 10.0 * math.sin(sample / 50))
                flown[name].append((lat, lon))
                battery = None if sample == 10 else (-1 if sample == 11 else 100 - sample / 20)
                recorder.log_telemetry(name, t_s, lat, lon, 40.0 + index, 8.0 + index,
                                       battery, sample // 20)
            if sample % 60 == 0:
                recorder.log_coverage(t_s, sample / SAMPLES)
        recorder.log_event(30.0, "WARN", "hexa 2/β: link silent for 3.0 s")
        recorder.log_event(33.0, "warning", "hexa 2/β lost; renegotiating its sub-area")
        for step in range(5):  # the renegotiation between the two left
            recorder.log_negotiation_step(step, ("alpha", "bravo")[step % 2],
                                          {"alpha": 0.7, "bravo": 0.3},
                                          {"alpha": 0.68, "bravo": 0.32}, 0.99, 0.01, 0.0,
                                          "counteroffer", t_s=33.2 + 0.1 * step)
        recorder.log_agreement({"alpha": 0.69, "bravo": 0.31}, {"alpha": 0.68, "bravo": 0.32},
                               {"alpha": 0.67, "bravo": 0.33}, 5, "agreed", t_s=34.0)
        recorder.log_mission("alpha", lawnmower(2)[:8], 11, 900.0, 120.0, t_s=34.5)
        recorder.log_coverage(70.0, 0.997)
        recorder.log_summary({"covered_fraction": 0.997, "lost": ["hexa 2/β"],
                              "output": Path("out/demo.rrd")})
    return flown


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("recording") / "demo.rrd"
    return path, record_run(path)


def test_file_is_closed_atomically_and_complete(recorded):
    path, _ = recorded
    assert path.is_file() and not path.with_name("demo.rrd.part").exists()
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    assert recording.application_id == schema.APPLICATION_ID
    assert len(reader.store()) > 0  # store() needs the footer a clean close writes


def test_only_the_two_timelines_and_the_schema_paths(recorded):
    path, _ = recorded
    timelines: set[str] = set()
    paths: set[str] = set()
    for chunk in RrdReader(path).stream():
        timelines |= set(chunk.timeline_names)
        paths.add(chunk.entity_path)
    assert timelines == {schema.TIMELINE_TIME, schema.TIMELINE_STEP}
    expected = {schema.RUN_INFO, schema.RUN_SUMMARY, schema.RUN_RECORDER, schema.MAP_AREA,
                schema.no_fly_path("bravo"), schema.NEG_G_OVER_DIM_T, schema.NEG_MESSAGES,
                schema.NEG_AGREEMENT, schema.COVERED_FRACTION, schema.EVENTS,
                schema.claimed_share_path("hexa 2/β"), schema.upload_progress_path("hexa 2/β"),
                schema.telemetry_path(schema.BATTERY_PERCENT, "bravo"),
                schema.track_segment_path("alpha", 2), schema.mission_path_path("hexa 2/β")}
    assert expected <= paths
    assert schema.track_segment_path("alpha", 3) not in paths  # 600 points: 3 segments


def test_telemetry_values_on_the_time_timeline(recorded):
    path, _ = recorded
    times, values = [], []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == schema.telemetry_path(schema.ALTITUDE_M, "bravo") \
                and not chunk.is_static:
            batch = chunk.to_record_batch().to_pydict()
            times += [t.total_seconds() for t in batch[schema.TIMELINE_TIME]]
            values += [v[0] for v in batch[schema.COL_SCALARS]]
    order = np.argsort(times)
    assert np.allclose(np.asarray(times)[order], 5.0 + 0.1 * np.arange(SAMPLES))
    assert np.allclose(np.asarray(values)[order], 41.0)


def test_blueprint_is_saved_with_every_view(recorded):
    review = read_run(recorded[0])
    assert review.has_blueprint
    classes = {cls for cls, _ in review.blueprint_views}
    assert classes == {"Map", "TimeSeries", "TextLog", "TextDocument", "Dataframe"}
    names = {name for _, name in review.blueprint_views}
    assert {"Survey map", "Legend", "Plan vs flown", "Events", "Altitude (m)", "Battery (%)",
            "Upload progress (fraction of items)"} <= names
    assert sum(cls == "TimeSeries" for cls, _ in review.blueprint_views) == 8


def test_review_run_info_and_map(recorded):
    review = read_run(recorded[0])
    assert review.complete
    assert (review.kind, review.fleet_name, review.mode, review.seed) == \
        ("demo", "madrid-survey", "ground", 7)
    assert review.vehicle_names == NAMES
    assert review.vehicles[1]["config"] == "b.toml"
    assert review.has_area and review.no_fly_zones == {"bravo": 1}
    assert review.sub_areas == sorted(NAMES)


def test_review_negotiation_rounds(recorded):
    negotiation = read_run(recorded[0]).negotiation
    assert negotiation.messages_count == 35
    assert negotiation.message_kinds == {"counteroffer": 34, "offer": 1}
    # The second round is laid after the first on the step timeline.
    assert negotiation.last_step == 30 + 5 - 1
    first, second = negotiation.agreements
    assert (first.round_index, first.steps, first.outcome) == (0, 30, "agreed")
    assert first.shares == pytest.approx(claimed_at(29))
    assert first.predicted == PREDICTED
    assert second.shares == {"alpha": 0.69, "bravo": 0.31} and second.t_s == 34.0
    # Rounds are kept apart: the last round's claims are among the two left, and each
    # round's claims are its own (a renegotiation divides what was left).
    assert negotiation.final_claimed_shares == {"alpha": 0.7, "bravo": 0.3}
    round_0, round_1 = negotiation.rounds
    assert round_0.final_claimed_shares == pytest.approx(claimed_at(29))
    assert (round_0.first_step, round_0.last_step, round_0.messages_count) == (0, 29, 30)
    assert (round_1.first_step, round_1.last_step, round_1.messages_count) == (30, 34, 5)
    assert round_1.claimed_sum == pytest.approx(1.0)
    assert round_1.agreement == second
    assert (round_1.first_t_s, round_1.last_t_s) == (pytest.approx(33.2), pytest.approx(33.6))
    assert negotiation.final_G_over_dim_T == 0.99
    assert negotiation.final_uncovered_fraction == 0.0


def test_review_missions_and_uploads(recorded):
    review = read_run(recorded[0])
    alpha = review.missions["alpha"]
    assert (alpha.items_count, alpha.waypoints_count, alpha.path_length_m, alpha.versions) == \
        (11, 8, 900.0, 2)
    hexa = review.missions["hexa 2/β"]
    assert (hexa.items_count, hexa.flight_time_s, hexa.versions) == (23, 420.0, 1)
    assert review.uploads["bravo"].verified is True and review.uploads["bravo"].attempts == 2
    failed = review.uploads["hexa 2/β"]
    assert (failed.verified, failed.attempts, failed.error) == (False, 3, "MISSION_ACK timeout")
    assert failed.progress_samples == 23 and failed.final_progress_fraction == 1.0


def test_review_flights_track_and_coverage(recorded):
    path, flown = recorded
    review = read_run(path)
    assert set(review.flights) == {"alpha", "bravo"}
    geod = Geod(ellps="WGS84")
    for name, flight in review.flights.items():
        assert flight.samples == SAMPLES and flight.track_points == SAMPLES
        lats, lons = zip(*flown[name], strict=True)
        expected_m = geod.line_length(lons, lats)
        assert flight.flown_distance_m == pytest.approx(expected_m, rel=5e-3)
        assert (flight.first_t_s, flight.last_t_s) == (5.0, pytest.approx(64.9))
        assert flight.min_battery_percent == pytest.approx(100 - 599 / 20)
        assert flight.last_current_item == 29
    assert review.covered_fraction == 0.997


def test_review_events_faults_and_summary(recorded):
    review = read_run(recorded[0])
    texts = [event.text for event in review.faults]
    assert "hexa 2/β: link silent for 3.0 s" in texts
    assert any("upload not verified after 3 attempts: MISSION_ACK timeout" in t for t in texts)
    assert {event.level for event in review.faults} == {"WARN", "ERROR"}
    assert sum("negotiation round" in event.text for event in review.events) == 2
    assert review.summary == {"covered_fraction": 0.997, "lost": ["hexa 2/β"],
                              "output": "out/demo.rrd"}
    assert 0.0 < review.recording_busy_s < review.recording_wall_s


def test_format_and_json(recorded):
    review = read_run(recorded[0])
    text = format_review(review)
    assert text.splitlines()[0] == "demo run of fleet 'madrid-survey' (negotiation ground, seed 7)"
    assert "NOT verified after 3 attempt(s): MISSION_ACK timeout" in text
    assert "coverage 99.7 %" in text and "  lost: ['hexa 2/β']" in text
    data = json.loads(review.to_json())
    assert data["negotiation"]["agreements"][0]["steps"] == 30
    assert data["uploads"]["alpha"]["verified"] is True
    assert data["faults_count"] == len(review.faults) == 3
    assert 0.0 < data["recording_overhead_fraction"] < 1.0


def test_concurrent_callers(tmp_path):
    path = tmp_path / "threads.rrd"
    with Recorder(path, batch_rows=16) as recorder:
        def fly(name: str) -> None:
            for sample in range(300):
                recorder.log_telemetry(name, sample * 0.2, 40.0 + sample * 1e-5, -3.7, 30.0,
                                       5.0, 90.0, sample)
                recorder.log_upload_progress(name, sample % 10 + 1, 10, sample * 0.2)

        threads = [threading.Thread(target=fly, args=(f"uav{i}",)) for i in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        recorder.log_run_info("run", "threads", [{"name": f"uav{i}"} for i in range(4)], None,
                              "onboard")
    review = read_run(path)
    assert {name: f.samples for name, f in review.flights.items()} == \
        {f"uav{i}": 300 for i in range(4)}
    assert all(u.progress_samples == 300 for u in review.uploads.values())
    assert review.seed is None and review.mode == "onboard"


def test_telemetry_call_stays_cheap(tmp_path):
    """Guard against un-batched logging: a telemetry call costs ~10 us as batched
    (python -m fleet.recording.overhead) and ~1.2 ms with batch_rows=1. Both are measured
    here side by side, so a loaded machine slows both alike (no wall-clock window)."""
    def per_call_s(name: str, **options: int) -> float:
        with Recorder(tmp_path / f"{name}.rrd", **options) as recorder:
            recorder.log_run_info("run", name, [{"name": "a"}], 1, "ground")
            for sample in range(600):
                recorder.log_telemetry("a", sample * 0.1, 40.0, -3.7, 30.0, 5.0, 90.0, 1)
            return recorder.busy_s / 601

    batched_s, unbatched_s = per_call_s("batched"), per_call_s("unbatched", batch_rows=1)
    assert batched_s < unbatched_s / 5
