"""Atomic close, crashed and failed runs, bad files and bad input: one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import pytest
import rerun as rr

from fleet.recording import Recorder, RecordingError, read_run, viewer_command
from fleet.recording.viewer import rerun_executable


def one_line_error(excinfo: pytest.ExceptionInfo[BaseException]) -> str:
    message = str(excinfo.value)
    assert isinstance(excinfo.value, ValueError)
    assert "\n" not in message and message
    return message


def test_part_file_until_close(tmp_path):
    path = tmp_path / "run.rrd"
    recorder = Recorder(path)
    recorder.log_run_info("run", "f", [{"name": "a"}], 1, "ground")
    recorder.flush()
    assert recorder.part_path.exists() and not path.exists()
    recorder.close()
    assert path.exists() and not recorder.part_path.exists()
    recorder.close()  # a second close does nothing
    with pytest.raises(RecordingError) as excinfo:
        recorder.log_event(1.0, "INFO", "late")
    assert "already closed" in one_line_error(excinfo)


def test_crash_leaves_no_rrd_and_keeps_the_previous_one(tmp_path):
    path = tmp_path / "run.rrd"
    with Recorder(path) as recorder:
        recorder.log_run_info("run", "first", [{"name": "a"}], 1, "ground")
    before = path.read_bytes()
    script = textwrap.dedent(f"""
        import os
        from fleet.recording import Recorder
        recorder = Recorder({str(path)!r})
        recorder.log_run_info("run", "second", [{{"name": "a"}}], 2, "ground")
        for i in range(500):
            recorder.log_telemetry("a", i * 0.1, 40.0, -3.7, 30.0, 5.0, 90.0, 1)
        recorder.flush()
        os._exit(3)  # a crash: no close, no atexit
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert result.returncode == 3, result.stderr.decode()
    assert path.read_bytes() == before  # the earlier recording is untouched
    part = path.with_name("run.rrd.part")
    assert part.exists()
    review = read_run(part)  # what was flushed before the crash can still be reviewed
    assert review.fleet_name == "second" and not review.complete


def test_exception_in_block_still_closes_and_logs_it(tmp_path):
    path = tmp_path / "failed.rrd"
    with pytest.raises(RuntimeError, match="link lost"), Recorder(path) as recorder:
        recorder.log_run_info("run", "f", [{"name": "a"}], 1, "ground")
        recorder.log_telemetry("a", 12.5, 40.0, -3.7, 30.0, 5.0, 90.0, 1)
        raise RuntimeError("link lost\nsecond line")
    review = read_run(path)
    assert review.complete
    assert [(e.t_s, e.level, e.text) for e in review.faults] == \
        [(12.5, "ERROR", "run aborted: RuntimeError: link lost")]


@pytest.mark.parametrize("content, expected", [
    (None, "no such file"),
    (b"", "the file is empty"),
    (b"this is a plain text file, not a recording", "not a readable Rerun recording"),
])
def test_bad_files(tmp_path, content, expected):
    path = tmp_path / "bad.rrd"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(RecordingError) as excinfo:
        read_run(path)
    message = one_line_error(excinfo)
    assert expected in message and str(path) in message


def test_directory_truncated_and_foreign_files(tmp_path):
    with pytest.raises(RecordingError) as excinfo:
        read_run(tmp_path)
    assert "is not a file" in one_line_error(excinfo)

    good = tmp_path / "good.rrd"
    with Recorder(good) as recorder:
        recorder.log_run_info("run", "f", [{"name": "a"}], 1, "ground")
    truncated = tmp_path / "truncated.rrd"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(RecordingError) as excinfo:
        read_run(truncated)
    assert "Rerun" in one_line_error(excinfo)

    foreign = tmp_path / "foreign.rrd"
    stream = rr.RecordingStream("someone-else", recording_id=uuid.uuid4())
    stream.save(foreign)
    stream.log("points", rr.Points3D([[0, 0, 0]]))
    stream.flush()
    stream.disconnect()
    with pytest.raises(RecordingError) as excinfo:
        read_run(foreign)
    assert "not a fleet-bridge run recording" in one_line_error(excinfo)


