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
# claim, a floor reached, float32 noise) and say nothing about the discount factor.
_SHRINK_RATIO_MAX = 1.0 - 1e-5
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
        """``participant``'s δ: median per-turn ratio of its shrinking offers, or None.

        With fewer than three shrinking ratios the smallest is used: the one ratio that
        is not a pure ``δ`` step (the step onto its floor) is always the largest.
        """
        history = self._offers.get(participant, [])
        ratios = []
        for (turn_a, size_a), (turn_b, size_b) in zip(history, history[1:], strict=False):
            if turn_b > turn_a and size_a > 0 and size_b < size_a * _SHRINK_RATIO_MAX:
                ratios.append((size_b / size_a) ** (1.0 / (turn_b - turn_a)))
        if not ratios:
            return None
        estimate = float(np.median(ratios)) if len(ratios) >= 3 else float(min(ratios))
        return min(1.0, max(estimate, _DISCOUNT_ESTIMATE_MIN))

    def floor(
        self, order: Sequence[int], own_turn: int
    ) -> tuple[float | None, float | None, tuple[tuple[int, float], ...]]:
        """``(floor, predicted share, estimates)`` for the current turn order.

        ``predicted`` is the own equilibrium share with the estimates (``None`` before
        any estimate exists). ``floor`` equals it until it lapses: ``grace_rounds`` +
        N/2 own turns after the turn by which every participant should have discounted
        1 down to its predicted share (then the estimates were wrong, and holding out
        would only run into the step limit). Sliding N claims into a tiling takes up to
        ~N/2 extra rounds, one neighbour moving per turn, hence the N/2.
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
        due = max(reach, default=0.0) + self.grace_rounds + 0.5 * len(order)
        pairs = tuple((p, float(d)) for p, d in estimates.items() if d is not None)
        return (mine if own_turn <= due else None), mine, pairs
