"""Equilibrium shares of the alternating-offers game, for 2 and for N parties.

The definition used everywhere in the project (the "predicted equilibrium share"):
the **stationary subgame-perfect equilibrium of the N-player rotating-proposer
unanimity game** (Sutton 1986; Herrero 1985), with time counted in *rounds*.
Proposers take turns in the given order, the first proposes first; a proposal needs
everyone's acceptance; after a rejection the next in order proposes. A full round (all
N parties proposing once) discounts party ``j`` by ``δ_j²``, exactly as a round of the
bilateral game (two offers) does, spread evenly over the round's N proposals: one
proposal period costs ``d_j = δ_j^(2/N)``. (Counting periods instead, ``d_j = δ_j``, gives
the first proposer of a 16-party game 2-3 times the last one's share with equal
factors, and no capability-matching factors exist past ~6 parties.) In the stationary
equilibrium proposer ``i`` offers each responder ``j`` exactly ``d_j`` times what ``j``
would get from the next proposer, so with ``z_j`` the share ``j`` keeps when proposing::

    x^i_j = d_j^((j − i) mod N) · z_j        (what j gets when i proposes)
    Σ_j d_j^((j − i) mod N) · z_j = 1         (one equation per proposer i)

The predicted share of ``j`` is ``x^0_j`` (agent 0 is the starter). For ``N = 2``,
``d = δ`` and this is Rubinstein's result: the starter gets ``(1 − δ_r)/(1 − δ_s δ_r)``. The paper prints the
formula as ``(1 − δ1)/(1 − δ1 δ2)``, which matches only if its ``δ1`` names the
*responder*; we use the starter/responder form (SPEC §2).

    >>> round(rubinstein_starter_share(0.945, 0.955), 4)
    0.4614
    >>> [round(float(s), 4) for s in equilibrium_shares([0.945, 0.955])]
    [0.4614, 0.5386]
    >>> shares = equilibrium_shares([0.9, 0.9, 0.9])
    >>> bool(shares[0] > shares[1] > shares[2]), round(float(shares.sum()), 12)
    (True, 1.0)

In the patient limit (``δ_j = e^{−r_j Δ}``, ``Δ → 0``) the shares become proportional
to ``1/r_j``: that is the starting point of :func:`discount_factors_for_shares`, which
then corrects for the finite-step proposer advantage by a fixed-point iteration.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from negotiation.errors import NegotiationInputError


def _check_discounts(discount_factors: Sequence[float] | np.ndarray) -> np.ndarray:
    deltas = np.asarray(discount_factors, dtype=float).reshape(-1)
    if deltas.size < 2:
        raise NegotiationInputError(
            f"an equilibrium needs at least two parties, got {deltas.size}; add agents"
        )
    bad = [float(d) for d in deltas if not (np.isfinite(d) and 0.0 < d <= 1.0)]
    if bad:
        raise NegotiationInputError(
            f"discount factors {bad} are outside (0, 1]; use values such as 0.95"
        )
    return deltas


def rubinstein_starter_share(starter_discount: float, responder_discount: float) -> float:
    """Rubinstein's subgame-perfect share of the starter: ``(1 − δ_r)/(1 − δ_s δ_r)``.

    Both factors equal to 1 make the game indeterminate; the split is then 1/2.

    >>> rubinstein_starter_share(0.5, 0.5)  # (1 - 0.5) / (1 - 0.25)
    0.6666666666666666
    """
    deltas = _check_discounts([starter_discount, responder_discount])
    denominator = 1.0 - deltas[0] * deltas[1]
    if denominator <= 1e-15:
        return 0.5
    return float((1.0 - deltas[1]) / denominator)


def equilibrium_shares(discount_factors: Sequence[float] | np.ndarray) -> np.ndarray:
    """Predicted share of each party (order = proposing order, first = starter).

    See the module docstring for the definition. All factors equal to 1 make every split
    an equilibrium; the equal split is returned then.

    >>> equilibrium_shares([1.0, 1.0]).tolist()
    [0.5, 0.5]
    """
    deltas = _check_discounts(discount_factors)
    count = deltas.size
    positions = np.arange(count)
    # lag[i, j] = (j - i) mod N: how many proposals after i's the responder j proposes.
    lag = (positions[None, :] - positions[:, None]) % count
    exponent = lag * (2.0 / count)
    matrix = deltas[None, :] ** exponent
    try:
        own = np.linalg.solve(matrix, np.ones(count))
    except np.linalg.LinAlgError:
        return np.full(count, 1.0 / count)
    if not np.all(np.isfinite(own)) or np.linalg.cond(matrix) > 1e12:
        return np.full(count, 1.0 / count)
    shares = deltas ** exponent[0] * own
    return shares / shares.sum()


def _solve_rates(shares: np.ndarray, pressure: float, iterations: int,
                 tolerance: float) -> np.ndarray | None:
    """Rates ``r_j = −ln δ_j`` reproducing ``shares`` at overall pressure, or None."""
    count = shares.size
    # Patient-limit start: share_j ∝ 1 / r_j, with r = pressure for the equal share.
    rates = pressure / (count * shares)
    scale = np.exp(np.log(rates).mean())
    for _ in range(iterations):
        achieved = equilibrium_shares(np.exp(-rates))
        if np.max(np.abs(achieved - shares)) < tolerance:
            return rates
        # Getting too much means being too patient: raise the rate in proportion, then
        # restore the overall time pressure (the iteration would otherwise drift in
        # scale, the one direction the shares do not pin down).
        rates = rates * (achieved / shares)
        rates = rates * (scale / np.exp(np.log(rates).mean()))
        if np.max(rates) > _MAX_RATE:
            # A proposer's advantage the others cannot out-wait at this pressure.
            return None
    return None


# δ = e^-3 ≈ 0.05: conceding 95 % per turn is no longer a negotiation.
_MAX_RATE = 3.0


def discount_factors_for_shares(
    target_shares: Sequence[float] | np.ndarray,
    rounds_to_agree: float = 12.0,
    iterations: int = 300,
    tolerance: float = 1e-10,
) -> np.ndarray:
    """Discount factors whose equilibrium (:func:`equilibrium_shares`) gives the targets.

    ``target_shares`` are in proposing order and must be positive and sum to 1. The
    family of solutions has one free scale, the time pressure: it is fixed so that in
    the patient limit an agent with the equal share ``1/N`` would need about
    ``rounds_to_agree`` of its own turns to discount a claim of 1 down to ``1/N``. When
    the first proposer's advantage cannot be compensated at that pressure, the pressure
    is relaxed (×1.5 rounds at a time) until it can.

    >>> deltas = discount_factors_for_shares([0.2, 0.3, 0.5])
    >>> [round(float(s), 6) for s in equilibrium_shares(deltas)]
    [0.2, 0.3, 0.5]
    """
    shares = np.asarray(target_shares, dtype=float).reshape(-1)
    if shares.size < 2:
        raise NegotiationInputError("target shares need at least two parties")
    if not np.all(np.isfinite(shares)) or np.any(shares <= 0.0):
        raise NegotiationInputError(
            f"target shares {shares.tolist()} must all be positive; give every agent some "
            "capability"
        )
    if abs(shares.sum() - 1.0) > 1e-6:
        raise NegotiationInputError(f"target shares sum to {shares.sum():.6f}, not 1")
    if not rounds_to_agree > 0:
        raise NegotiationInputError(f"rounds_to_agree={rounds_to_agree} must be positive")
    rounds = float(rounds_to_agree)
    for _ in range(12):
        rates = _solve_rates(shares, np.log(shares.size) / rounds, iterations, tolerance)
        if rates is not None:
            return np.exp(-rates)
        rounds *= 1.5
    raise NegotiationInputError(
        f"no discount factors reproduce shares {np.round(shares, 4).tolist()}; the shares "
        "are too uneven for the protocol's time pressure"
    )
