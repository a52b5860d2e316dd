"""Protocol properties: termination, shares, determinism, N parties, drops, events."""

from __future__ import annotations

import numpy as np
import pytest
from neg_helpers import vehicle

from negotiation.agent import AgentState, NegotiationAgent
from negotiation.area_negotiation import negotiate_area
from negotiation.events import (
    AgentDecision,
    AgentDropped,
    NegotiationEnded,
    NegotiationStarted,
    Outcome,
    StepSummary,
)
from negotiation.messages import Offer, OkToNegotiate, Start, Withdraw, WithdrawReason, decode
from negotiation.runner import run_negotiation
from negotiation.settings import NegotiationSettings
from negotiation.tasks.segment import SegmentTask
from negotiation.valuation import Valuation


def segment_agents(deltas, settings=None):
    task = SegmentTask()
    settings = settings or NegotiationSettings()
    positions = np.linspace(0.0, 1.0, len(deltas))
    return [
        NegotiationAgent(i + 1, task, Valuation(task, (float(p),)), d, settings)
        for i, (d, p) in enumerate(zip(deltas, positions, strict=True))
    ]


def test_step_limit_ends_with_a_clear_outcome_not_a_hang():
    agents = segment_agents([0.999, 0.999], NegotiationSettings(max_steps=15))
    result = run_negotiation(agents)
    assert result.outcome is Outcome.STEP_LIMIT
    assert result.steps == 15
    assert all(a.state is AgentState.DONE and a.outcome is Outcome.STEP_LIMIT for a in agents)


def test_shares_are_in_the_unit_interval_at_every_step(holed_area):
    team = [vehicle("a", 0, 0, 0.9), vehicle("b", 1200, 0, 0.93), vehicle("c", 600, 800, 0.95)]
    result = negotiate_area(holed_area, team)
    summaries = [e for e in result.events if isinstance(e, StepSummary)]
    assert summaries
    for summary in summaries:
        assert all(0.0 <= share <= 1.0 for _, share in summary.shares)
        assert summary.uncovered >= 0.0 and summary.overlap >= 0.0
    assert result.outcome is Outcome.AGREED
    assert sum(result.shares.values()) == pytest.approx(1.0, abs=0.01)


def test_determinism_for_a_seed(holed_area):
    team = [vehicle("a", 0, 0, 0.92), vehicle("b", 1200, 800, 0.95)]
    runs = [negotiate_area(holed_area, team, NegotiationSettings(seed=5)) for _ in range(2)]
    assert runs[0].claims == runs[1].claims
    assert runs[0].steps == runs[1].steps

    def decisions(run):
        return [(e.step, e.agent_id, e.action, e.params) for e in run.events
                if isinstance(e, AgentDecision)]

    assert decisions(runs[0]) == decisions(runs[1])


@pytest.mark.parametrize("count", [3, 5])
def test_n_parties_reach_the_predicted_shares_and_cover_the_area(holed_area, count):
    corners = [(0, 0), (1200, 0), (1200, 500), (0, 800), (500, 800)]
    team = [vehicle(f"v{k}", *corners[k], 0.9 + 0.01 * k) for k in range(count)]
    result = negotiate_area(holed_area, team)
    assert result.outcome is Outcome.AGREED
    assert result.coverage_ratio >= 0.99
    for name in result.names:
        assert result.shares[name] == pytest.approx(result.predicted_shares[name], abs=0.01)


def test_event_stream_brackets_the_run_and_reports_g(holed_area):
    seen = []
    result = negotiate_area(holed_area, [vehicle("a", 0, 0, 0.9), vehicle("b", 1200, 0, 0.9)],
                            observer=seen.append)
    assert seen == result.events
    assert isinstance(seen[0], NegotiationStarted) and isinstance(seen[-1], NegotiationEnded)
    summaries = [e for e in seen if isinstance(e, StepSummary)]
    decisions = [e for e in seen if isinstance(e, AgentDecision)]
    assert len(summaries) == len(decisions) == result.steps
    last = summaries[-1]
    assert last.global_coverage == pytest.approx(result.global_coverage_m2)
    assert any(d.predicted_share is not None for d in decisions)
    assert seen[-1].outcome is Outcome.AGREED


