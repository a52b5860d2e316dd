"""Write a file completely or not at all: a temporary file beside it, then a rename.

``os.replace`` within one directory is atomic on POSIX and Windows, so a reader sees
either the old file or the whole new one, never a half-written mission, even if the
process dies mid-write. The temporary file is removed on any failure.

Example:
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> write_text_atomically(folder / "mission.waypoints", "QGC WPL 110\\n")
    >>> (folder / "mission.waypoints").read_text()
    'QGC WPL 110\\n'
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from missions.errors import FileWriteError

_DEFAULT_UMASK = 0o022


def _current_umask() -> int:
    """The process umask, read without changing it (``os.umask`` would, racily)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    return _DEFAULT_UMASK


def _final_mode(target: Path) -> int:
    """Keep an existing file's permissions; give a new one what ``open()`` would."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~_current_umask()


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically; raise :class:`FileWriteError` on failure.

    The caller builds the whole text first, so a failure while formatting never touches
    the disk. On a failure while writing, ``path`` keeps its previous content (or stays
    absent) and no temporary file is left behind.
    """
    target = Path(path)
    if target.is_dir():
        raise FileWriteError(f"{target}: is a directory; give a file name to write the mission to")
    if not target.parent.is_dir():
        raise FileWriteError(
            f"{target}: folder {target.parent} does not exist; create it first or pick another path"
        )
    data = text.encode("utf-8")
    temporary_name: str | None = None
    try:
        descriptor, temporary_name = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"
        )
        with os.fdopen(descriptor, "wb") as temporary:
            temporary.write(data)
            temporary.flush()
            # fsync before rename: otherwise a crash can leave the new name on an empty file.
            os.fsync(temporary.fileno())
        os.chmod(temporary_name, _final_mode(target))
        os.replace(temporary_name, target)
        temporary_name = None
    except OSError as error:
        raise FileWriteError(
            f"{target}: cannot write ({error.strerror or error}); check the folder's "
            "permissions and free space"
        ) from None
    finally:
        if temporary_name is not None:
            with contextlib.suppress(OSError):
                os.unlink(temporary_name)
    _sync_folder(target.parent)


def _sync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX only; best effort)."""
    if not hasattr(os, "O_DIRECTORY"):
        return
    try:
        descriptor = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)
