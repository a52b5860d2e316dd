"""What the CLI shows a person: lines, and one progress bar per vehicle upload."""

from __future__ import annotations

import sys
import threading
from typing import TextIO

from fleet.run import Console


class TerminalConsole(Console):
    """Lines to stderr (stdout stays clean for ``--json``); bars redraw in place on a TTY."""

    def __init__(self, stream: TextIO | None = None, quiet: bool = False) -> None:
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._lock = threading.Lock()
        self._last: dict[str, int] = {}

    def line(self, text: str) -> None:
        if self.quiet:
            return
        with self._lock:
            self.stream.write(text + "\n")
            self.stream.flush()

    def progress(self, vehicle: str, sent: int, total: int) -> None:
        if self.quiet or total <= 0:
            return
        percent = int(100 * sent / total)
        with self._lock:
            last = self._last.get(vehicle, -1)
            if percent == last:
                return
            # On a terminal every 5 %; in a log only the start and the end.
            step = 5 if self._tty else 100
            if percent != 100 and percent // step == last // step and last >= 0:
                return
            self._last[vehicle] = percent
            width = 30
            filled = int(width * sent / total)
            bar = "#" * filled + "-" * (width - filled)
            self.stream.write(f"  upload {vehicle:>10} [{bar}] {sent}/{total}\n")
            self.stream.flush()
