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

# Ratios of successive offer sizes at or above this are "not shrinking" (a constrained
# claim, a floor reached, a search that found a claim a little off its target size) and
# say nothing about the discount factor. Agents more patient than 0.99 per turn are
# therefore never estimated; they get the fill-in value (see floor()).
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
        """``participant``'s δ from the per-turn ratios of its shrinking offers, or None.

        An unconstrained agent shrinks by exactly ``δ`` every turn until its floor. A
        ratio is *clean* when the step before it also shrank (or it starts from a first
        claim on everything): the first shrink after a plateau (a capped claim, a
        constraint) starts from an arbitrary size and says little. The true value is
        the ratio that repeats, so the most common clean ratio (binned to 1e-3) is
        taken when one repeats; otherwise the smallest clean ratio (the other clean
        ones are steps onto a floor or a floor drifting as estimates improve, all
        larger than ``δ``); without clean ratios, the median of three or more shrinking
        ratios, or the smallest of fewer.
        """
        history = self._offers.get(participant, [])
        ratios, clean = [], []
        shrinking_before = bool(history) and history[0][1] >= 1.0 - 1e-6
        for (turn_a, size_a), (turn_b, size_b) in zip(history, history[1:], strict=False):
            shrinks = turn_b > turn_a and size_a > 0 and size_b < size_a * _SHRINK_RATIO_MAX
            if shrinks:
                ratio = (size_b / size_a) ** (1.0 / (turn_b - turn_a))
                ratios.append(ratio)
                if shrinking_before:
                    clean.append(ratio)
            shrinking_before = shrinks
        if not ratios:
            return None
        values = np.asarray(clean)
        bins, counts = np.unique(np.round(values, 3), return_counts=True)
        if values.size and counts.max() >= 2:
            common = bins[np.argmax(counts)]  # first (smallest) bin among equals
            estimate = float(values[np.round(values, 3) == common].mean())
        elif values.size:
            estimate = float(values.min())
        elif len(ratios) >= 3:
            estimate = float(np.median(ratios))
        else:
            estimate = float(min(ratios))
        return min(1.0, max(estimate, _DISCOUNT_ESTIMATE_MIN))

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
