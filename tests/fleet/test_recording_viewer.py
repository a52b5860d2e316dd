"""``fleet review --web`` and ``--open``: loopback by default, served until Ctrl-C, and a
word on what to do without a display. The web viewer is the real Rerun one, on free
ports of 127.0.0.1; no window is opened."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from fleet.recording import Recorder

CLI = [sys.executable, "-c", "import sys; from fleet.cli import main; sys.exit(main())"]
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)")


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "run.rrd"
    with Recorder(path) as recorder:
        recorder.log_run_info("run", "web", [{"name": "quad"}], 1, "ground")
        recorder.log_telemetry("quad", 1.0, 40.0, -3.7, 30.0, 5.0, 90.0, 1)
    return path


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} spell them) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as rows:
            for row in list(rows)[1:]:
                fields = row.split()
                address, hex_port = fields[1].split(":")
                if int(hex_port, 16) == port and fields[3] == "0A":  # 0A: LISTEN
                    found.append(address)
    return found


def _env_without_display() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join(sys.path)
    return env


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's socket table")
def test_web_serves_on_loopback_until_interrupted(recording):
    process = subprocess.Popen([*CLI, "review", str(recording), "--web"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=_env_without_display())
    try:
        lines = []
        match = None
        deadline = time.monotonic() + 120.0
        while match is None and time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
            match = URL.search(line)
        assert match, f"no address printed: {''.join(lines)}{process.stderr.read()}"
        web_port, grpc_port = int(match.group(1)), int(match.group(2))
        rest = [process.stdout.readline() for _ in range(2)]
        assert any("no display here" in line and "ssh -L" in line for line in rest), rest
        # The page is served, from 127.0.0.1 only: both of the viewer's ports.
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=30) as page:
            assert page.status == 200
        for port in (web_port, grpc_port):
            assert _listening(port) and set(_listening(port)) == {"0100007F"}, port
        # Still serving after it was used: it runs until interrupted.
        assert process.poll() is None
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=30) as page:
            assert page.status == 200
        assert process.poll() is None
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=60) == 0
        assert "stopped serving" in process.stdout.read()
        # The viewer it started is gone with it.
        deadline = time.monotonic() + 30.0
        while _listening(web_port) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _listening(web_port)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


@pytest.mark.slow
def test_web_serves_a_killed_runs_part_file(recording):
    """The viewer has no importer for ``.rrd.part``; the review hands it a ``.rrd`` name."""
    part = recording.with_name("killed.rrd.part")
    part.write_bytes(recording.read_bytes())
    process = subprocess.Popen([*CLI, "review", str(recording.with_name("killed.rrd")),
                                "--web"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=_env_without_display())
    try:
        lines = []
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            line = process.stdout.readline()
            if not line or URL.search(line):
                lines.append(line)
                break
            lines.append(line)
        assert lines and URL.search(lines[-1]), f"{''.join(lines)}{process.stderr.read()}"
        assert str(part) in lines[-1]  # it says which file it serves
        assert process.poll() is None
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=60) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def test_open_without_a_display_says_to_use_web(recording):
    result = subprocess.run([*CLI, "review", str(recording), "--open"], capture_output=True,
                            text=True, timeout=120, env=_env_without_display())
    assert result.returncode == 2
    message = result.stderr.strip()
    assert "\n" not in message and "no display here" in message and "--web" in message


@pytest.mark.parametrize("flags, expected", [
    (["--open", "--web"], "--open and --web exclude each other"),
    (["--web", "--bind", "localhost"], "--bind 'localhost' is not an IP address"),
    (["--web", "--json"], "--json prints the review for scripts"),
])
def test_bad_viewer_flags_are_one_line_errors(recording, flags, expected):
    result = subprocess.run([*CLI, "review", str(recording), *flags], capture_output=True,
                            text=True, timeout=120, env=_env_without_display())
    assert result.returncode == 2
    assert expected in result.stderr and result.stderr.count("\n") == 1
