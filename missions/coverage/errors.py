"""Errors of the coverage pipeline, all :class:`missions.errors.MissionsError` (a ValueError).

They live beside the pipeline rather than in :mod:`missions.errors` so that two engineers
never edit one file at once; :mod:`missions.errors` stays the family's root (a mission
longer than the vehicle stores is :class:`missions.errors.MissionTooLongError`, for the
pipeline as for the mission files).

Example:
    >>> from missions.errors import MissionsError
    >>> issubclass(SwathWiderThanAreaError, MissionsError), issubclass(PlanningInputError, ValueError)
    (True, True)
"""

from __future__ import annotations

from missions.errors import MissionsError


class PlanningInputError(MissionsError):
    """A planning parameter out of range: a negative speed, a NaN altitude, a bad overlap."""


class SwathWiderThanAreaError(PlanningInputError):
    """The swath is wider than the area is across at its narrowest."""


class UncoverableAreaError(MissionsError):
    """An area the pipeline cannot plan: empty, degenerate, or split into unreachable parts."""
