"""Privacy and private constraints: the no-fly zone never travels; feasibility holds."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from neg_helpers import vehicle
from shapely.geometry import box

from negotiation.area_negotiation import build_area_agent, negotiate_area, team_discount_factors
from negotiation.events import Outcome
from negotiation.messages import Accept, Offer, decode, encode
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.tasks.area import AreaSurveyTask
from negotiation.tasks.area_constraints import ForbiddenZone


def capture(holed_area, team):
    """Run the agents on the real runner, recording every message as it went on the wire."""
    task = AreaSurveyTask(holed_area)
    deltas = team_discount_factors(team)
    agents = [build_area_agent(task, spec, k + 1, d) for k, (spec, d) in
              enumerate(zip(team, deltas, strict=True))]
    wire: list[bytes] = []
    for agent in agents:
        original = agent.handle

        def recording(message, now_s=0.0, _original=original):
            replies = _original(message, now_s)
            wire.extend(encode(r) for r in replies)
            return replies

        agent.handle = recording  # type: ignore[method-assign]
    result = run_negotiation(agents)
    return task, agents, result, wire


def test_no_message_carries_the_forbidden_polygon(holed_area):
    zone = box(150, 500, 350, 700)
    team = [vehicle("uav", 0, 600, 0.945, zones=(zone,)), vehicle("rover", 1200, 0, 0.955)]
    task, agents, result, wire = capture(holed_area, team)
    assert result.outcome is Outcome.AGREED and wire
    coordinates = {np.float32(c).tobytes() for c in shapely.get_coordinates(zone).ravel()}
    spans = agents[0].valuation.constraints[0].spans
    for data in wire:
        message = decode(data)
        if isinstance(message, Offer | Accept):
            assert len(message.params) == task.param_count  # a claim and nothing else
        assert not any(c in data for c in coordinates)
        assert np.float32(spans[0, 0]).tobytes() not in data or isinstance(message, Offer | Accept)
    assert all(len(d) <= 23 for d in wire if decode(d).kind.name in ("OFFER",))


def test_agreement_is_feasible_for_every_agents_constraints(holed_area):
    zones = (box(150, 500, 350, 700),)
    team = [vehicle("uav", 0, 600, 0.94, zones=zones), vehicle("rover", 1200, 0, 0.95),
            vehicle("slow", 1200, 500, 0.96, speed=3.0, endurance=600.0, swath=20.0)]
    task, agents, result, _ = capture(holed_area, team)
    assert result.outcome is Outcome.AGREED
    for agent in agents:
        claim = result.claims[agent.agent_id][None, :]
        assert agent.valuation.feasible(claim)[0]
    # The uav's strip misses the zone, the slow vehicle stays within its capacity.
    uav_claim = task.claim_geometry(result.claims[1])
    assert uav_claim.intersection(zones[0]).area == 0.0
    slow_area = task.dims(result.claims[3][None, :])[0]
    assert slow_area <= 3.0 * 20.0 * 600.0 * 1.001


def test_the_constrained_agent_learns_to_claim_around_the_zone(holed_area):
    """The zone sits where the uav would like to claim: its offers move off it."""
    zone = box(0, 300, 200, 800)
    team = [vehicle("uav", 0, 600, 0.95, zones=(zone,)), vehicle("rover", 1200, 0, 0.95)]
    result = negotiate_area(holed_area, team, NegotiationSettings(seed=2))
    assert result.outcome is Outcome.AGREED
    spans = ForbiddenZone(result.task, zone).spans
    lo, hi = result.claims["uav"]
    assert all(min(hi, s1) - max(lo, s0) <= 1e-9 for s0, s1 in spans)
    assert result.coverage_ratio >= 0.99


def test_forbidden_zone_outside_the_area_changes_nothing(holed_area):
    team = [vehicle("a", 0, 0, 0.9, zones=(box(5000, 5000, 5100, 5100),)),
            vehicle("b", 1200, 0, 0.9)]
    assert negotiate_area(holed_area, team).shares["a"] == pytest.approx(
        negotiate_area(holed_area, [vehicle("a", 0, 0, 0.9), vehicle("b", 1200, 0, 0.9)])
        .shares["a"], abs=1e-6)
