"""The exit codes of every ``fleet`` command, ``fleet agent`` and ``python -m fleet.onboard``.

Which exception means which code is the one table in :mod:`fleet.error_codes`.

Example:
    >>> ExitCode.INCOMPLETE, int(ExitCode.INTERRUPTED)
    (<ExitCode.INCOMPLETE: 7>, 130)
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """Process exit status of every ``fleet`` command."""

    OK = 0
    INTERNAL = 1  #: an unexpected error: a bug
    USAGE = 2  #: bad command line (argparse's own code)
    CONFIG = 3  #: fleet file, area or zone files, key file, connection string, recording file
    LINK = 4  #: no vehicle reachable, a link that cannot open, no ground station (agent)
    NEGOTIATION = 5  #: negotiation or planning failure (agent: no agreement reached)
    UPLOAD = 6  #: a mission could not be uploaded and verified
    INCOMPLETE = 7  #: the survey did not complete (lost, stalled, timed out, not covered)
    INTERRUPTED = 130  #: Ctrl-C, SIGINT or SIGTERM


def epilog_line() -> str:
    """The exit codes as ``fleet --help`` lists them (from the enum, so never stale).

    >>> epilog_line().split(", ")[:2]
    ['0 ok', '1 internal error (a bug)']
    """
    words = {
        ExitCode.OK: "ok", ExitCode.INTERNAL: "internal error (a bug)",
        ExitCode.USAGE: "bad command line", ExitCode.CONFIG: "configuration error",
        ExitCode.LINK: "link failure", ExitCode.NEGOTIATION: "negotiation/planning failure",
        ExitCode.UPLOAD: "upload failure", ExitCode.INCOMPLETE: "survey incomplete",
        ExitCode.INTERRUPTED: "interrupted",
    }
    return ", ".join(f"{int(code)} {words[code]}" for code in ExitCode)
