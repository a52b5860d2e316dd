"""Settings shared by every agent of one negotiation (public, identical for all).

    >>> NegotiationSettings(max_steps=200).offspring
    6
    >>> NegotiationSettings(offspring=0)
    Traceback (most recent call last):
    ...
    negotiation.errors.NegotiationInputError: offspring (lambda)=0 must be at least 1; the paper uses 6
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from negotiation.errors import NegotiationInputError


@dataclass(frozen=True)
class NegotiationSettings:
    """Knobs of the protocol and of the offer search.

    ``max_steps``: offers + accepts after which the negotiation ends as ``STEP_LIMIT``.
    ``timeout_s``: silence after which the participant whose turn it is gets dropped
    (twice that while waiting for the starter's first offer, which may itself be
    waiting out a silent participant's OK). ``seed``: every random choice derives from
    it and the agent id. ``parents``/``offspring``: μ and λ of the ES; ``generations``
    per search. ``accept_tolerance``: an offer leaving at least ``target − tolerance``
    (share of T) is good enough. ``floor_grace_rounds``: how many of its own turns an
    agent keeps its equilibrium floor beyond the turn by which its estimates say
    everyone should have reached theirs; after that pure time pressure resumes (the
    estimates were wrong, and holding out would only run into the step limit).
    ``message_latency_s``: virtual time per delivered message in the in-process runner.
    """

    max_steps: int = 4000
    timeout_s: float = 1.0
    seed: int = 0
    parents: int = 1
    offspring: int = 6
    generations: int = 4
    restart_step: float = 0.05
    accept_tolerance: float = 1e-3
    floor_grace_rounds: float = 2.0
    negotiation_id: int = 1
    message_latency_s: float = 0.001

    def __post_init__(self) -> None:
        if not 1 <= self.max_steps <= 0xFFFFFFFF:
            raise NegotiationInputError(f"max_steps={self.max_steps} must be in 1..2**32-1")
        if not (np.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise NegotiationInputError(f"timeout_s={self.timeout_s} must be positive")
        if self.seed < 0:
            raise NegotiationInputError(f"seed={self.seed} must be non-negative")
        if self.offspring < 1:
            raise NegotiationInputError(
                f"offspring (lambda)={self.offspring} must be at least 1; the paper uses 6"
            )
        if not 1 <= self.parents <= self.offspring:
            raise NegotiationInputError(
                f"parents (mu)={self.parents} must be in 1..lambda={self.offspring}"
            )
        if self.generations < 1:
            raise NegotiationInputError(f"generations={self.generations} must be at least 1")
        if not 0 < self.restart_step <= 1:
            raise NegotiationInputError(f"restart_step={self.restart_step} must be in (0, 1]")
        if not 0 <= self.accept_tolerance < 0.5:
            raise NegotiationInputError(
                f"accept_tolerance={self.accept_tolerance} must be in [0, 0.5) (share of T)"
            )
        if self.floor_grace_rounds < 0:
            raise NegotiationInputError("floor_grace_rounds must be non-negative")
        if not 0 <= self.negotiation_id <= 0xFFFFFFFF:
            raise NegotiationInputError("negotiation_id must fit 32 bits")
        if not self.message_latency_s > 0:
            raise NegotiationInputError("message_latency_s must be positive")
