"""Capabilities in g_i and in the time pressure: shares a vehicle can fly, short makespan."""

from __future__ import annotations

import numpy as np
import pytest
from neg_helpers import vehicle

from negotiation.area_negotiation import negotiate_area
from negotiation.capabilities import capability_shares, makespan_s
from negotiation.events import Outcome
from negotiation.settings import NegotiationSettings


def test_slow_short_endurance_vehicle_does_not_get_more_than_it_can_fly(holed_area):
    # Equal patience would give each about a third; the slow one can fly 4 % of the area.
    team = [vehicle("a", 0, 0, 0.95), vehicle("b", 1200, 0, 0.95),
            vehicle("slow", 600, 800, 0.95, speed=2.0, endurance=600.0, swath=20.0)]
    result = negotiate_area(holed_area, team)
    capacity_share = 2.0 * 20.0 * 600.0 / holed_area.area
    assert result.outcome is Outcome.AGREED
    assert result.shares["slow"] <= capacity_share + 1e-4
    assert result.coverage_ratio >= 0.99


def test_derived_discount_factors_give_capability_shares(holed_area):
    rng = np.random.default_rng(11)
    team = [vehicle(f"v{k}", *rng.uniform(0, 1200, 2), speed=float(rng.uniform(6, 16)),
                    endurance=float(rng.uniform(1800, 3600)), swath=float(rng.uniform(20, 50)))
            for k in range(5)]
    result = negotiate_area(holed_area, team, NegotiationSettings(seed=3))
    for row in result.share_report():
        assert row["share"] == pytest.approx(row["capability_share"], abs=0.01)
    expected = capability_shares([(a.speed_m_s, a.swath_m, a.endurance_s) for a in team])
    assert [result.capability_shares[a.name] for a in team] == pytest.approx(expected.tolist())


def test_negotiated_makespan_is_within_five_percent_of_the_centralised_split(holed_area):
    team = [vehicle("fast", 0, 0, speed=16.0, swath=50.0),
            vehicle("mid", 1200, 0, speed=10.0, swath=40.0),
            vehicle("slow", 600, 800, speed=6.0, swath=30.0, endurance=2400.0)]
    result = negotiate_area(holed_area, team)
    speeds = [a.speed_m_s for a in team]
    swaths = [a.swath_m for a in team]
    negotiated = makespan_s([result.sub_areas[a.name].area for a in team], speeds, swaths)
    central = makespan_s([result.capability_shares[a.name] * holed_area.area for a in team],
                         speeds, swaths)
    assert negotiated <= 1.05 * central


def test_the_more_capable_vehicle_gets_the_bigger_share(holed_area):
    team = [vehicle("big", 0, 0, speed=15.0), vehicle("small", 1200, 800, speed=5.0)]
    result = negotiate_area(holed_area, team)
    assert result.shares["big"] > result.shares["small"]
    assert result.discount_factors["big"] > result.discount_factors["small"]
