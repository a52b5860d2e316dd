"""The proposal level: a (μ, λ) evolution strategy over claim parameter vectors.

The paper searches offers with a (μ, λ)-ES, μ = 1, λ = 6, a candidate being one claim
``x ∈ R^k`` (SPEC §2). Here, per generation, λ children are sampled around the parent
(the mean of the μ best of the previous generation, intermediate recombination) with a
per-parameter Gaussian step ``σ``; the μ best children replace the parent (comma
selection: the parent is discarded, so the search can leave a point the opponent's new
offer made bad). ``σ`` follows Rechenberg's 1/5 success rule, measured per generation:
with ``p`` the fraction of children better than their parent, ``σ ← σ·exp((p − 1/5)/(4/5))``
(grows ×1.45 when half the children improve, shrinks ×0.78 when none does). The best
claim ever scored is returned, so comma selection never loses a good point.

Learning (the paper's §III-A): a search is never started from scratch. Callers keep a
:class:`SearchMemory` per purpose and pass it back; the next search starts from its
last best claim and step size (the step is re-inflated to ``restart_step`` of the range,
because the landscape moved with the opponent's offer). The task's ``suggestions`` and
the caller's extra points join the first generation.

All λ children are scored with one vectorised objective call.

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> search = EvolutionSearch(np.zeros(2), np.ones(2), rng, generations=60)
    >>> result = search.maximise(lambda x: -((x - 0.3) ** 2).sum(axis=1), np.array([0.9, 0.9]))
    >>> bool(np.allclose(result.best, 0.3, atol=2e-2))
    True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from negotiation.errors import NegotiationInputError

Objective = Callable[[np.ndarray], np.ndarray]
Projection = Callable[[np.ndarray], np.ndarray]


@dataclass
class SearchMemory:
    """What one search leaves to the next (the warm start): best claim and step."""

    best: np.ndarray
    step: np.ndarray


@dataclass(frozen=True)
class SearchResult:
    """Best claim found, its objective value, the memory for the next search."""

    best: np.ndarray
    value: float
    memory: SearchMemory
    evaluations: int


class EvolutionSearch:
    """A (μ, λ)-ES with success-rule step adaptation over a box of parameters.

    ``lower``/``upper`` bound the parameters (children are projected by ``project``,
    default clipping). ``generations`` is the budget per call; the search stops early
    once every step is below ``min_step`` of the range (it cannot move any more).
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        rng: np.random.Generator,
        parents: int = 1,
        offspring: int = 6,
        generations: int = 12,
        restart_step: float = 0.05,
        min_step: float = 1e-7,
        target_success: float = 0.2,
    ) -> None:
        if not 1 <= parents <= offspring:
            raise NegotiationInputError(
                f"(mu, lambda) = ({parents}, {offspring}) needs 1 <= mu <= lambda"
            )
        if generations < 1:
            raise NegotiationInputError(f"generations={generations} must be at least 1")
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.span = np.maximum(self.upper - self.lower, 1e-12)
        self.rng = rng
        self.parents = parents
        self.offspring = offspring
        self.generations = generations
        self.restart_step = restart_step
        self.min_step = min_step
        self.target_success = target_success

    def _clip(self, claims: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(claims, self.lower), self.upper)

    def _recombine(self, population: np.ndarray, ranking: np.ndarray) -> np.ndarray:
        """Intermediate recombination: the mean of the μ best (the best itself for μ = 1)."""
        if self.parents == 1:
            return population[ranking[0]].copy()
        return population[ranking[: self.parents]].mean(axis=0)

    def maximise(
        self,
        objective: Objective,
        start: np.ndarray,
        memory: SearchMemory | None = None,
        extra: np.ndarray | None = None,
        project: Projection | None = None,
    ) -> SearchResult:
        """Maximise ``objective`` (vectorised: ``(n, k) -> (n,)``) from ``start``/``memory``."""
        project = project or self._clip
        start = np.asarray(start, dtype=float).reshape(1, -1)
        first = [start]
        if memory is not None:
            first.append(memory.best.reshape(1, -1))
            step = np.maximum(memory.step, self.restart_step * self.span)
        else:
            step = self.restart_step * 2.0 * self.span
        if extra is not None and len(extra):
            first.append(np.asarray(extra, dtype=float).reshape(-1, start.shape[1]))
        candidates = project(np.vstack(first))
        values = objective(candidates)
        evaluations = len(candidates)
        order = np.argsort(-values, kind="stable")
        best, best_value = candidates[order[0]].copy(), float(values[order[0]])
        parent = self._recombine(candidates, order)
        parent_value = best_value
        for _ in range(self.generations):
            if np.all(step < self.min_step * self.span):
                break
            noise = self.rng.standard_normal((self.offspring, parent.size))
            children = project(parent + noise * step)
            child_values = objective(children)
            evaluations += self.offspring
            ranked = np.argsort(-child_values, kind="stable")
            top_value = float(child_values[ranked[0]])
            success = np.count_nonzero(child_values > parent_value) / self.offspring
            step = step * np.exp((success - self.target_success) / (1.0 - self.target_success))
            step = np.minimum(step, self.span)
            parent = self._recombine(children, ranked)
            parent_value = top_value
            if top_value > best_value:
                best, best_value = children[ranked[0]].copy(), top_value
        return SearchResult(best, best_value, SearchMemory(best.copy(), step), evaluations)
