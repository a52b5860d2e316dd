"""The negotiation's event stream: every step observable, nothing printed.

Agents report their own decisions (``AgentDecision``: what they offered or accepted, the
share it gives them, their target, their predicted equilibrium share, their estimates
of the others' discount factors) and the drops they perform. The runner, which sees
every claim, adds one ``StepSummary`` per offer/accept (the claimed shares, ``G``,
overlap, uncovered part) and brackets the run with ``NegotiationStarted`` /
``NegotiationEnded``. An observer is any callable taking one event; later issues record
the stream to Rerun. Events are local observations: they are never sent to other agents
(an agent's decision event shows its private target, which its messages never do).

Shares are fractions of ``dim(T)``; ``G``, ``overlap`` and ``uncovered`` are in the task's
own units (m² for an area), with ``dim_total`` alongside for normalising.

    >>> events = []
    >>> observer: Observer = events.append
    >>> observer(AgentDropped(step=4, observer_id=1, subject=3, reason="timeout"))
    >>> events[0].subject
    3
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum


class Outcome(StrEnum):
    """How a negotiation ended."""

    #: Every remaining participant accepted the latest configuration.
    AGREED = "agreed"
    #: ``max_steps`` offers/accepts were exchanged without agreement.
    STEP_LIMIT = "step_limit"
    #: Fewer than two participants remain (the others withdrew or were dropped).
    FAILED = "failed"
    #: Nothing to negotiate: a single vehicle takes the whole area.
    OK = "ok"


@dataclass(frozen=True)
class NegotiationStarted:
    """The negotiation opened: participants in turn order, the task's kind and size."""

    negotiation_id: int
    participants: tuple[int, ...]
    task_kind: str
    dim_total: float


@dataclass(frozen=True)
class AgentDecision:
    """One agent's move at ``step``: ``action`` is ``"offer"`` or ``"accept"``.

    ``claim_share`` is ``dim(claim)/dim(T)``; ``share_left`` the best exclusive share the
    agent found given the others' claims; ``target_share`` its (discounted) target after
    this step; ``predicted_share`` the equilibrium share it expects
    (:func:`negotiation.equilibrium.equilibrium_shares`, ``None`` until it has estimates);
    ``estimated_discounts`` its estimates of the others' ``δ`` as ``(agent_id, δ)`` pairs.
    """

    step: int
    agent_id: int
    action: str
    params: tuple[float, ...]
    claim_share: float
    share_left: float
    target_share: float
    predicted_share: float | None
    estimated_discounts: tuple[tuple[int, float], ...]


@dataclass(frozen=True)
class StepSummary:
    """The whole configuration after step ``step`` (computed by whoever sees all claims).

    ``shares`` are ``(agent_id, dim(claim)/dim(T))`` pairs; ``global_coverage`` is SPEC's
    ``G``; ``overlap`` ``Σ_{i<j} dim(T_i ∩ T_j)``; ``uncovered`` ``dim(T \\ ∪ T_i)``.
    """

    step: int
    agent_id: int
    action: str
    shares: tuple[tuple[int, float], ...]
    global_coverage: float
    overlap: float
    uncovered: float
    dim_total: float


@dataclass(frozen=True)
class AgentDropped:
    """``observer_id`` dropped (or saw withdraw) participant ``subject`` at ``step``."""

    step: int
    observer_id: int
    subject: int
    reason: str


@dataclass(frozen=True)
class NegotiationEnded:
    """The end: outcome, number of offer/accept steps, final shares and ``G``."""

    negotiation_id: int
    outcome: Outcome
    steps: int
    shares: tuple[tuple[int, float], ...]
    global_coverage: float
    wall_time_s: float


NegotiationEvent = (
    NegotiationStarted | AgentDecision | StepSummary | AgentDropped | NegotiationEnded
)
Observer = Callable[[NegotiationEvent], None]
