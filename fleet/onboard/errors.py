"""Errors of the on-board negotiation: one line each, naming the problem and what to do.

    >>> raise OnboardSetupError("vehicle 'quad' has no system_id")
    Traceback (most recent call last):
    ...
    fleet.onboard.errors.OnboardSetupError: vehicle 'quad' has no system_id
"""

from __future__ import annotations


class OnboardError(Exception):
    """Base of every error the on-board negotiation raises on purpose."""


class OnboardSetupError(OnboardError, ValueError):
    """The fleet file, a link or an argument cannot be used for an on-board negotiation."""
