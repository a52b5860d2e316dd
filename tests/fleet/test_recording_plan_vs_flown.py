"""Planned against flown, from a simulated flight with a known lateral offset.

The flight is generated here, not flown by the simulator: it follows the planned lawnmower
at a constant speed, shifted sideways by ``OFFSET_M`` (with seeded noise), climbs first
and lands last, and leaves its last lane unflown, so every figure has a known answer.
It is recorded with the Recorder and read back from the .rrd as ``fleet review`` does.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fleet.recording import Recorder, format_review, read_run, schema

CENTER_LAT, CENTER_LON = 40.45, -3.745
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(CENTER_LAT))
OFFSET_M = 6.0  # the injected lateral error: every lane flown 6 m north of its plan
NOISE_M = 0.3
SWATH_M = 30.0
LANES = 8
LANE_LENGTH_M = 400.0
ALTITUDE_M = 40.0
SPEED_M_S = 10.0
RATE_HZ = 5.0
CLI = [sys.executable, "-c", "import sys; from fleet.cli import main; sys.exit(main())"]


def latlon(east_m: float, north_m: float) -> tuple[float, float]:
    return CENTER_LAT + north_m / M_PER_DEG_LAT, CENTER_LON + east_m / M_PER_DEG_LON


def planned_m() -> np.ndarray:
    """Lanes along x, SWATH_M apart, the first at y = SWATH_M / 2."""
    points = []
    for lane in range(LANES):
        y = SWATH_M / 2 + lane * SWATH_M
        xs = (0.0, LANE_LENGTH_M) if lane % 2 == 0 else (LANE_LENGTH_M, 0.0)
        points += [(xs[0], y), (xs[1], y)]
    return np.asarray(points)


def flown_m(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) samples and altitudes: climb at the first waypoint, the lanes offset by
    OFFSET_M, the last lane left out, then a descent where it stopped."""
    path = planned_m()[:-2] + (0.0, OFFSET_M)
    step_m = SPEED_M_S / RATE_HZ
    samples = []
    for start, end in zip(path[:-1], path[1:], strict=True):
        count = max(1, int(np.hypot(*(end - start)) / step_m))
        for k in range(count):
            samples.append(start + (end - start) * k / count)
    samples.append(path[-1])
    xy = np.asarray(samples) + rng.normal(0.0, NOISE_M, (len(samples), 2))
    climb = np.repeat(xy[:1], 10, axis=0)
    descent = np.repeat(xy[-1:], 10, axis=0)
    altitudes = np.concatenate([np.linspace(0.0, ALTITUDE_M, 10), np.full(len(xy), ALTITUDE_M),
                                np.linspace(ALTITUDE_M, 0.0, 10)])
    return np.vstack([climb, xy, descent]), altitudes


