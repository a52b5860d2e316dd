"""The (μ, λ) evolution strategy of the proposal level."""

from __future__ import annotations

import numpy as np
import pytest

from negotiation.errors import NegotiationInputError
from negotiation.search import EvolutionSearch


def sphere(centre: float):
    return lambda x: -((x - centre) ** 2).sum(axis=1)


def test_converges_on_a_smooth_objective():
    search = EvolutionSearch(np.zeros(3), np.ones(3), np.random.default_rng(1), generations=80)
    result = search.maximise(sphere(0.3), np.full(3, 0.9))
    assert np.allclose(result.best, 0.3, atol=0.02)
    assert result.evaluations == 1 + 80 * 6


def test_step_size_adapts_downward_near_an_optimum():
    search = EvolutionSearch(np.zeros(2), np.ones(2), np.random.default_rng(2), generations=60)
    result = search.maximise(sphere(0.5), np.full(2, 0.5))
    assert np.all(result.memory.step < 0.05)


def test_warm_start_keeps_the_best_point_found_before():
    search = EvolutionSearch(np.zeros(2), np.ones(2), np.random.default_rng(3), generations=1)
    first = search.maximise(sphere(0.7), np.full(2, 0.7))
    # A bad start with the memory of the previous search still returns the old best.
    second = search.maximise(sphere(0.7), np.zeros(2), memory=first.memory)
    assert second.value >= first.value - 1e-12


def test_extra_candidates_join_the_first_generation():
    search = EvolutionSearch(np.zeros(1), np.ones(1), np.random.default_rng(4), generations=1)
    result = search.maximise(sphere(0.123), np.zeros(1), extra=np.array([[0.123]]))
    assert result.best[0] == pytest.approx(0.123)


def test_mu_and_lambda_are_configurable_and_checked():
    search = EvolutionSearch(np.zeros(2), np.ones(2), np.random.default_rng(5), parents=3,
                             offspring=12, generations=40)
    result = search.maximise(sphere(0.4), np.full(2, 0.9))
    assert np.allclose(result.best, 0.4, atol=0.03)
    assert result.evaluations == 1 + 40 * 12
    with pytest.raises(NegotiationInputError, match="mu"):
        EvolutionSearch(np.zeros(1), np.ones(1), np.random.default_rng(0), parents=7)


def test_same_seed_same_result():
    results = [
        EvolutionSearch(np.zeros(2), np.ones(2), np.random.default_rng(9)).maximise(
            sphere(0.2), np.full(2, 0.8)).best
        for _ in range(2)
    ]
    assert np.array_equal(results[0], results[1])
