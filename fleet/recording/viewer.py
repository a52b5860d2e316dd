"""Open a recorded run in the Rerun viewer shipped with the rerun-sdk wheel.

``fleet review RUN.rrd --open`` runs the native viewer until its window is closed;
``--web`` serves the web viewer until Ctrl-C and prints its address. Both bind 127.0.0.1
(Rerun's own default is every interface) unless told otherwise, and both take free ports.

>>> command = viewer_command("demo.rrd", web=True, web_port=9090, grpc_port=9876)
>>> command[1:]
['--web-viewer', '--bind', '127.0.0.1', '--port', '9876', '--web-viewer-port', '9090', 'demo.rrd']
>>> web_url("127.0.0.1", 9090, 9876)
'http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy'
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, TextIO

from fleet.recording.errors import RecordingError

LOOPBACK = "127.0.0.1"
# How long the viewer may take to open its ports (it loads the whole file first).
SERVE_START_TIMEOUT_S = 120.0


def rerun_executable() -> str:
    """The ``rerun`` binary: the one inside the installed wheel, else one on PATH."""
    try:
        import rerun_cli  # the wheel's CLI package; it holds the binary next to itself
    except ImportError:
        rerun_cli = None
    if rerun_cli is not None and rerun_cli.__file__ is not None:
        bundled = Path(rerun_cli.__file__).parent / ("rerun.exe" if os.name == "nt" else "rerun")
        if bundled.is_file():
            return str(bundled)
    found = shutil.which("rerun")
    if found is None:
        raise RecordingError("the Rerun viewer executable was not found; install rerun-sdk "
                             "(pip install rerun-sdk) in this environment")
    return found


def check_bind(bind: str) -> str:
    """``bind`` if it is an IP address the viewer can listen on, else a one-line error.

    >>> check_bind("::1")
    '::1'
    """
    try:
        ipaddress.ip_address(bind)
    except ValueError:
        raise RecordingError(f"--bind {bind!r} is not an IP address; pass one such as "
                             "127.0.0.1 (this machine only) or 0.0.0.0 (every interface)") \
            from None
    return bind


def free_port(bind: str = LOOPBACK) -> int:
    """A TCP port free on ``bind`` right now (the viewer takes it a moment later)."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.bind((bind, 0))
        return int(probe.getsockname()[1])


def viewer_command(path: str | os.PathLike[str], *, web: bool = False,
                   web_port: int | None = None, grpc_port: int | None = None,
                   bind: str = LOOPBACK) -> list[str]:
    """The command line that opens ``path`` in the native viewer, or with ``web=True``
    serves it to a browser; every server the viewer starts listens on ``bind``."""
    for name, port in (("web_port", web_port), ("grpc_port", grpc_port)):
        if port is not None and not 0 <= port <= 65535:
            raise RecordingError(f"{name}={port} must be between 0 and 65535")
    try:
        executable = rerun_executable()
    except RecordingError:
        executable = "rerun"
    command = [executable]
    if web:
        command.append("--web-viewer")
    command += ["--bind", check_bind(bind)]
    if grpc_port is not None:
        command += ["--port", str(grpc_port)]
    if web and web_port is not None:
        command += ["--web-viewer-port", str(web_port)]
    return [*command, str(path)]


def web_url(host: str, web_port: int, grpc_port: int) -> str:
    """The address of the web viewer showing the recording its gRPC server streams."""
    shown = f"[{host}]" if ":" in host else host
    proxy = f"rerun+http://{shown}:{grpc_port}/proxy"
    return f"http://{shown}:{web_port}/?url={urllib.parse.quote(proxy, safe='')}"


def has_display(environ: Mapping[str, str] | None = None) -> bool:
    """Whether a native window can open here (X11 or Wayland on Linux; always elsewhere)."""
    env = os.environ if environ is None else environ
    if sys.platform.startswith("linux"):
        return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))
    return True


def _recording(path: str | os.PathLike[str]) -> Path:
    file_path = Path(path)
    if not file_path.is_file():
        raise RecordingError(f"{file_path}: no such recording; pass the .rrd a run wrote")
    rerun_executable()  # a clear error if the viewer is not installed
    return file_path


