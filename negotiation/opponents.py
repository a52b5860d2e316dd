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
# Two successive claims within this relative size are a claim "held still".
_PLATEAU_RATIO = 1e-3
# A held claim this far (share of T) under its predicted share counts as held back.
_HELD_BACK_MARGIN = 2e-3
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
        self._claims: dict[int, list[float]] = {}

    def record_offer(self, participant: int, turn: int, share: float) -> None:
        """Remember that ``participant`` offered a claim of ``share`` on its ``turn``."""
        self._offers.setdefault(participant, []).append((turn, share))

    def record_claim(self, participant: int, share: float) -> None:
        """Remember the size of ``participant``'s latest claim (offer or accept)."""
        recent = self._claims.setdefault(participant, [])
        recent.append(share)
        del recent[:-2]

    def forget(self, participant: int) -> None:
        """Drop a participant that left."""
        self._offers.pop(participant, None)
        self._claims.pop(participant, None)

    def _plateau(self, participant: int) -> float | None:
        """The size ``participant`` has held for its last two moves, if it held one."""
        recent = self._claims.get(participant, [])
        if len(recent) < 2 or recent[0] <= 0.0:
            return None
        return recent[1] if abs(recent[1] / recent[0] - 1.0) <= _PLATEAU_RATIO else None

    def _predict(self, order: Sequence[int], deltas: Sequence[float]) -> dict[int, float]:
        """Equilibrium shares, taking others that hold still *below* theirs at their word.

        An agent whose claim stays put under its predicted share is held back by
        something private (a capacity, a zone, a different estimate of the others): it
        is fixed at the size it holds, and the rest of T is shared by the equilibrium of
        the others (the same subgame formula). Without this, everyone's floors would
        sum to less than T and leave a gap nobody claims.
        """
        fixed: dict[int, float] = {}
        for _ in range(len(order)):
            free = [p for p in order if p not in fixed]
            rest = max(0.0, 1.0 - sum(fixed.values()))
            free_deltas = [d for p, d in zip(order, deltas, strict=True) if p in free]
            shares = equilibrium_shares(free_deltas) * rest if len(free) >= 2 else [rest]
            predicted = dict(zip(free, (float(x) for x in shares), strict=True))
            newly = {
                p: size for p in free
                if p != self.own_id and (size := self._plateau(p)) is not None
                and size < predicted[p] - _HELD_BACK_MARGIN
            }
            if not newly:
                break
            fixed.update(newly)
        return {**predicted, **fixed}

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
        predicted = self._predict(order, deltas)
        mine = predicted[self.own_id]
        reach = [
            np.log(max(predicted[p], 1e-12)) / np.log(d)
            for p, d in zip(order, deltas, strict=True) if d < 1.0 and p in predicted
        ]
        due = max(reach, default=0.0) + self.grace_rounds
        holds = own_turn <= due or (others_moved and own_turn <= due + len(order))
        pairs = tuple((p, float(d)) for p, d in estimates.items() if d is not None)
        return (mine if holds else None), mine, pairs
