"""The proposal level (SPEC §2, the paper's Fig. 2): searching claims for one agent.

Two searches per turn, each a warm-started (μ, λ)-ES (:mod:`negotiation.search`):

* :meth:`ProposalLevel.best_left` — the best claim given the others' claims (what is
  left for this agent, ``T_0 \\ T(x_other)``), scored by ``g_i``;
* :meth:`ProposalLevel.counteroffer` — a claim of about the target's size (never more)
  that reduces overlap, scored by :meth:`negotiation.task.Valuation.counteroffer_values`.

The first generation of each holds the task's public suggestions, the agent's own
previous claim and the private constraints' repairs of all of them; the search then
refines. :meth:`ProposalLevel.fit_target` places an accepting agent's target-sized claim
inside the free part it found.
"""

from __future__ import annotations

import numpy as np

from negotiation.claims import as_claims
from negotiation.search import EvolutionSearch, SearchMemory
from negotiation.settings import NegotiationSettings
from negotiation.task import Task
from negotiation.valuation import Valuation


class ProposalLevel:
    """One agent's claim searches, with their warm-start memories."""

    def __init__(
        self, task: Task, valuation: Valuation, settings: NegotiationSettings,
        rng: np.random.Generator,
    ) -> None:
        self.task = task
        self.valuation = valuation
        self.settings = settings
        lower, upper = task.param_bounds()
        self._search = EvolutionSearch(
            lower, upper, rng,
            parents=settings.parents,
            offspring=settings.offspring,
            generations=settings.generations,
            restart_step=settings.restart_step,
        )
        self._limit_supported = task.limit_dim(task.whole_claim()[None, :], 1.0) is not None
        self._memory_left: SearchMemory | None = None
        self._memory_offer: SearchMemory | None = None

    def best_left(self, others: np.ndarray, own: np.ndarray) -> tuple[np.ndarray, float]:
        """Best claim given the others' claims and the exclusive share it leaves this
        agent (0 when the claim violates a hard constraint)."""
        task, valuation = self.task, self.valuation
        hints = task.suggestions(others, None, valuation.position_m)
        result = self._search.maximise(
            lambda c: valuation.values(c, others),
            own,
            memory=self._memory_left,
            extra=self._with_repairs(hints, own),
            project=task.canonical,
        )
        self._memory_left = result.memory
        claim = result.best
        if not valuation.feasible(claim[None, :])[0]:
            return claim, 0.0
        return claim, float(valuation.exclusive_shares(claim[None, :], others)[0])

    def counteroffer(
        self, target: float, others: np.ndarray, own: np.ndarray,
        left_claim: np.ndarray | None,
    ) -> np.ndarray:
        """Best claim of size at most ``target · dim(T)`` against ``others`` (pass none
        for the first claim, the maximum possible for this agent)."""
        task, valuation = self.task, self.valuation
        max_dim = target * task.dim_total

        def objective(claims: np.ndarray) -> np.ndarray:
            return valuation.counteroffer_values(claims, others, target)

        if self._limit_supported:

            def project(claims: np.ndarray) -> np.ndarray:
                limited = task.limit_dim(task.canonical(claims), max_dim)
                assert limited is not None  # this kind limits dims (_limit_supported)
                return task.canonical(limited)
        else:
            project = task.canonical

        extra = [task.suggestions(others, max_dim, valuation.position_m)]
        if left_claim is not None:
            extra.append(left_claim[None, :])
        hints = self._with_repairs(np.vstack(extra), own)
        result = self._search.maximise(
            objective, own, memory=self._memory_offer, extra=hints, project=project
        )
        self._memory_offer = result.memory
        return as_claims(result.best, task.param_count)[0]

    def fit_target(
        self, target: float, others: np.ndarray, own: np.ndarray, left_claim: np.ndarray
    ) -> np.ndarray:
        """An accepting agent's claim while others still have to move: its target's size,
        placed inside the free part it found (so it grabs no more than it asked for)."""
        task, valuation = self.task, self.valuation
        placed = task.place_within(
            left_claim, target * task.dim_total, others, valuation.position_m
        )
        if placed is None:
            placed = self.counteroffer(target, others, own, left_claim)
        placed = task.canonical(placed)[0]
        exclusive = valuation.exclusive_shares(placed[None, :], others)[0]
        ok = exclusive >= target - self.settings.accept_tolerance
        if ok and valuation.feasible(placed[None, :])[0]:
            return placed
        return left_claim

    def _with_repairs(self, hints: np.ndarray, own: np.ndarray) -> np.ndarray:
        """Hints plus the private constraints' repairs of them and of the own claim."""
        base = np.vstack([hints.reshape(-1, self.task.param_count), own[None, :]])
        return np.vstack([base, self.valuation.repaired(base)])
