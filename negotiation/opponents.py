"""The protocol level's model of the others: discount-factor estimates and the floor.

Each agent records the size (share of ``dim(T)``) of every offer it sees, with the
offering agent's turn number. From that it estimates each other's private discount
factor (SPEC §2: "estimates the opponent's discount factor from its offers") and, with
:func:`negotiation.equilibrium.equilibrium_shares`, the share it can still expect — the
floor under its target.

    >>> model = OpponentModel(own_id=1, own_discount=0.945, grace_rounds=2.0)
    >>> for turn, size in enumerate([1.0, 0.955, 0.955 ** 2]):
    ...     model.record_offer(2, turn, size)
    >>> round(model.estimate(2), 3)
    0.955
    >>> floor, predicted, _ = model.floor([1, 2], own_turn=3)
    >>> round(floor, 4), round(predicted, 4)
    (0.4614, 0.4614)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from negotiation.equilibrium import equilibrium_shares

# An offer at least this fraction of its predecessor's size is "not shrinking" (a capped
# or constrained claim, a floor reached, a search that landed a little off its target)
# and says nothing about the discount factor.
_SHRINK_RATIO_MAX = 0.99
# Estimates below this are clipped: no sensible agent concedes 90 % per turn, and a
# claim squeezed to nothing is no evidence of impatience.
_DISCOUNT_ESTIMATE_MIN = 0.1


class OpponentModel:
    """Offer history per participant → δ estimates → own predicted share and floor."""

    def __init__(self, own_id: int, own_discount: float, grace_rounds: float) -> None:
        self.own_id = own_id
        self.own_discount = own_discount
        self.grace_rounds = grace_rounds
        self._offers: dict[int, list[tuple[int, float]]] = {}

    def record_offer(self, participant: int, turn: int, share: float) -> None:
        """Remember that ``participant`` offered a claim of ``share`` on its ``turn``."""
        self._offers.setdefault(participant, []).append((turn, share))

    def forget(self, participant: int) -> None:
        """Drop a participant that left."""
        self._offers.pop(participant, None)

    def estimate(self, participant: int) -> float | None:
        """``participant``'s δ from the sizes of its shrinking offers, or None.

        Every agent's target starts at 1 on turn 0 and becomes ``max(δ·target, floor)``
        each turn, so an offer of size ``s`` on turn ``t`` is ``δ^t`` exactly while the
        agent is neither capped by a constraint nor held up by its floor. A capped
        claim does not shrink (a plateau); the first offer that shrinks again is below
        the cap, so uncapped, and from then on a floor can only make ``s^(1/t)`` larger
        than ``δ``. Hence the estimate ``min_t s_t^(1/t)`` over the offers smaller than
        their predecessor: exact as soon as one such offer precedes the floor, and an
        upper bound otherwise (the agent showed nothing more).
        """
        best = None
        previous = None
        for turn, size in self._offers.get(participant, []):
            if previous is not None and turn >= 1 and 0.0 < size < previous * _SHRINK_RATIO_MAX:
                candidate = size ** (1.0 / turn)
                best = candidate if best is None else min(best, candidate)
            previous = size
        if best is None:
            return None
        return min(1.0, max(float(best), _DISCOUNT_ESTIMATE_MIN))

    def floor(
        self, order: Sequence[int], own_turn: int, others_moved: bool = False
    ) -> tuple[float | None, float | None, tuple[tuple[int, float], ...]]:
        """``(floor, predicted share, estimates)`` for the current turn order.

        ``predicted`` is the own equilibrium share with the estimates (``None`` before
        any estimate exists). ``floor`` equals it until it lapses, ``grace_rounds`` own
        turns after the turn ``t*`` by which every participant should have discounted 1
        down to its predicted share: then either the estimates were wrong or the claims
        are still sliding into place. Sliding N claims into a tiling moves one neighbour
        per turn and can take up to N rounds, so while ``others_moved`` (some other
        claim changed since this agent's previous turn) the floor holds on up to
        ``t* + grace_rounds + N``; a configuration that stopped moving lets it lapse at
        once (holding out would only run into the step limit).
        """
        estimates = {p: self.estimate(p) for p in order if p != self.own_id}
        known = [d for d in estimates.values() if d is not None]
        if not known:
            return None, None, ()
        # Participants that never shrank twice (accepted early, or constrained) are
        # assumed as patient as the typical estimate, own factor included.
        fill = float(np.median(known + [self.own_discount]))
        deltas = [
            self.own_discount if p == self.own_id else (estimates[p] or fill) for p in order
        ]
        shares = equilibrium_shares(deltas)
        mine = float(shares[list(order).index(self.own_id)])
        reach = [
            np.log(max(s, 1e-12)) / np.log(d) for s, d in zip(shares, deltas, strict=True)
            if d < 1.0
        ]
        due = max(reach, default=0.0) + self.grace_rounds
        holds = own_turn <= due or (others_moved and own_turn <= due + len(order))
        pairs = tuple((p, float(d)) for p, d in estimates.items() if d is not None)
        return (mine if holds else None), mine, pairs