def record(path: Path, *, close: bool = True) -> Recorder:
    rng = np.random.default_rng(11)
    recorder = Recorder(path)
    recorder.log_run_info("run", "offset", [{"name": "quad", "swath_m": SWATH_M}], 3,
                          "ground")
    area = [latlon(0, 0), latlon(LANE_LENGTH_M, 0), latlon(LANE_LENGTH_M, LANES * SWATH_M),
            latlon(0, LANES * SWATH_M)]
    recorder.log_area(area)
    recorder.log_sub_area("quad", [area], t_s=0.5)
    waypoints = [(*latlon(x, y), ALTITUDE_M) for x, y in planned_m()]
    recorder.log_mission("quad", waypoints, len(waypoints) + 3, 3400.0, 360.0, t_s=0.5)
    xy, altitudes = flown_m(rng)
    for index, ((x, y), altitude) in enumerate(zip(xy, altitudes, strict=True)):
        recorder.log_telemetry("quad", 1.0 + index / RATE_HZ, *latlon(x, y), float(altitude),
                               SPEED_M_S, 90.0, index // 10)
    if close:
        recorder.close()
    else:
        recorder.flush()
    return recorder


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("offset") / "offset.rrd"
    record(path)
    return path


def test_cross_track_error_is_the_injected_offset(recorded):
    quad = read_run(recorded).plan_vs_flown.vehicles["quad"]
    assert quad.cross_track_median_m == pytest.approx(OFFSET_M, abs=0.5)
    assert quad.cross_track_p95_m == pytest.approx(OFFSET_M, abs=1.5)
    assert quad.cross_track_p95_m >= quad.cross_track_median_m
    assert quad.survey_samples > 0.9 * (LANES - 1) * LANE_LENGTH_M / (SPEED_M_S / RATE_HZ)


def test_flight_time_coverage_of_the_piece_and_the_gap(recorded):
    result = read_run(recorded).plan_vs_flown
    quad = result.vehicles["quad"]
    assert quad.predicted_flight_time_s == 360.0
    flown_path_m = (LANES - 1) * LANE_LENGTH_M + (LANES - 2) * SWATH_M
    # Airborne from the end of the climb to the start of the descent (the recording's
    # clock; the speeds agree with the distances, so no other clock is claimed).
    assert quad.flown_flight_time_s == pytest.approx(flown_path_m / SPEED_M_S, rel=0.05)
    assert quad.vehicle_clock_ratio == pytest.approx(1.0, abs=0.05)
    assert quad.flown_flight_time_vehicle_s == quad.flown_flight_time_s
    # Seven of eight lanes flown, each sweeping one swath, all shifted north by the
    # offset: they cover y in [OFFSET_M, OFFSET_M + 7 swaths] of the piece's 8 swaths.
    assert quad.piece_area_m2 == pytest.approx(LANES * SWATH_M * LANE_LENGTH_M, rel=5e-3)
    assert quad.covered_fraction_of_piece == pytest.approx((LANES - 1) / LANES, abs=0.01)
    # Left uncovered: the unflown lane's strip less the offset, and the offset's strip
    # along the southern edge.
    assert [gap.area_m2 for gap in result.gaps] == pytest.approx(
        [(SWATH_M - OFFSET_M) * LANE_LENGTH_M, OFFSET_M * LANE_LENGTH_M], rel=0.05)
    north_gap, south_gap = result.gaps
    assert north_gap.centroid_latlon[0] > south_gap.centroid_latlon[0]
    assert result.gaps_area_m2 == pytest.approx(sum(g.area_m2 for g in result.gaps))


def test_in_the_recording_the_text_and_the_json(recorded, tmp_path):
    review = read_run(recorded)
    # Drawn on the map and written as a document beside it.
    assert schema.MAP_GAPS in review.entity_paths
    assert schema.PLAN_VS_FLOWN in review.entity_paths
    text = format_review(review)
    assert "planned against flown:" in text
    section = text.split("planned against flown:")[1].splitlines()
    quad = review.plan_vs_flown.vehicles["quad"]
    assert section[2].split()[:4] == ["quad", f"{quad.cross_track_median_m:.1f}", "/",
                                      f"{quad.cross_track_p95_m:.1f}"]
    assert section[3].startswith("  gaps: 2, ") and " m² in all" in section[3]
    result = subprocess.run([*CLI, "review", str(recorded), "--json"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)["plan_vs_flown"]
    assert data["vehicles"]["quad"]["cross_track_median_m"] == pytest.approx(OFFSET_M, abs=0.5)
    assert data["gaps"][0]["area_m2"] > 0 and data["gaps_area_m2"] > 0


def test_a_recording_not_closed_gives_the_same_figures(recorded, tmp_path):
    """A killed run's .rrd.part has no stored comparison: it is computed from the file."""
    part_recorder = record(tmp_path / "open.rrd", close=False)
    try:
        computed = read_run(part_recorder.part_path)
        assert not computed.complete
        assert schema.PLAN_VS_FLOWN not in computed.entity_paths
        stored = read_run(recorded).plan_vs_flown
        mine = computed.plan_vs_flown
        for name in ("cross_track_median_m", "cross_track_p95_m", "covered_fraction_of_piece",
                     "flown_flight_time_s"):
            assert getattr(mine.vehicles["quad"], name) == pytest.approx(
                getattr(stored.vehicles["quad"], name), rel=1e-6), name
        assert [g.area_m2 for g in mine.gaps] == pytest.approx([g.area_m2 for g in stored.gaps])
    finally:
        part_recorder.close()