@contextlib.contextmanager
def _as_rrd(file_path: Path) -> Iterator[Path]:
    """``file_path``, or a link to it named NAME.rrd: the viewer picks its importer by the
    file's extension and has none for a killed run's ``.rrd.part``."""
    if file_path.suffix == ".rrd":
        yield file_path
        return
    with tempfile.TemporaryDirectory(prefix="fleet-review-") as folder:
        alias = Path(folder) / (file_path.name.split(".")[0] + ".rrd")
        try:
            alias.symlink_to(file_path.resolve())
        except OSError:  # no symlinks here (some Windows setups): a copy then
            shutil.copyfile(file_path, alias)
        yield alias


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _wait_listening(process: subprocess.Popen[bytes], host: str, port: int,
                    timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    target = "::1" if ":" in host else LOOPBACK
    if host not in ("0.0.0.0", "::"):
        target = host
    while time.monotonic() < deadline and process.poll() is None:
        try:
            with socket.create_connection((target, port), timeout=1.0):
                return True
        except OSError:
            time.sleep(0.2)
    return False


def open_viewer(path: str | os.PathLike[str], *, bind: str = LOOPBACK,
                environ: Mapping[str, str] | None = None) -> int:
    """Run the native viewer on ``path`` until its window is closed; its exit code.

    Without a display it raises a one-line :class:`RecordingError` that says to use
    ``--web`` instead.
    """
    file_path = _recording(path)
    if not has_display(environ):
        raise RecordingError("no display here (DISPLAY and WAYLAND_DISPLAY are unset), so "
                             "the viewer's window cannot open; use --web and open the "
                             "address it prints in a browser (from another machine through "
                             "ssh -L), or log in with ssh -X")
    with _as_rrd(file_path) as rrd:
        process = subprocess.Popen(viewer_command(rrd, bind=bind,
                                                  grpc_port=free_port(check_bind(bind))))
        try:
            return process.wait()
        finally:
            _stop(process)


def serve_web(path: str | os.PathLike[str], *, bind: str = LOOPBACK,
              out: TextIO | None = None, environ: Mapping[str, str] | None = None) -> int:
    """Serve ``path`` to a browser until Ctrl-C (or until the viewer stops by itself).

    Prints the address (``http://127.0.0.1:PORT/?url=...``) and, with no display here,
    how to reach it from another machine. Returns 0 after Ctrl-C, else the viewer's exit
    code; raises :class:`RecordingError` if the viewer does not come up.
    """
    stream = sys.stdout if out is None else out
    file_path = _recording(path)
    check_bind(bind)
    web_port, grpc_port = free_port(bind), free_port(bind)
    env = dict(os.environ if environ is None else environ)
    # The viewer would try to start a browser; the address is printed instead.
    env.setdefault("BROWSER", "true")
    # The viewer's log goes to a file, not a pipe nobody reads while it serves.
    with tempfile.TemporaryFile() as log, _as_rrd(file_path) as rrd:
        return _serve(rrd, file_path, bind, web_port, grpc_port, env, log, stream, environ)


def _serve(rrd: Path, file_path: Path, bind: str, web_port: int, grpc_port: int,
           env: Mapping[str, str], log: IO[bytes], stream: TextIO,
           environ: Mapping[str, str] | None) -> int:
    process = subprocess.Popen(viewer_command(rrd, web=True, web_port=web_port,
                                              grpc_port=grpc_port, bind=bind),
                               env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=log)
    try:
        if not _wait_listening(process, bind, web_port, SERVE_START_TIMEOUT_S) \
                or not _wait_listening(process, bind, grpc_port, SERVE_START_TIMEOUT_S):
            _stop(process)
            log.seek(0)
            tail = log.read().decode(errors="replace")
            reason = tail.strip().splitlines()[-1] if tail.strip() else "no message"
            raise RecordingError(f"the web viewer did not start ({reason}); check that "
                                 f"{bind} is an address of this machine")
        # Ctrl-C may come as soon as the address is out (a script reads it and
        # interrupts): the prints are inside the try so that it still ends cleanly.
        try:
            host = LOOPBACK if bind in ("0.0.0.0", "::") else bind
            url = web_url(host, web_port, grpc_port)
            print(f"serving {file_path} to a browser at {url}", file=stream)
            if bind not in (LOOPBACK, "::1"):
                print(f"  listening on {bind}: other machines can reach it; the default "
                      "(--bind 127.0.0.1) keeps it to this one", file=stream)
            if not has_display(environ):
                print(f"  no display here: from your own machine, run  ssh -L {web_port}:"
                      f"{LOOPBACK}:{web_port} -L {grpc_port}:{LOOPBACK}:{grpc_port} THIS_HOST  "
                      "and open the address above there", file=stream)
            print("  press Ctrl-C to stop", file=stream, flush=True)
            return process.wait()
        except KeyboardInterrupt:
            print("stopped serving", file=stream, flush=True)
            return 0
    finally:
        _stop(process)
