"""Which exit code an error means (see :mod:`fleet.cli`)."""

from __future__ import annotations


def exit_code_for(exc: BaseException) -> int:
    from fleet.cli import (
        EXIT_CONFIG,
        EXIT_INTERNAL,
        EXIT_LINK,
        EXIT_NEGOTIATION,
        EXIT_UPLOAD,
    )
    from fleet.config import ConfigError
    from fleet.planning import PlanningError
    from fleet.run import LinkFailure, UploadFailure
    from mavlink_io.connection_strings import LinkError
    from mavlink_io.types import MissionError
    from missions.errors import MissionsError
    from negotiation.errors import NegotiationInputError

    if isinstance(exc, ConfigError | MissionsError):
        return EXIT_CONFIG
    if isinstance(exc, LinkFailure | LinkError | ConnectionError):
        return EXIT_LINK
    if isinstance(exc, PlanningError | NegotiationInputError):
        return EXIT_NEGOTIATION
    if isinstance(exc, UploadFailure | MissionError):
        return EXIT_UPLOAD
    if isinstance(exc, ValueError):
        return EXIT_CONFIG
    return EXIT_INTERNAL
