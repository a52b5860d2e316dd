"""The saved layout reads without help: every logged entity is in some view, the legend
names the vehicles' colours, the drawing styles tell things apart, the negotiation is on
the run's time timeline, and events are stamped when they happened."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from fleet.recording import Recorder, format_review, read_run, schema
from fleet.recording.blueprint import shown_by, view_contents
from fleet.recording.rrd_reader import load_recording

LAT, LON = 40.45, -3.745
M_LAT = 111_320.0
M_LON = M_LAT * math.cos(math.radians(LAT))
NAMES = ("hexa", "quad")


def at(east_m: float, north_m: float) -> tuple[float, float]:
    return LAT + north_m / M_LAT, LON + east_m / M_LON


def record(path: Path) -> None:
    """A small run that logs every kind of entity the recorder has."""
    with Recorder(path) as recorder:
        recorder.log_run_info("run", "layout", [{"name": n, "swath_m": 20.0} for n in NAMES],
                              4, "ground")
        recorder.log_area([at(0, 0), at(200, 0), at(200, 100), at(0, 100)],
                          [[at(90, 40), at(110, 40), at(110, 60), at(90, 60)]])
        recorder.log_no_fly_zone("quad", [at(20, 20), at(40, 20), at(40, 40), at(20, 40)])
        for step in range(6):
            recorder.log_negotiation_step(step, NAMES[step % 2],
                                          {"hexa": 0.6 - 0.02 * step, "quad": 0.5 - 0.01 * step},
                                          {"hexa": 0.5, "quad": 0.5}, 0.98, 0.05, 0.01,
                                          "counteroffer", t_s=0.1 + 0.01 * step)
        recorder.log_agreement({"hexa": 0.52, "quad": 0.48}, {"hexa": 0.5, "quad": 0.5},
                               {"hexa": 0.5, "quad": 0.5}, 6, "agreed", t_s=0.2)
        for index, name in enumerate(NAMES):
            x0 = 100.0 * index
            piece = [at(x0, 0), at(x0 + 100, 0), at(x0 + 100, 100), at(x0, 100)]
            recorder.log_sub_area(name, [piece], t_s=0.3)
            lanes = [(*at(x0 + 10, y), 30.0) for y in (10, 30)] + \
                [(*at(x0 + 90, y), 30.0) for y in (30, 10)]
            recorder.log_mission(name, lanes, 7, 300.0, 40.0, t_s=0.3)
            recorder.log_upload_progress(name, 7, 7, 0.5)
            recorder.log_upload_result(name, True, 1, None, 0.6)
        for sample in range(60):
            for index, name in enumerate(NAMES):
                recorder.log_telemetry(name, 1.0 + 0.1 * sample, *at(100 * index + 10 + sample,
                                                                     10.0), 30.0, 10.0, 90.0, 2)
        recorder.log_coverage(7.0, 0.4)
        recorder.log_event(7.0, "INFO", "survey stopped")
        recorder.log_summary({"covered_fraction": 0.4})


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("layout") / "layout.rrd"
    record(path)
    return path


def _chunks(path: Path) -> dict[str, list]:
    chunks: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk)
    return chunks


def _first(chunks: dict[str, list], path: str, column: str) -> list:
    for chunk in chunks[path]:
        batch = chunk.to_record_batch()
        if column in batch.schema.names:
            return batch.column(column).to_pylist()
    raise AssertionError(f"{path} has no {column}")


def test_every_logged_entity_is_shown_by_a_view_of_the_saved_blueprint(recorded):
    review = read_run(recorded)
    views = view_contents()
    # The table the check uses is the layout the file holds (each view once).
    assert sorted(review.blueprint_views) == sorted((cls, name) for cls, name, _ in views)
    entities = [path for path in review.entity_paths if not path.startswith("/__")]
    assert len(entities) > 30
    assert {schema.RUN_LEGEND, schema.PLAN_VS_FLOWN, schema.MAP_HOLES, schema.MAP_GAPS,
            schema.agreed_share_path("quad"), schema.RUN_INFO} <= set(entities)
    unshown = [path for path in entities if shown_by(path, views) is None]
    assert unshown == []
    assert shown_by(schema.RUN_SUMMARY, views) == "Run summary"
    assert shown_by(schema.mission_stats_path("hexa"), views) == "Run tables"
    assert shown_by("/not/logged/by/us", views) is None


def test_negotiation_is_on_the_time_timeline_too(recorded):
    chunks = _chunks(recorded)
    for path in (schema.claimed_share_path("hexa"), schema.NEG_G_OVER_DIM_T,
                 schema.NEG_MESSAGES, schema.agreed_share_path("quad")):
        temporal = [c for c in chunks[path] if not c.is_static]
        assert temporal and all(set(c.timeline_names) == {schema.TIMELINE_TIME,
                                                          schema.TIMELINE_STEP}
                                for c in temporal), path
    negotiation = read_run(recorded).negotiation
    # From the first step to the last (the agreement row is stamped when it was logged).
    assert negotiation.time_span_s == (pytest.approx(0.1), pytest.approx(0.15))
    assert negotiation.agreements[0].t_s == pytest.approx(0.2)


def test_legend_names_each_vehicle_colour_and_whose_zone(recorded):
    # The latest legend (it is logged again as zones and shares come in).
    legend = load_recording(recorded).entity(schema.RUN_LEGEND).latest_static()[
        "TextDocument:text"][0]
    assert "| hexa | blue | agreed share 0.520 |" in legend
    assert "| quad | orange | agreed share 0.480; 1 private no-fly zone (dashed, orange) |" \
        in legend
    for words in ("survey area's boundary", "a hole in the area", "its piece",
                  "planned path", "the track it flew", "own private no-fly zone", "a gap"):
        assert words in legend


def _rgba(packed: int) -> tuple[int, int, int, int]:
    return tuple((packed >> shift) & 0xFF for shift in (24, 16, 8, 0))  # type: ignore[return-value]


def test_styles_tell_things_apart(recorded):
    chunks = _chunks(recorded)

    def style(path: str) -> tuple[tuple[int, int, int, int], float]:
        # The first row's first (only) colour and radius.
        color = _rgba(_first(chunks, path, "GeoLineStrings:colors")[0][0])
        # UI-point radii are stored negative (scene units are positive).
        return color, abs(_first(chunks, path, "GeoLineStrings:radii")[0][0])

    area, area_radius = style(schema.MAP_AREA)
    hole, _ = style(schema.MAP_HOLES)
    assert sum(area[:3]) > 600 and area_radius >= 3.0  # light and thick on a dark map
    assert hole != area
    plan, plan_radius = style(schema.mission_path_path("quad"))
    track, track_radius = style(schema.track_segment_path("quad", 0))
    piece, _ = style(schema.sub_area_path("quad"))
    zone, _ = style(schema.no_fly_path("quad"))
    assert track_radius < plan_radius and track[3] < 255 and track[:3] != plan[:3]
    assert piece[3] < 128  # a faint band
    assert zone[:3] == plan[:3]  # the owner's colour: its own zone, not a violation
    assert len(_first(chunks, schema.no_fly_path("quad"), "GeoLineStrings:line_strings")[0]) \
        > 4  # dashes
    assert read_run(recorded).no_fly_zones == {"quad": 1}
    gap, _ = style(schema.MAP_GAPS)
    assert gap[:3] == schema.GAP_COLOR


def test_review_labels_agreed_and_last_claimed_shares(recorded):
    text = format_review(read_run(recorded))
    assert "agreed last claim" in " ".join(text.split())
    row = next(line.split() for line in text.splitlines() if line.strip().startswith("quad")
               and "0.480" in line)
    assert row[:3] == ["quad", "0.480", "0.450"]  # agreed after the repair, last claim
    assert "after the repair" in text


def test_run_aborted_is_stamped_when_it_happened(tmp_path):
    path = tmp_path / "aborted.rrd"
    with pytest.raises(RuntimeError), Recorder(path) as recorder:
        recorder.log_run_info("run", "f", [{"name": "a"}], 1, "ground")
        recorder.log_event(0.0, "INFO", "started")
        while recorder.elapsed_s() < 0.3:  # the run goes on for a while, logging nothing
            time.sleep(0.01)
        raise RuntimeError("link lost")
    aborted = read_run(path).faults[-1]
    assert aborted.text == "run aborted: RuntimeError: link lost"
    assert aborted.t_s is not None and aborted.t_s >= 0.3


def test_a_step_without_a_time_is_stamped_now(tmp_path):
    path = tmp_path / "now.rrd"
    with Recorder(path) as recorder:
        recorder.log_run_info("plan", "f", [{"name": "a"}, {"name": "b"}], 1, "ground")
        while recorder.elapsed_s() < 0.2:
            time.sleep(0.01)
        recorder.log_negotiation_step(0, "a", {"a": 0.5, "b": 0.5}, {}, 1.0, 0.0, 0.0, "offer")
        recorder.log_agreement({"a": 0.5, "b": 0.5}, {}, {}, 1, "agreed", t_s=0.0)
    negotiation = read_run(path).negotiation
    first, last = negotiation.time_span_s
    assert first >= 0.2
    # An agreement is never stamped before the step that led to it.
    assert negotiation.agreements[0].t_s == pytest.approx(first)
    assert np.isfinite(last)
