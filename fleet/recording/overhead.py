"""How much a run pays for being recorded.

Drives a :class:`Recorder` with a run's worth of realistic data (negotiation messages,
lawnmower missions, upload progress per item, telemetry at a fixed rate along the
missions, coverage, events) and measures the time spent: in the calling thread (what the
run waits for), and the whole process's CPU time including Rerun's background encoder
and writer threads, beside the CPU time of producing the same values without recording.

    python -m fleet.recording.overhead                 # 4 vehicles, 20-minute survey
    python -m fleet.recording.overhead --json --vehicles 8 --flight-s 1800

Every real run also measures itself: the recorder keeps the time spent inside its calls
and stores it in the file (``/run/recorder``); ``fleet review`` prints it as a fraction
of the run's wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fleet.recording.recorder import Recorder

_M_PER_DEG_LAT = 111_320.0


class _NullRecorder:
    """Accepts every call and does nothing: the cost of producing the values alone."""

    def __getattr__(self, name: str) -> Callable[..., None]:
        return lambda *args, **kwargs: None


def _lawnmower(center_lat: float, center_lon: float, offset_m: float, width_m: float,
               height_m: float, spacing_m: float, altitude_m: float) -> np.ndarray:
    """Waypoints (lat, lon, alt) of a lawnmower over a rectangle east of ``offset_m``."""
    m_per_deg_lon = _M_PER_DEG_LAT * math.cos(math.radians(center_lat))
    rows = max(2, int(height_m / spacing_m))
    points = []
    for row in range(rows):
        north = -height_m / 2 + row * spacing_m
        xs = (offset_m, offset_m + width_m) if row % 2 == 0 else (offset_m + width_m, offset_m)
        for east in xs:
            points.append((center_lat + north / _M_PER_DEG_LAT,
                           center_lon + east / m_per_deg_lon, altitude_m))
    return np.asarray(points)


def synthetic_run(recorder: Any, *, vehicles: int = 4, negotiation_steps: int = 240,
                  waypoints_per_mission: int = 400, telemetry_rate_hz: float = 10.0,
                  flight_s: float = 1200.0, seed: int = 0) -> int:
    """Feed ``recorder`` a plausible survey run; returns the number of recorder calls."""
    rng = np.random.default_rng(seed)
    names = [f"uav{index}" for index in range(vehicles)]
    calls = 0
    recorder.log_run_info("demo", "overhead", [{"name": n, "cruise_speed_m_s": 8.0 + 4 * i}
                                               for i, n in enumerate(names)], seed, "ground")
    center_lat, center_lon = 40.4168, -3.7038
    half = 500.0 / _M_PER_DEG_LAT
    recorder.log_area([(center_lat - half, center_lon - half), (center_lat + half,
                      center_lon - half), (center_lat + half, center_lon + half),
                       (center_lat - half, center_lon + half)])
    recorder.log_no_fly_zone(names[0], [(center_lat, center_lon), (center_lat + 0.001,
                             center_lon), (center_lat + 0.001, center_lon + 0.001)])
    calls += 3
    capability = rng.uniform(0.5, 1.0, vehicles)
    capability /= capability.sum()
    claimed = np.ones(vehicles)
    for step in range(negotiation_steps):
        # Claims shrink geometrically towards the predicted shares, as in the paper.
        claimed = capability + (claimed - capability) * 0.97
        shares = {n: float(min(1.0, c)) for n, c in zip(names, claimed, strict=True)}
        recorder.log_negotiation_step(
            step, names[step % vehicles], shares, dict(zip(names, capability.tolist(),
                                                           strict=True)),
            0.97 + 0.02 * rng.random(), float(max(0.0, claimed.sum() - 1.0)) / vehicles,
            0.01 * rng.random(), "counteroffer" if step % 7 else "offer")
        calls += 1
    final = dict(zip(names, capability.tolist(), strict=True))
    recorder.log_agreement(final, final, final, negotiation_steps, "agreed", t_s=0.5)
    calls += 1
    spacing = 1000.0 / (waypoints_per_mission / 2)
    missions = []
    for index, name in enumerate(names):
        waypoints = _lawnmower(center_lat, center_lon, -500.0 + index * 1000.0 / vehicles,
                               1000.0 / vehicles, 1000.0, spacing, 40.0)
        missions.append(waypoints)
        recorder.log_sub_area(name, [waypoints[[0, 1, -1, -2], :2]], t_s=0.5)
        recorder.log_mission(name, waypoints, len(waypoints) + 2, 12_000.0, flight_s, t_s=0.5)
        calls += 2
    for index, name in enumerate(names):
        total = len(missions[index]) + 2
        for sent in range(1, total + 1):
            recorder.log_upload_progress(name, sent, total, 1.0 + sent * 0.002)
        recorder.log_upload_result(name, True, 1, None, 1.0 + total * 0.002)
        calls += total + 1
    samples = int(flight_s * telemetry_rate_hz)
    for sample in range(samples):
        t_s = 5.0 + sample / telemetry_rate_hz
        progress = sample / samples
        for index, name in enumerate(names):
            waypoints = missions[index]
            position = progress * (len(waypoints) - 1)
            low = int(position)
            high = min(low + 1, len(waypoints) - 1)
            lat, lon, alt = waypoints[low] + (waypoints[high] - waypoints[low]) * (position - low)
            recorder.log_telemetry(name, t_s, float(lat), float(lon), float(alt), 10.0,
                                   100.0 - 60.0 * progress, low + 1)
            calls += 1
        if sample % int(telemetry_rate_hz) == 0:
            recorder.log_coverage(t_s, min(1.0, progress))
            calls += 1
    recorder.log_event(5.0 + flight_s, "INFO", "all vehicles finished their missions")
    recorder.log_summary({"covered_fraction": 1.0, "vehicles": vehicles})
    return calls + 2


def measure(folder: Path, **workload: Any) -> dict[str, float]:
    """Record the synthetic run into ``folder`` and return the cost figures."""
    start_cpu = time.process_time()
    synthetic_run(_NullRecorder(), **workload)
    generate_cpu_s = time.process_time() - start_cpu

    path = folder / "overhead.rrd"
    start_wall = time.perf_counter()
    start_cpu = time.process_time()
    recorder = Recorder(path)
    calls = synthetic_run(recorder, **workload)
    recorder.close()
    wall_s = time.perf_counter() - start_wall
    cpu_s = time.process_time() - start_cpu
    recording_cpu_s = max(0.0, cpu_s - generate_cpu_s)
    return {
        "calls": float(calls),
        "telemetry_samples": float(recorder.telemetry_samples),
        "caller_busy_s": recorder.busy_s,
        "caller_busy_us_per_call": 1e6 * recorder.busy_s / calls,
        "process_cpu_recording_s": recording_cpu_s,
        "process_cpu_us_per_call": 1e6 * recording_cpu_s / calls,
        "wall_s": wall_s,
        "file_bytes": float(path.stat().st_size),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Measure the cost of recording a run.")
    parser.add_argument("--vehicles", type=int, default=4)
    parser.add_argument("--negotiation-steps", type=int, default=240)
    parser.add_argument("--waypoints", type=int, default=400)
    parser.add_argument("--telemetry-hz", type=float, default=10.0)
    parser.add_argument("--flight-s", type=float, default=1200.0,
                        help="simulated survey duration (run time, seconds)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        figures = measure(Path(folder), vehicles=args.vehicles,
                          negotiation_steps=args.negotiation_steps,
                          waypoints_per_mission=args.waypoints,
                          telemetry_rate_hz=args.telemetry_hz, flight_s=args.flight_s)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        for key, value in figures.items():
            print(f"{key:>28}: {value:,.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
