"""Errors of the coverage pipeline, all :class:`missions.errors.MissionsError` (a ValueError).

They live beside the pipeline rather than in :mod:`missions.errors` so that two engineers
never edit one file at once; :mod:`missions.errors` stays the family's root.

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


class MissionTooLongError(MissionsError):
    """The mission needs more items than the vehicle can store."""


class UncoverableAreaError(MissionsError):
    """An area the pipeline cannot plan: empty, degenerate, or split into unreachable parts."""
