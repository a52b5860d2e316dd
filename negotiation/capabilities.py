"""Vehicle capabilities and how they steer the negotiated shares.

A vehicle covers ``speed × swath`` square metres per second and can fly for
``endurance`` seconds, so one flight covers at most ``capacity = speed × swath ×
endurance``. Capabilities enter the negotiation twice:

* in ``g_i``, as a soft :class:`negotiation.tasks.area_constraints.FlightCapacity`
  term: claiming past the capacity lowers the agent's own valuation, so a slow,
  short-endurance vehicle does not take a share it cannot fly;
* in the time pressure, when the user gives no discount factors: each agent's ``δ`` is
  chosen (:func:`negotiation.equilibrium.discount_factors_for_shares`) so that the
  equilibrium the protocol converges to *is* the capability share
  ``capacity_i / Σ capacity`` — a vehicle that can do more is more patient.

    >>> capability_shares([(10.0, 20.0, 600.0), (5.0, 20.0, 600.0)]).round(4).tolist()
    [0.6667, 0.3333]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from negotiation.errors import NegotiationInputError


def flight_capacity_m2(speed_m_s: float, swath_m: float, endurance_s: float, who: str) -> float:
    """``speed × swath × endurance`` in m², after checking each is positive and finite."""
    for name, value in (("speed_m_s", speed_m_s), ("swath_m", swath_m),
                        ("endurance_s", endurance_s)):
        if not (np.isfinite(value) and value > 0):
            raise NegotiationInputError(f"{who}: {name}={value} must be a positive number")
    return float(speed_m_s) * float(swath_m) * float(endurance_s)


def capability_shares(capabilities: Sequence[tuple[float, float, float]]) -> np.ndarray:
    """Each vehicle's ``speed × swath × endurance`` over the team's sum.

    ``capabilities`` holds ``(speed_m_s, swath_m, endurance_s)`` per vehicle.
    """
    capacities = np.array(
        [flight_capacity_m2(v, w, e, f"vehicle #{i}") for i, (v, w, e) in enumerate(capabilities)]
    )
    if capacities.size == 0:
        raise NegotiationInputError("no vehicles given")
    return capacities / capacities.sum()


def makespan_s(areas_m2: Sequence[float], speeds_m_s: Sequence[float],
               swaths_m: Sequence[float]) -> float:
    """Time for the slowest vehicle to cover its area: ``max_i area_i / (speed_i swath_i)``.

    >>> makespan_s([2000.0, 1000.0], [10.0, 5.0], [20.0, 20.0])
    10.0
    """
    areas = np.asarray(areas_m2, dtype=float)
    rates = np.asarray(speeds_m_s, dtype=float) * np.asarray(swaths_m, dtype=float)
    return float(np.max(areas / rates))
