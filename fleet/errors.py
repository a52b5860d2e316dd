"""The fleet package's own errors, raised where the problem is found and printed by the
CLI as one line. Which exit code each means is in :data:`fleet.error_codes.EXCEPTION_CODES`
(the one table, with every other package's errors)."""

from __future__ import annotations


class UsageError(Exception):
    """A command-line value out of range (e.g. ``--loss 2``)."""


class KeyFileError(Exception):
    """A key file that cannot be written or would be overwritten (``fleet keys``)."""


class LinkFailure(RuntimeError):
    """No vehicle could be reached, or a vehicle did not do what the link must confirm."""


class UploadFailure(RuntimeError):
    """No mission could be uploaded and verified."""


def attach_summary(exc: BaseException, summary: dict[str, object]) -> BaseException:
    """Keep what a run had done with the error that ended it (for ``--json``)."""
    exc.fleet_summary = summary  # type: ignore[attr-defined]
    return exc


def summary_of(exc: BaseException) -> dict[str, object] | None:
    """The summary :func:`attach_summary` kept, if any."""
    value = getattr(exc, "fleet_summary", None)
    return value if isinstance(value, dict) else None
