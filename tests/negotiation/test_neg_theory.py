"""Theory: the one-dimensional protocol against Rubinstein's formula, and the N-party
equilibrium this project defines (negotiation.equilibrium)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from negotiation.agent import NegotiationAgent
from negotiation.equilibrium import (
    discount_factors_for_shares,
    equilibrium_shares,
    rubinstein_starter_share,
)
from negotiation.events import Outcome
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.tasks.segment import SegmentTask
from negotiation.valuation import Valuation

# From 0.9 up the more patient agent gets more whoever starts; below, the first-mover
# advantage can beat patience (e.g. δ_s = 0.5, δ_r = 0.6 gives the starter 0.571).
GRID = (0.9, 0.93, 0.96, 0.98)


def play(starter_delta: float, responder_delta: float, seed: int = 0) -> tuple[float, float]:
    """Run the real protocol on [0, 1]; starter near 0, responder near 1."""
    task = SegmentTask()
    settings = NegotiationSettings(seed=seed)
    starter = NegotiationAgent(1, task, Valuation(task, (0.0,)), starter_delta, settings)
    responder = NegotiationAgent(2, task, Valuation(task, (1.0,)), responder_delta, settings)
    result = run_negotiation([starter, responder])
    assert result.outcome is Outcome.AGREED
    shares = {i: float(task.dims(c[None, :])[0]) for i, c in result.claims.items()}
    return shares[1], shares[2]


def test_rubinstein_formula_matches_spec_example():
    assert rubinstein_starter_share(0.945, 0.955) == pytest.approx(0.4614, abs=5e-5)
    assert equilibrium_shares([0.945, 0.955])[1] == pytest.approx(0.5386, abs=5e-5)


@pytest.mark.parametrize(("starter_delta", "responder_delta"), list(itertools.product(GRID, GRID)))
def test_protocol_outcome_is_the_equilibrium(starter_delta, responder_delta):
    starter, responder = play(starter_delta, responder_delta)
    expected = rubinstein_starter_share(starter_delta, responder_delta)
    assert starter == pytest.approx(expected, abs=0.01)
    assert starter + responder == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize(("low", "high"), [(a, b) for a, b in itertools.combinations(GRID, 2)])
def test_the_more_patient_agent_gets_more(low, high):
    patient_responds = play(low, high)
    assert patient_responds[1] > patient_responds[0]
    patient_starts = play(high, low)
    assert patient_starts[0] > patient_starts[1]


def test_equal_patience_gives_the_first_mover_the_larger_share():
    starter, responder = play(0.95, 0.95)
    assert starter > responder


def test_n_party_equilibrium_sums_to_one_and_reduces_to_rubinstein():
    rng = np.random.default_rng(3)
    for count in (2, 3, 5, 16):
        deltas = rng.uniform(0.8, 0.99, count)
        shares = equilibrium_shares(deltas)
        assert shares.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(shares > 0)
    assert equilibrium_shares([0.7, 0.9])[0] == pytest.approx(rubinstein_starter_share(0.7, 0.9))


def test_n_party_equilibrium_is_stationary():
    """Each proposer's offer gives every responder exactly its discounted continuation."""
    deltas = np.array([0.9, 0.8, 0.95, 0.85])
    count = deltas.size
    per_period = deltas ** (2.0 / count)
    shares = equilibrium_shares(deltas)
    # Reconstruct z (own-proposal shares) from x^0 and check proposer 1's budget.
    own = shares / per_period ** np.arange(count)
    lag_from_1 = (np.arange(count) - 1) % count
    assert np.sum(per_period**lag_from_1 * own) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("count", [2, 3, 8, 32])
def test_discount_factors_for_shares_inverts_the_equilibrium(count):
    rng = np.random.default_rng(count)
    targets = rng.uniform(0.5, 2.0, count)
    targets /= targets.sum()
    deltas = discount_factors_for_shares(targets)
    assert np.all((deltas > 0) & (deltas <= 1))
    assert equilibrium_shares(deltas) == pytest.approx(targets, abs=1e-8)


def test_a_bigger_target_share_means_more_patience():
    deltas = discount_factors_for_shares([0.25, 0.25, 0.5])
    assert deltas[2] > deltas[1]
