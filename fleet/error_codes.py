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

import importlib

from fleet.exit_codes import ExitCode

BUG_REPORT_HINT = "please report it with the command line and this message"

#: Exception class (where it is defined: module and name) -> exit code, first match wins
#: (more specific classes first: a ConnectionStringError is a LinkError, but a mistyped
#: string is the user's config). By name, so that ``fleet --help`` and every command's
#: start import none of the packages (1.6 s of shapely, pyproj, Rerun, pymavlink) just to
#: know the codes; :func:`exception_class` resolves a row, and the tests check each.
EXCEPTION_CODES: tuple[tuple[str, ExitCode], ...] = (
    ("builtins.KeyboardInterrupt", ExitCode.INTERRUPTED),
    ("fleet.errors.UsageError", ExitCode.USAGE),
    ("mavlink_io.connection_strings.ConnectionStringError", ExitCode.CONFIG),
    ("fleet.config_reader.ConfigError", ExitCode.CONFIG),
    ("fleet.errors.KeyFileError", ExitCode.CONFIG),
    ("mavlink_io.signing.SigningKeyError", ExitCode.CONFIG),
    ("missions.errors.MissionsError", ExitCode.CONFIG),
    ("fleet.recording.errors.RecordingError", ExitCode.CONFIG),
    ("fleet.onboard.errors.OnboardSetupError", ExitCode.CONFIG),
    ("fleet.negotiation_inputs.SurveyInputError", ExitCode.CONFIG),
    ("fleet.errors.LinkFailure", ExitCode.LINK),
    ("mavlink_io.connection_strings.LinkError", ExitCode.LINK),
    ("builtins.ConnectionError", ExitCode.LINK),
    ("fleet.planning.PlanningError", ExitCode.NEGOTIATION),
    ("negotiation.errors.NegotiationInputError", ExitCode.NEGOTIATION),
    ("fleet.onboard.errors.OnboardError", ExitCode.NEGOTIATION),
    ("mavlink_io.types.TunnelSetupError", ExitCode.CONFIG),
    # Another fleet-bridge version's frames: the on-board negotiation cannot go on.
    ("mavlink_io.types.TunnelFormatError", ExitCode.NEGOTIATION),
    ("fleet.errors.UploadFailure", ExitCode.UPLOAD),
    ("mavlink_io.types.MissionError", ExitCode.UPLOAD),
    # Anything else a vehicle or link answered that we could not work with (a command
    # refused, a vehicle not found): the link's side, not a bug of ours.
    ("mavlink_io.types.MavlinkIoError", ExitCode.LINK),
)


def class_name(kind: type[BaseException]) -> str:
    """Where a class is defined, as :data:`EXCEPTION_CODES` names it.

        >>> class_name(KeyboardInterrupt)
        'builtins.KeyboardInterrupt'
    """
    return f"{kind.__module__}.{kind.__qualname__}"


def exception_class(name: str) -> type[BaseException]:
    """The class a row of :data:`EXCEPTION_CODES` names (imports its module).

        >>> exception_class("fleet.errors.UsageError").__name__
        'UsageError'
    """
    module, _, qualname = name.rpartition(".")
    kind = getattr(importlib.import_module(module), qualname)
    if not (isinstance(kind, type) and issubclass(kind, BaseException)):
        raise TypeError(f"{name} is not an exception class")
    return kind


def exit_code_for(exc: BaseException) -> ExitCode:
    """The exit code an exception means (:attr:`ExitCode.INTERNAL` if it is a bug): the
    first row naming its class or one of its bases."""
    names = {class_name(kind) for kind in type(exc).__mro__}
    for name, code in EXCEPTION_CODES:
        if name in names:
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
