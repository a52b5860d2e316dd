"""The one exception -> exit code table (:data:`EXCEPTION_CODES`), for ``fleet`` and
``fleet agent`` alike, and the one line a person reads for an error.

An exception that is in no row is a bug: exit 1, reported with a pointer to a bug
report (never as a configuration error).

Example:
    >>> from fleet.config import ConfigError
    >>> exit_code_for(ConfigError("fleet.toml: bad key"))
    <ExitCode.CONFIG: 3>
    >>> exit_code_for(ValueError("an internal slip"))  # not ours to blame on the user
    <ExitCode.INTERNAL: 1>
    >>> error_line(ValueError("an internal slip")).startswith("internal error (ValueError")
    True
    >>> exit_code_for(KeyboardInterrupt())
    <ExitCode.INTERRUPTED: 130>
"""

from __future__ import annotations

from fleet.config import ConfigError
from fleet.errors import KeyFileError, LinkFailure, UploadFailure, UsageError
from fleet.exit_codes import ExitCode
from fleet.negotiation_inputs import SurveyInputError
from fleet.onboard.errors import OnboardError, OnboardSetupError
from fleet.planning import PlanningError
from fleet.recording.errors import RecordingError
from mavlink_io.links import ConnectionStringError, LinkError
from mavlink_io.signing import SigningKeyError
from mavlink_io.types import MavlinkIoError, MissionError, TunnelFormatError, TunnelSetupError
from missions.errors import MissionsError
from negotiation.errors import NegotiationInputError

BUG_REPORT_HINT = "please report it with the command line and this message"

#: Exception class -> exit code, first match wins (more specific classes first: a
#: ConnectionStringError is a LinkError, but a mistyped string is the user's config).
EXCEPTION_CODES: tuple[tuple[type[BaseException], ExitCode], ...] = (
    (KeyboardInterrupt, ExitCode.INTERRUPTED),
    (UsageError, ExitCode.USAGE),
    (ConnectionStringError, ExitCode.CONFIG),
    (ConfigError, ExitCode.CONFIG),
    (KeyFileError, ExitCode.CONFIG),
    (SigningKeyError, ExitCode.CONFIG),
    (MissionsError, ExitCode.CONFIG),
    (RecordingError, ExitCode.CONFIG),
    (OnboardSetupError, ExitCode.CONFIG),
    (SurveyInputError, ExitCode.CONFIG),
    (LinkFailure, ExitCode.LINK),
    (LinkError, ExitCode.LINK),
    (ConnectionError, ExitCode.LINK),
    (PlanningError, ExitCode.NEGOTIATION),
    (NegotiationInputError, ExitCode.NEGOTIATION),
    (OnboardError, ExitCode.NEGOTIATION),
    (TunnelSetupError, ExitCode.CONFIG),
    # Another fleet-bridge version's frames: the on-board negotiation cannot go on.
    (TunnelFormatError, ExitCode.NEGOTIATION),
    (UploadFailure, ExitCode.UPLOAD),
    (MissionError, ExitCode.UPLOAD),
    # Anything else a vehicle or link answered that we could not work with (a command
    # refused, a vehicle not found): the link's side, not a bug of ours.
    (MavlinkIoError, ExitCode.LINK),
)


def exit_code_for(exc: BaseException) -> ExitCode:
    """The exit code an exception means (:attr:`ExitCode.INTERNAL` if it is a bug)."""
    for kind, code in EXCEPTION_CODES:
        if isinstance(exc, kind):
            return code
    return ExitCode.INTERNAL


def error_line(exc: BaseException) -> str:
    """The one line a person reads for ``exc`` (a bug says so, with where to report it)."""
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if exit_code_for(exc) is ExitCode.INTERNAL:
        return f"internal error ({type(exc).__name__}: {text}); {BUG_REPORT_HINT}"
    return text
