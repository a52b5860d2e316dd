"""Open a recorded run in the Rerun viewer shipped with the rerun-sdk wheel.

``fleet review RUN.rrd --open`` starts the native viewer; ``--web`` serves the web viewer
on 127.0.0.1 and prints its address. No test opens a window: tests build the command with
:func:`viewer_command` and check the executable answers ``--version``.

>>> command = viewer_command("demo.rrd", web=True, web_port=9090)
>>> command[1:]
['--web-viewer', '--bind', '127.0.0.1', '--web-viewer-port', '9090', 'demo.rrd']
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from .errors import RecordingError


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


def viewer_command(path: str | os.PathLike[str], *, web: bool = False,
                   web_port: int | None = None) -> list[str]:
    """The command line that opens ``path`` in the native viewer, or with ``web=True``
    serves it to a browser from 127.0.0.1 (``web_port``, default 9090)."""
    if web_port is not None and not 0 <= web_port <= 65535:
        raise RecordingError(f"web_port={web_port} must be between 0 and 65535")
    try:
        executable = rerun_executable()
    except RecordingError:
        executable = "rerun"
    command = [executable]
    if web:
        command += ["--web-viewer", "--bind", "127.0.0.1"]
        if web_port is not None:
            command += ["--web-viewer-port", str(web_port)]
    return [*command, str(path)]


def open_viewer(path: str | os.PathLike[str], *, web: bool = False,
                web_port: int | None = None) -> subprocess.Popen[bytes]:
    """Start the viewer on the recording ``path`` and return its process (not waited for).

    The file must exist; a missing file gives a one-line :class:`RecordingError`.
    """
    file_path = Path(path)
    if not file_path.is_file():
        raise RecordingError(f"{file_path}: no such recording; pass the .rrd a run wrote")
    rerun_executable()  # a clear error if the viewer is not installed
    return subprocess.Popen(viewer_command(file_path, web=web, web_port=web_port))