def test_an_agent_that_stops_answering_is_dropped_and_the_others_take_everything(holed_area):
    team = [vehicle("a", 0, 0, 0.9), vehicle("b", 1200, 0, 0.92), vehicle("c", 600, 800, 0.94)]
    result = negotiate_area(holed_area, team, silent_after_step={"b": 6})
    assert result.outcome is Outcome.AGREED
    assert result.dropped == ("b",)
    assert set(result.sub_areas) == {"a", "c"}
    assert sum(result.repaired_shares.values()) == pytest.approx(1.0, abs=1e-9)
    assert result.coverage_ratio >= 0.99
    drops = [e for e in result.events if isinstance(e, AgentDropped)]
    assert {e.subject for e in drops} == {2} and {e.reason for e in drops} == {"timeout"}


def test_a_participant_silent_from_the_start_is_dropped_before_the_first_offer(holed_area):
    team = [vehicle("a", 0, 0, 0.9), vehicle("b", 1200, 0, 0.92), vehicle("c", 600, 800, 0.94)]
    result = negotiate_area(holed_area, team, silent_after_step={"c": 0})
    assert result.outcome is Outcome.AGREED
    assert result.dropped == ("c",)


def test_two_parties_with_one_silent_fail_cleanly(holed_area):
    result = negotiate_area(holed_area, [vehicle("a", 0, 0, 0.9), vehicle("b", 1, 1, 0.9)],
                            silent_after_step={"b": 3})
    assert result.outcome is Outcome.FAILED
    assert result.repaired_shares == {"a": pytest.approx(1.0)}


def test_an_agent_driven_by_hand_from_bytes():
    """The on-board mode: one agent per process, fed decoded messages."""
    task = SegmentTask()
    settings = NegotiationSettings()
    starter = NegotiationAgent(1, task, Valuation(task, (0.0,)), 0.9, settings)
    responder = NegotiationAgent(2, task, Valuation(task, (1.0,)), 0.9, settings)
    (start,) = starter.start([1, 2])
    assert isinstance(start, Start)
    (ok,) = responder.handle(start)
    assert isinstance(ok, OkToNegotiate)
    inbox = starter.handle(ok)
    assert isinstance(inbox[0], Offer) and inbox[0].step == 1
    turn = responder
    while starter.state is not AgentState.DONE or responder.state is not AgentState.DONE:
        from negotiation.messages import encode

        inbox = [reply for m in inbox for reply in turn.handle(decode(encode(m)))]
        turn = starter if turn is responder else responder
        assert inbox or (starter.state is AgentState.DONE and responder.state is AgentState.DONE)
    assert starter.outcome is responder.outcome is Outcome.AGREED
    assert {k: tuple(v) for k, v in starter.agreed_claims().items()} == {
        k: tuple(v) for k, v in responder.agreed_claims().items()}


def test_a_different_task_makes_the_participant_withdraw():
    task, other = SegmentTask(), SegmentTask()
    other.public_description = lambda: b"something else"  # type: ignore[method-assign]
    starter = NegotiationAgent(1, task, Valuation(task), 0.9)
    stranger = NegotiationAgent(2, other, Valuation(other), 0.9)
    (start,) = starter.start([1, 2])
    (answer,) = stranger.handle(start)
    assert isinstance(answer, Withdraw) and answer.reason is WithdrawReason.TASK_MISMATCH
    assert starter.handle(answer) == []
    assert starter.outcome is Outcome.FAILED


def test_voluntary_withdraw_lets_the_others_continue():
    agents = segment_agents([0.9, 0.9, 0.9])
    (start,) = agents[0].start([1, 2, 3])
    oks = [a.handle(start)[0] for a in agents[1:]]
    (leave,) = agents[2].withdraw()
    assert leave.subject == 3 and leave.reason is WithdrawReason.VOLUNTARY
    for agent in agents[:2]:
        agent.handle(leave)
    first = [m for ok in oks[:1] for m in agents[0].handle(ok)]
    assert agents[0].participants == (1, 2)
    assert isinstance(first[0], Offer)
