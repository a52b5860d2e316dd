"""tools/bench_flight.py end to end: plan, upload over MAVLink, fly, measure."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
KEYS = {"vehicle", "airframe", "planned_coverage", "flown_coverage", "cross_track_p50_m",
        "cross_track_p95_m", "predicted_s", "flown_s", "time_ratio", "ended"}

pytestmark = pytest.mark.slow


def _bench(*args: str, timeout_s: float = 600.0) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, str(ROOT / "tools" / "bench_flight.py"), *args],
                          capture_output=True, text=True, env=env, timeout=timeout_s, check=False)


def _port_free(port: int) -> bool:
    with socket.socket() as probe:
        return probe.connect_ex(("127.0.0.1", port)) != 0


@pytest.fixture(scope="module")
def rows() -> list[dict[str, Any]]:
    done = _bench("--json", "--fields", "1", "--time-scale", "100", "--seed", "3")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)["vehicles"]


@pytest.mark.slow
def test_bench_flight_reports_every_vehicle_and_the_wing_that_strays(rows: list) -> None:
    assert {r["airframe"] for r in rows} == {"multirotor/ardupilot", "multirotor/px4",
                                             "fixed_wing/ardupilot"}
    for r in rows:
        assert r.keys() >= KEYS
        assert 0.0 <= r["flown_coverage"] <= 1.0 and r["flown_s"] > 0
    copters = [r for r in rows if r["airframe"].startswith("multirotor")]
    wing = next(r for r in rows if r["airframe"].startswith("fixed_wing"))
    assert all(r["ended"] == "landed" and r["flown_coverage"] >= 0.995 for r in copters)
    # A fixed wing's mission ends with a landing by default (README: `end`); ArduPlane's
    # RTL would circle home for good.
    assert wing["ended"] == "landed"
    # A wing cannot follow the lines as a multirotor does: its track strays further.
    assert wing["cross_track_p95_m"] > max(r["cross_track_p95_m"] for r in copters)


@pytest.mark.slow
def test_every_vehicle_covers_its_piece_in_flight_within_the_predicted_time(rows: list) -> None:
    """Issue 8's floors in the simulator: ≥ 99.5 % of each piece flown, time within 10 %,
    every run ended on its own."""
    for r in rows:
        assert r["ended"] in ("landed", "loiter_home"), r
        assert r["flown_coverage"] >= 0.995, r
        assert 0.9 <= r["time_ratio"] <= 1.1, r


def test_bench_flight_rejects_bad_arguments_in_one_line() -> None:
    done = _bench("--fields", "0")
    assert done.returncode == 2 and "--fields must be >= 1" in done.stderr


def test_bench_flight_names_a_missing_sitl_binary_in_one_line(tmp_path: Path) -> None:
    done = _bench("--sitl-arduplane", str(tmp_path / "arduplane"))
    assert done.returncode == 2 and "no such file" in done.stderr.splitlines()[-1]


@pytest.mark.sitl
@pytest.mark.timeout(1000)
@pytest.mark.skipif(not os.environ.get("FLEET_SITL_ARDUPLANE"),
                    reason="set FLEET_SITL_ARDUPLANE to a stock ArduPlane SITL binary")
def test_the_wing_mission_on_a_real_arduplane_sitl_meets_the_issue_floor() -> None:
    """Issue 8's real-SITL floor: ≥ 99 % of the piece, cross-track p95 ≤ 10 m along passes,
    ended on its own (FLEET_SITL_ARDUPLANE_DEFAULTS as in test_sitl_ardupilot.py)."""
    instance = next(i for i in range(30, 60) if _port_free(5760 + 10 * i))
    args = ["--json", "--fields", "1", "--seed", "3", "--time-scale", "100",
            "--sitl-arduplane", os.environ["FLEET_SITL_ARDUPLANE"],
            "--sitl-instance", str(instance)]
    if os.environ.get("FLEET_SITL_ARDUPLANE_DEFAULTS"):
        args += ["--sitl-defaults", os.environ["FLEET_SITL_ARDUPLANE_DEFAULTS"]]
    done = _bench(*args, timeout_s=900.0)
    assert done.returncode == 0, done.stderr
    real = next(r for r in json.loads(done.stdout)["vehicles"] if r["vehicle"].endswith("@sitl"))
    assert real["ended"] == "landed", real
    assert real["flown_coverage"] >= 0.99, real
    assert real["pass_cross_track_p95_m"] <= 10.0, real


def test_bench_flight_names_a_missing_arducopter_binary_in_one_line(tmp_path: Path) -> None:
    done = _bench("--sitl-arducopter", str(tmp_path / "arducopter"))
    last = done.stderr.splitlines()[-1]
    assert done.returncode == 2 and "--sitl-arducopter" in last and "no such file" in last


@pytest.mark.sitl
@pytest.mark.timeout(1000)
@pytest.mark.skipif(not os.environ.get("FLEET_SITL_ARDUCOPTER"),
                    reason="set FLEET_SITL_ARDUCOPTER to a stock ArduCopter SITL binary")
def test_the_copter_mission_on_a_real_arducopter_sitl_meets_the_issue_floor() -> None:
    """Issue 8's real-SITL floor for copters: ≥ 99.9 % of the piece and within 10 % of the
    predicted time, landed on its own (stock copter.parm, 4x speed-up)."""
    instance = next(i for i in range(30, 60) if _port_free(5760 + 10 * i))
    done = _bench("--json", "--fields", "1", "--seed", "3", "--time-scale", "100",
                  "--sitl-arducopter", os.environ["FLEET_SITL_ARDUCOPTER"],
                  "--sitl-instance", str(instance), timeout_s=900.0)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)["vehicles"]
    real = next(r for r in rows if r["vehicle"] == "copter@sitl")
    ours = next(r for r in rows if r["vehicle"] == "copter")
    print(json.dumps({"ours": ours, "real": real}))
    assert real["ended"] == "landed", real
    assert real["flown_coverage"] >= 0.999, real
    assert 0.9 <= real["time_ratio"] <= 1.1, real
