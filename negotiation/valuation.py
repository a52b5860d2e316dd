"""Agent ``i``'s private valuation ``g_i`` (SPEC §1) and its private constraints.

Split from :mod:`negotiation.task` (which re-exports these names): the task is public
and shared, everything here stays inside one agent.

    >>> from negotiation.tasks.segment import SegmentTask
    >>> task = SegmentTask()
    >>> valuation = Valuation(task, position_m=(0.0,))
    >>> valuation.values(np.array([[0.0, 0.4]]), np.array([[0.5, 1.0]])).round(3).tolist()
    [0.796]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from negotiation.claims import FloatArray, as_claims
from negotiation.errors import NegotiationInputError

if TYPE_CHECKING:
    from negotiation.task import Task

# What float32 transport can do to a claim parameter near 1 (2^-23 ≈ 1.2e-7, doubled
# for the two ends): violations this small are rounding, not a claim on a zone.
_FLOAT32_SLACK = 1e-7


@runtime_checkable
class Constraint(Protocol):
    """A private constraint ``C_i`` term: how much a claim violates it.

    ``violations(claims)`` returns, per claim, a non-negative number (0 = satisfied) in
    share units of the task (e.g. the fraction of T inside a forbidden zone). ``hard``
    constraints make a claim unacceptable whenever the violation is positive; soft ones
    only cost ``weight × violation`` in ``g_i``. Constraints never leave the agent.

    A constraint may also offer ``repair(claims) -> (r, k)``: claims near the given ones
    that satisfy it exactly (e.g. cut back to the edge of a zone). The agent adds them to
    its search's first generation, so a constraint's boundary is found exactly instead
    of to the search's step size. It is optional (looked up with ``getattr``).
    """

    # Read-only: the constraints are frozen dataclasses and the agent only reads them.
    @property
    def weight(self) -> float: ...
    @property
    def hard(self) -> bool: ...

    def violations(self, claims: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class ValuationWeights:
    """Weights of the terms of SPEC's ``g_i`` (each term is in share units of ``dim(T)``).

    ``overlap`` must exceed ``reward + size`` so that growing into someone else's claim
    lowers ``g_i`` (otherwise overlaps never shrink); the default ratio 2 keeps the
    gradient clear without drowning the distance term. ``distance`` is small: it only
    breaks ties about *where* to claim, it must not decide *how much*.

    >>> ValuationWeights().overlap > ValuationWeights().reward + ValuationWeights().size
    True
    """

    reward: float = 1.0
    size: float = 1.0
    distance: float = 0.02
    overlap: float = 4.0
    outside: float = 4.0
    size_excess: float = 8.0

    def __post_init__(self) -> None:
        for name in ("reward", "size", "distance", "overlap", "outside", "size_excess"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise NegotiationInputError(
                    f"valuation weight {name}={value} must be a finite non-negative number"
                )


class Valuation:
    """Agent ``i``'s private valuation ``g_i`` (SPEC §1), vectorised over claims.

    ``g_i(S) = w_r g(S)/D + w_s dim(S)/D − w_d dist(pos_i, site(S))/L − Σ_c w_c C_c(S)
    − w_o dim(S ∩ ∪_j S_j)/D − w_out dim(S \\ T)/D`` with ``D = dim(T)`` and
    ``L = task.distance_scale_m``: the others' claims are merged into one coalition
    opponent (SPEC §3), so for two parties the overlap term is exactly SPEC's. Private: position, constraints and weights stay here.

    >>> import numpy as np
    >>> from negotiation.valuation import Valuation
    >>> # (see the module docstring for a runnable example with a toy task)
    """

    def __init__(
        self,
        task: Task,
        position_m: Sequence[float] | np.ndarray | None = None,
        constraints: Sequence[Constraint] = (),
        weights: ValuationWeights | None = None,
    ) -> None:
        self.task = task
        self.position_m = None if position_m is None else tuple(float(p) for p in position_m)
        self.constraints = tuple(constraints)
        self.weights = weights or ValuationWeights()

    def values(self, claims: FloatArray, others: FloatArray) -> FloatArray:
        """``g_i`` of each candidate claim given the others' claims, shape ``(n,)``."""
        return self._values(self.task.canonical(claims), others)[0]

    def _values(self, claims: FloatArray, others: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``g_i`` and ``dim`` of already canonical claims (``dim`` is reused by callers)."""
        task, w = self.task, self.weights
        scale = 1.0 / task.dim_total
        dims = task.dims(claims)
        value = (w.reward * task.rewards(claims) + w.size * dims) * scale
        if w.distance and self.position_m is not None:
            distance = task.start_distances_m(claims, self.position_m)
            value = value - w.distance * distance / task.distance_scale_m
        value = value - self.constraint_cost(claims)
        if len(others):
            # The others act as one coalition opponent (SPEC §3): the overlap term is
            # dim(S ∩ ∪_j S_j), which for two parties is SPEC's Σ_j dim(S ∩ S_j).
            value = value - w.overlap * task.covered_by(claims, others) * scale
        if w.outside:
            value = value - w.outside * task.outside(claims) * scale
        return value, dims

    def counteroffer_values(
        self, claims: FloatArray, others: FloatArray, target_share: float
    ) -> FloatArray:
        """Objective of a counteroffer: ``g_i`` with its size reward replaced by tracking.

        SPEC §2: a counteroffer aims at about ``δ`` times the previous claim's size while
        reducing overlap. So the reward and size terms (which would make the claim grow
        into the others) are swapped for ``−w_size_excess · |dim(S)/D − target_share|``;
        overlap, distance, constraints and the outside part keep their weights.
        ``size_excess`` exceeds ``overlap``, so the claim does not shrink below the target
        merely to avoid overlap, but a hard constraint (weight ≫) still wins.
        """
        task, w = self.task, self.weights
        claims = task.canonical(claims)
        scale = 1.0 / task.dim_total
        value, dims = self._values(claims, others)
        size_terms = (w.reward * task.rewards(claims) + w.size * dims) * scale
        tracking = np.abs(dims * scale - target_share)
        return value - size_terms - w.size_excess * tracking

    def constraint_cost(self, claims: FloatArray) -> FloatArray:
        """``C_i``: the weighted sum of constraint violations per claim."""
        cost = np.zeros(claims.shape[0])
        for constraint in self.constraints:
            cost = cost + constraint.weight * constraint.violations(claims)
        return cost

    def repaired(self, claims: FloatArray) -> FloatArray:
        """The constraints' ``repair`` of ``claims`` (canonical), stacked; may be empty."""
        task = self.task
        claims = task.canonical(claims)
        rows = [claims]
        for constraint in self.constraints:
            repair = getattr(constraint, "repair", None)
            if repair is not None:
                fixed = [task.canonical(repair(r)) for r in rows]
                rows += [f for f in fixed if len(f)]
        stacked = np.vstack(rows[1:]) if len(rows) > 1 else np.empty((0, task.param_count))
        return stacked

    def feasible(self, claims: FloatArray) -> np.ndarray:
        """Boolean per claim: no hard constraint violated.

        Tolerance 1e-7 (share of T): claims cross the wire as float32, which can move a
        claim's end by ~6e-8 into a zone it was cut flush against.
        """
        ok = np.ones(claims.shape[0], dtype=bool)
        for constraint in self.constraints:
            if constraint.hard:
                ok &= constraint.violations(claims) <= _FLOAT32_SLACK
        return ok

    def exclusive_shares(self, claims: FloatArray, others: FloatArray) -> FloatArray:
        """The share of T each claim gives this agent alone: ``(dim(S) − dim(S ∩ ∪ others))/D``.

        This is what the acceptance test compares with the target.
        """
        task = self.task
        claims = as_claims(claims, task.param_count)
        exclusive = task.dims(claims) - task.covered_by(claims, others)
        return np.clip(exclusive, 0.0, None) / task.dim_total
