"""The negotiation package's own exception types.

Bad input always surfaces as one of these, with a one-line message naming the problem
and what to do, never as a traceback from deep inside numpy or shapely.

Example:
    >>> raise NegotiationInputError("discount factor 1.2 of agent 'a' is outside (0, 1]")
    Traceback (most recent call last):
    ...
    negotiation.errors.NegotiationInputError: discount factor 1.2 of agent 'a' is outside (0, 1]
"""

from __future__ import annotations


class NegotiationInputError(ValueError):
    """A task, agent or setting handed to the negotiation is unusable (say which, say why)."""


class MessageDecodeError(ValueError):
    """Bytes that are not a negotiation message of a version this code understands."""


class PartitionError(ValueError):
    """The agreed claims cannot be turned into a partition that respects every constraint."""
