"""Concrete task kinds: area survey (with private no-fly zones), relay, box pushing.

Each plugs into :mod:`negotiation.task` without touching the protocol.
"""
