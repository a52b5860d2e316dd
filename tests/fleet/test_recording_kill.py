"""A run killed from outside (SIGKILL: no close, no atexit, no flush) leaves a .rrd.part
that ``fleet review`` reads up to about the moment of the kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from fleet.recording import RecordingError, read_run
from fleet.recording.rrd_writer import DEFAULT_BATCH_ROWS

CLI = [sys.executable, "-c", "import sys; from fleet.cli import main; sys.exit(main())"]
# The writer logs forever (it never flushes or closes); the test kills it.
WRITER = textwrap.dedent("""
    import sys, time
    from fleet.recording import Recorder
    recorder = Recorder(sys.argv[1])
    recorder.log_run_info("run", "killed", [{"name": "quad", "swath_m": 20.0}], 5, "ground")
    recorder.log_area([(40.0, -3.7), (40.0, -3.69), (40.01, -3.69), (40.01, -3.7)])
    recorder.log_mission("quad", [(40.001, -3.699, 30.0), (40.001, -3.691, 30.0)], 5,
                         700.0, 70.0, t_s=0.5)
    sample = 0
    while True:
        t_s = 1.0 + 0.1 * sample
        recorder.log_telemetry("quad", t_s, 40.001, -3.699 + 1e-6 * sample, 30.0, 10.0,
                               90.0, 1)
        if sample % 50 == 0:
            recorder.log_event(t_s, "INFO", f"sample {sample}")
        sample += 1
        time.sleep(0.01)
""")


def _samples(part: Path) -> int:
    try:
        flight = read_run(part).flights.get("quad")
    except RecordingError:  # not written yet, or caught mid-write
        return 0
    return 0 if flight is None else flight.samples


# Fewer than one batch of telemetry rows: only the recorder's periodic send (not a full
# buffer) can have put them in the file.
SEEN_SAMPLES = DEFAULT_BATCH_ROWS // 2


@pytest.mark.slow
def test_sigkill_leaves_a_readable_recording(tmp_path):
    path = tmp_path / "run.rrd"
    part = tmp_path / "run.rrd.part"
    writer = subprocess.Popen([sys.executable, "-c", WRITER, str(path)],
                              stderr=subprocess.PIPE)
    try:
        # Wait until the file shows samples written without any flush by the writer.
        deadline = time.monotonic() + 60.0
        seen = 0
        while time.monotonic() < deadline and writer.poll() is None:
            seen = _samples(part)
            if seen >= SEEN_SAMPLES:
                break
            time.sleep(0.05)
        assert seen >= SEEN_SAMPLES, (writer.poll(), writer.stderr.read() if writer.poll() else b"")
    finally:
        os.kill(writer.pid, signal.SIGKILL)
        writer.wait(timeout=30)
    assert writer.returncode == -signal.SIGKILL
    assert part.exists() and not path.exists()

    # `fleet review run.rrd` finds the .part, reads it, and says the run did not close it.
    review = read_run(path)
    assert review.path == str(part) and not review.complete
    assert review.fleet_name == "killed"
    assert review.flights["quad"].samples >= seen  # everything seen before the kill, and on
    assert review.has_blueprint  # laid out from the start, not only on close
    assert any(event.text.startswith("sample ") for event in review.events)
    # Planned against flown is computed from the file (the run never wrote it).
    assert review.plan_vs_flown is not None and "quad" in review.plan_vs_flown.vehicles
    result = subprocess.run([*CLI, "review", str(path)], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert "warning: the recording was not closed" in result.stdout
    assert "quad" in result.stdout


@pytest.mark.slow
def test_a_killed_fleet_run_is_reviewed_up_to_the_kill(tmp_path):
    """The whole `fleet demo` (negotiation, uploads, three simulated vehicles flying, all in
    one process) killed mid-survey."""
    part = tmp_path / "demo-run" / "demo.rrd.part"
    demo = subprocess.Popen([*CLI, "demo", "--out", str(tmp_path), "--json"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen: dict[str, int] = {}
    try:
        deadline = time.monotonic() + 240.0
        while time.monotonic() < deadline and demo.poll() is None:
            try:
                flights = read_run(part).flights
            except RecordingError:
                flights = {}
            seen = {name: flight.samples for name, flight in flights.items()}
            if len(seen) == 3 and min(seen.values()) >= 50:
                break
            time.sleep(0.3)
        assert demo.poll() is None and len(seen) == 3, (seen, demo.stderr.read()
                                                        if demo.poll() is not None else b"")
    finally:
        os.kill(demo.pid, signal.SIGKILL)
        demo.wait(timeout=30)
    review = read_run(tmp_path / "demo-run" / "demo.rrd")
    assert not review.complete and review.path == str(part)
    assert review.negotiation.final_agreement is not None
    assert all(review.flights[name].samples >= count for name, count in seen.items())
    assert set(review.plan_vs_flown.vehicles) == set(seen)
    result = subprocess.run([*CLI, "review", str(tmp_path / "demo-run" / "demo.rrd")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "warning: the recording was not closed" in result.stdout
    assert "planned against flown:" in result.stdout
