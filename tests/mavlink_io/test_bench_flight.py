"""tools/bench_flight.py end to end: plan, upload over MAVLink, fly, measure."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
KEYS = {"vehicle", "airframe", "planned_coverage", "flown_coverage", "cross_track_p50_m",
        "cross_track_p95_m", "predicted_s", "flown_s", "time_ratio", "ended"}

pytestmark = pytest.mark.slow


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, str(ROOT / "tools" / "bench_flight.py"), *args],
                          capture_output=True, text=True, env=env, timeout=600, check=False)


@pytest.fixture(scope="module")
def rows() -> list[dict[str, Any]]:
    done = _bench("--json", "--fields", "1", "--time-scale", "100", "--seed", "3")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)["vehicles"]


def test_bench_flight_reports_every_vehicle_and_the_wing_that_strays(rows: list) -> None:
    assert {r["airframe"] for r in rows} == {"multirotor/ardupilot", "multirotor/px4",
                                             "fixed_wing/ardupilot"}
    for r in rows:
        assert r.keys() >= KEYS
        assert 0.0 <= r["flown_coverage"] <= 1.0 and r["flown_s"] > 0
    copters = [r for r in rows if r["airframe"].startswith("multirotor")]
    wing = next(r for r in rows if r["airframe"].startswith("fixed_wing"))
    assert all(r["ended"] == "landed" and r["flown_coverage"] >= 0.995 for r in copters)
    assert wing["ended"] == "loiter_home"  # ArduPlane's RTL: the run must count it as done
    # A wing cannot follow the lines as a multirotor does: its track strays further.
    assert wing["cross_track_p95_m"] > max(r["cross_track_p95_m"] for r in copters)


@pytest.mark.xfail(strict=True, reason="issue 8: today's plans give a wing no run-ins and "
                   "lane changes tighter than its turns, and every estimate leaves out "
                   "climbs, landings and S-curves (the planner's fix is flightmodel's); "
                   "when this passes, drop the xfail: these are the issue's floors")
def test_every_vehicle_covers_its_piece_in_flight_within_the_predicted_time(rows: list) -> None:
    for r in rows:
        assert r["flown_coverage"] >= 0.995, r
        assert 0.9 <= r["time_ratio"] <= 1.1, r


def test_bench_flight_rejects_bad_arguments_in_one_line() -> None:
    done = _bench("--fields", "0")
    assert done.returncode == 2 and "--fields must be >= 1" in done.stderr
