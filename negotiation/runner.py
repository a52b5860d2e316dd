"""Drive a set of agents in one process: a broadcast bus on a virtual clock.

Every message an agent returns is encoded to bytes and decoded again before delivery
(:mod:`negotiation.messages`), so an in-process run exercises exactly what an on-board
run sends, and agents can only learn what travels on the wire. Delivery is FIFO, to every
other agent in participant order; the virtual clock advances ``message_latency_s`` per
delivered message and, when nothing is in flight, jumps forward so that timeouts fire.
No wall-clock time enters any decision: a run is a pure function of the agents, their
settings (seed) and the failure schedule.

``silent_after_step`` injects crashes: ``{agent_id: step}`` makes that agent stop
receiving and sending once the negotiation has reached that step (0 = mute from the
start, never even answering ``Start``).

    >>> # see negotiation.area_negotiation.negotiate_area for a complete use
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from negotiation.agent import AgentState, NegotiationAgent
from negotiation.errors import NegotiationInputError
from negotiation.events import (
    NegotiationEnded,
    NegotiationEvent,
    NegotiationStarted,
    Observer,
    Outcome,
    StepSummary,
)
from negotiation.messages import Accept, Offer, Withdraw, decode, encode


@dataclass
class NegotiationResult:
    """What a run produced, as seen by the first agent still running at the end."""

    outcome: Outcome
    steps: int
    participants: tuple[int, ...]
    dropped: tuple[int, ...]
    claims: dict[int, np.ndarray]
    global_coverage: float
    wall_time_s: float
    messages: int
    wire_bytes: int
    predicted_shares: dict[int, float | None]
    target_shares: dict[int, float]
    events: list[NegotiationEvent] = field(default_factory=list)


def _summary(agent: NegotiationAgent, claims: dict[int, np.ndarray], step: int, sender: int,
             action: str) -> StepSummary:
    task = agent.task
    ids = list(claims)
    matrix = np.vstack([claims[i] for i in ids])
    shares = task.dims(matrix) / task.dim_total
    return StepSummary(
        step=step,
        agent_id=sender,
        action=action,
        shares=tuple((i, float(s)) for i, s in zip(ids, shares, strict=True)),
        global_coverage=task.global_coverage(matrix),
        overlap=task.total_overlap(matrix),
        uncovered=task.uncovered(matrix),
        dim_total=task.dim_total,
    )


def run_negotiation(
    agents: Sequence[NegotiationAgent],
    observer: Observer | None = None,
    silent_after_step: Mapping[int, int] | None = None,
    record_steps: bool = True,
) -> NegotiationResult:
    """Run one negotiation among ``agents`` (the first is the starter) to its end.

    ``observer`` receives every event as it happens (they are also returned in
    ``result.events``). ``record_steps=False`` skips the per-step ``StepSummary`` (G,
    overlap, uncovered), which costs a little time per step.
    """
    if len(agents) < 2:
        raise NegotiationInputError(
            f"a negotiation needs at least two agents, got {len(agents)}; add agents"
        )
    ids = [agent.agent_id for agent in agents]
    if len(set(ids)) != len(ids):
        raise NegotiationInputError(f"agent ids {ids} repeat; give each agent its own id")
    silent = dict(silent_after_step or {})
    unknown = set(silent) - set(ids)
    if unknown:
        raise NegotiationInputError(f"silent_after_step names unknown agents {sorted(unknown)}")
    events: list[NegotiationEvent] = []

    def sink(event: NegotiationEvent) -> None:
        events.append(event)
        if observer is not None:
            observer(event)

    for agent in agents:
        agent.observer = sink
    starter = agents[0]
    settings = starter.settings
    by_id = {agent.agent_id: agent for agent in agents}
    claims: dict[int, np.ndarray] = {}
    step = 0
    messages = wire_bytes = 0
    now_s = 0.0
    # Idle jumps: a quarter timeout each, so a drop happens within 25 % of its deadline.
    idle_jump_s = settings.timeout_s / 4.0
    deadline_s = (settings.max_steps + 4 * len(agents) + 8) * settings.timeout_s

    def is_silent(agent_id: int) -> bool:
        return agent_id in silent and step >= silent[agent_id]

    sink(NegotiationStarted(settings.negotiation_id, tuple(ids), starter.task.kind,
                            starter.task.dim_total))
    began = time.perf_counter()
    queue: deque[bytes] = deque()
    if not is_silent(starter.agent_id):
        for message in starter.start(ids, now_s):
            queue.append(encode(message))
    while True:
        live = [a for a in agents if not is_silent(a.agent_id) and a.state is not AgentState.DONE]
        if not live:
            break
        if queue:
            data = queue.popleft()
            messages += 1
            wire_bytes += len(data)
            now_s += settings.message_latency_s
            message = decode(data)
            if isinstance(message, Offer | Accept):
                step = message.step
                claims[message.sender] = np.asarray(message.params, dtype=float)
                if record_steps:
                    action = "offer" if isinstance(message, Offer) else "accept"
                    sink(_summary(starter, claims, step, message.sender, action))
            elif isinstance(message, Withdraw):
                claims.pop(message.subject, None)
            for agent in agents:
                if agent.agent_id == message.sender or is_silent(agent.agent_id):
                    continue
                for reply in agent.handle(message, now_s):
                    queue.append(encode(reply))
            continue
        if now_s > deadline_s:
            break
        now_s += idle_jump_s
        for agent in live:
            for reply in agent.poll(now_s):
                queue.append(encode(reply))
    wall_time_s = time.perf_counter() - began
    viewers = [a for a in agents if not is_silent(a.agent_id)] or list(agents)
    viewer = max(viewers, key=lambda a: a.last_step)
    outcome = viewer.outcome or Outcome.FAILED
    agreed = viewer.agreed_claims()
    coverage = (
        viewer.task.global_coverage(np.vstack(list(agreed.values()))) if agreed else 0.0
    )
    shares = viewer.task.dims(np.vstack(list(agreed.values()))) / viewer.task.dim_total \
        if agreed else np.empty(0)
    sink(
        NegotiationEnded(
            settings.negotiation_id,
            outcome,
            viewer.last_step,
            tuple((i, float(s)) for i, s in zip(agreed, shares, strict=True)),
            coverage,
            wall_time_s,
        )
    )
    remaining = viewer.participants
    return NegotiationResult(
        outcome=outcome,
        steps=viewer.last_step,
        participants=remaining,
        dropped=tuple(i for i in ids if i not in remaining),
        claims=agreed,
        global_coverage=coverage,
        wall_time_s=wall_time_s,
        messages=messages,
        wire_bytes=wire_bytes,
        predicted_shares={i: by_id[i].predicted_share for i in remaining},
        target_shares={i: by_id[i].target_share for i in remaining},
        events=events,
    )