def test_bad_recorder_paths(tmp_path):
    with pytest.raises(RecordingError) as excinfo:
        Recorder(tmp_path / "run.txt")
    assert "does not end in .rrd" in one_line_error(excinfo)
    with pytest.raises(RecordingError) as excinfo:
        Recorder(tmp_path / "missing" / "run.rrd")
    assert "does not exist" in one_line_error(excinfo)


@pytest.mark.parametrize("call, expected", [
    (lambda r: r.log_telemetry("a", 1.0, 404000000, -3.7, 30.0, 5.0, 90.0, 1),
     "latitude_deg=404000000 is outside [-90, 90]"),
    (lambda r: r.log_telemetry("a", -1.0, 40.0, -3.7, 30.0, 5.0, 90.0, 1), "t_s=-1.0 is negative"),
    (lambda r: r.log_telemetry("a", 1.0, 40.0, float("nan"), 30.0, 5.0, 90.0, 1),
     "longitude_deg=nan must be finite"),
    (lambda r: r.log_telemetry("", 1.0, 40.0, -3.7, 30.0, 5.0, 90.0, 1), "vehicle=''"),
    (lambda r: r.log_telemetry("a", 1.0, 40.0, -3.7, 30.0, 5.0, 150.0, 1), "battery_percent"),
    (lambda r: r.log_run_info("run", "f", [{"name": "a"}], 1, "air"), "mode='air'"),
    (lambda r: r.log_run_info("run", "f", [{"speed": 3}], 1, "ground"), "'name' key"),
    (lambda r: r.log_run_info("run", "f", [{"name": "a"}, {"name": "a"}], 1, "ground"),
     "names repeat"),
    (lambda r: r.log_negotiation_step(0, "a", {"a": 45.0}, {"a": 0.4}, 0.9, 0.1, 0.0, "offer"),
     "not percent"),
    (lambda r: r.log_negotiation_step(-1, "a", {"a": 0.4}, {"a": 0.4}, 0.9, 0.1, 0.0, "offer"),
     "step=-1"),
    (lambda r: r.log_area([(40.0, -3.7), (40.1, -3.7)]), "needs at least 3"),
    (lambda r: r.log_area([(40.0, -3.7, 1.0), (40.1, -3.7, 1.0), (40.1, -3.6, 1.0)]),
     "has shape (3, 3)"),
    (lambda r: r.log_mission("a", [(40.0, -3.7)], 3, 10.0, 5.0), "has shape (1, 2)"),
    (lambda r: r.log_upload_progress("a", 5, 4, 1.0), "sent=5 of total=4"),
    (lambda r: r.log_upload_result("a", "yes", 1, None, 1.0), "verified='yes'"),
    (lambda r: r.log_event(1.0, "LOUD", "x"), "level='LOUD'"),
    (lambda r: r.log_coverage(1.0, 99.5), "not percent"),
    (lambda r: r.log_summary({"when": object()}), "JSON cannot store"),
])
def test_bad_input_is_one_line(tmp_path, call, expected):
    with Recorder(tmp_path / "r.rrd") as recorder:
        with pytest.raises(RecordingError) as excinfo:
            call(recorder)
        assert expected in one_line_error(excinfo)
        recorder.log_event(1.0, "INFO", "still usable after a rejected call")


def test_viewer_command_uses_the_wheels_executable(tmp_path):
    executable = rerun_executable()
    assert Path(executable).is_file() and os.access(executable, os.X_OK)
    # Native and web: Rerun's servers listen on every interface unless told otherwise.
    assert viewer_command(tmp_path / "a.rrd") == [executable, "--bind", "127.0.0.1",
                                                  str(tmp_path / "a.rrd")]
    web = viewer_command("a.rrd", web=True, web_port=9191)
    assert web == [executable, "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port",
                   "9191", "a.rrd"]
    assert viewer_command("a.rrd", bind="0.0.0.0")[1:3] == ["--bind", "0.0.0.0"]
    with pytest.raises(RecordingError) as excinfo:
        viewer_command("a.rrd", bind="localhost:80")
    assert "--bind 'localhost:80' is not an IP address" in one_line_error(excinfo)
    from fleet.recording import open_viewer
    with pytest.raises(RecordingError) as excinfo:
        open_viewer(tmp_path / "missing.rrd")
    assert "no such recording" in one_line_error(excinfo)
