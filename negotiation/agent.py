"""A negotiating agent: a state machine that consumes and produces messages.

One :class:`NegotiationAgent` per participant. It never blocks and never talks to a
transport: ``handle(message, now_s)`` and ``poll(now_s)`` return the messages to
broadcast. The in-process runner (:mod:`negotiation.runner`) drives a set of them; an
on-board process feeds one agent messages decoded from bytes
(:func:`negotiation.messages.decode`) and sends what it returns.

Protocol (SPEC §2-3, the paper's Fig. 3, generalised to N parties by rounds):

* ``Start`` → every participant answers ``OkToNegotiate`` (or withdraws on a task
  mismatch) → the starter makes the first offer (step 1). Turns then go round the
  participants in ``Start`` order; every move is an ``Offer`` or an ``Accept`` and is
  broadcast, so each agent knows every claim.
* An agent's move (its *turn*): (1) estimate each other's discount factor from the sizes
  of its successive offers (median per-turn ratio); (2) predict its own equilibrium share
  from :func:`negotiation.equilibrium.equilibrium_shares` and set its target to
  ``max(δ · previous target, predicted share)`` (time pressure, but never below what
  the theory says it can expect; the floor lapses ``floor_grace_rounds`` after the turn
  by which everyone should have reached theirs); (3) search its best claim given the
  union of the others' claims (the coalition opponent); if the share it leaves this
  agent alone is within ``accept_tolerance`` of the target it **accepts** and takes that
  claim; (4) otherwise it **counteroffers**: a claim of at most ``target · dim(T)``
  searched to maximise ``g_i`` (hence to reduce overlap), warm-started from its previous
  counteroffer. The first move of every agent claims the maximum possible for it,
  ignoring the others (both claim everything first).
* Agreement: an offer followed by accepts from all other participants (for two parties,
  the responder accepting closes, as in Fig. 3; for N, a full round of satisfied agents).
  After ``max_steps`` moves without it the outcome is ``STEP_LIMIT``.
* A participant that stays silent on its turn for ``timeout_s`` is dropped (the next in
  turn broadcasts ``Withdraw(reason=TIMEOUT)``); its claim is forgotten and the others
  go on with the whole task. Fewer than two participants left: ``FAILED``.

Only claims (parameter vectors) leave an agent; its discount factor, target, position
and constraints stay inside.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum

import numpy as np

from negotiation.errors import NegotiationInputError
from negotiation.events import AgentDecision, AgentDropped, Observer, Outcome
from negotiation.messages import (
    Accept,
    Message,
    Offer,
    OkToNegotiate,
    Start,
    Withdraw,
    WithdrawReason,
)
from negotiation.opponents import OpponentModel
from negotiation.proposals import ProposalLevel
from negotiation.settings import NegotiationSettings
from negotiation.task import Task
from negotiation.valuation import Valuation


class AgentState(Enum):
    """Where the agent is in the protocol."""

    IDLE = "idle"
    STARTING = "starting"
    NEGOTIATING = "negotiating"
    DONE = "done"


def check_discount_factor(value: float, who: str) -> float:
    """``value`` as a float if it is in (0, 1], else a NegotiationInputError naming ``who``."""
    value = float(value)
    if not (np.isfinite(value) and 0.0 < value <= 1.0):
        raise NegotiationInputError(
            f"discount factor {value} of {who} is outside (0, 1]; use e.g. 0.95 (1 = no "
            "time pressure)"
        )
    return value


class NegotiationAgent:
    """One participant. See the module docstring for the protocol.

    ``agent_id`` (0..65535) identifies it on the wire; ``task`` is the shared public task;
    ``valuation`` its private ``g_i``; ``discount_factor`` its private ``δ`` in (0, 1].

    Example (two agents on a toy task, messages passed by hand)::

        a = NegotiationAgent(1, task, Valuation(task), 0.9, settings)
        b = NegotiationAgent(2, task, Valuation(task), 0.9, settings)
        out = a.start([1, 2])              # [Start]
        out = b.handle(out[0])             # [OkToNegotiate]
        out = a.handle(out[0])             # [Offer(step=1)]
        ...                                # until a.state is AgentState.DONE
    """

    def __init__(
        self,
        agent_id: int,
        task: Task,
        valuation: Valuation,
        discount_factor: float,
        settings: NegotiationSettings | None = None,
        observer: Observer | None = None,
    ) -> None:
        if not 0 <= int(agent_id) <= 0xFFFF:
            raise NegotiationInputError(f"agent id {agent_id} must be in 0..65535")
        if valuation.task is not task:
            raise NegotiationInputError(
                f"agent {agent_id}'s valuation was built for another task object"
            )
        self.agent_id = int(agent_id)
        self.task = task
        self.valuation = valuation
        self.discount_factor = check_discount_factor(discount_factor, f"agent {agent_id}")
        self.settings = settings or NegotiationSettings()
        self.observer = observer
        self.rng = np.random.default_rng([self.settings.seed, self.agent_id])
        self._proposals = ProposalLevel(task, valuation, self.settings, self.rng)
        self.state = AgentState.IDLE
        self.outcome: Outcome | None = None
        self.negotiation_id: int | None = None
        self.order: list[int] = []
        self.dropped: list[int] = []
        self.claims: dict[int, np.ndarray] = {}
        self.last_step = 0
        self.max_steps = self.settings.max_steps
        self.target_share = 1.0
        self.predicted_share: float | None = None
        self._holder = 0
        self._accepts_in_row = 0
        self._offer_seen = False
        self._model = OpponentModel(
            self.agent_id, self.discount_factor, self.settings.floor_grace_rounds
        )
        self._turn = 0
        self._oks: set[int] = set()
        self._last_heard_s = 0.0
        self._seen_others: np.ndarray | None = None

    # --- public driving interface -------------------------------------------------------
    def start(self, participants: Sequence[int], now_s: float = 0.0) -> list[Message]:
        """Open a negotiation as its starter; ``participants`` is the turn order, self first."""
        participants = [int(p) for p in participants]
        if not participants or participants[0] != self.agent_id:
            raise NegotiationInputError(
                f"the starter {self.agent_id} must be first in the participants {participants}"
            )
        if self.state is not AgentState.IDLE:
            raise NegotiationInputError(f"agent {self.agent_id} already negotiates")
        message = Start(
            self.settings.negotiation_id,
            self.agent_id,
            tuple(participants),
            self.task.digest(),
            self.settings.max_steps,
        )
        self._open(message, now_s)
        self.state = AgentState.STARTING
        self._oks = {self.agent_id}
        return [message]

    def handle(self, message: Message, now_s: float = 0.0) -> list[Message]:
        """Consume one received message; return the messages to broadcast in answer."""
        if self.state is AgentState.DONE:
            return []
        if isinstance(message, Start):
            return self._on_start(message, now_s)
        if message.negotiation_id != self.negotiation_id or message.sender == self.agent_id:
            return []
        if message.sender not in self.order:
            return []
        self._last_heard_s = now_s
        if isinstance(message, OkToNegotiate):
            if self.state is AgentState.STARTING:
                self._oks.add(message.sender)
                if self._oks >= set(self.order):
                    return self._begin(now_s)
            return []
        if isinstance(message, Withdraw):
            return self._drop(message.subject, message.reason, now_s, announce=False)
        if self.state is not AgentState.NEGOTIATING:
            return []
        expected = self.order[self._holder]
        if message.sender != expected or message.step != self.last_step + 1:
            return []  # out of turn or a stale duplicate: ignored (see module docstring)
        self._record(message)
        return self._act_if_my_turn(now_s)

    def poll(self, now_s: float) -> list[Message]:
        """Check timeouts at time ``now_s``; return messages to broadcast (drops, a move)."""
        timeout = self.settings.timeout_s
        if self.state is AgentState.STARTING and now_s - self._last_heard_s > timeout:
            out: list[Message] = []
            for silent in [p for p in self.order if p not in self._oks]:
                out += self._drop(silent, WithdrawReason.TIMEOUT, now_s, announce=True)
            if self.state is AgentState.STARTING:
                out += self._begin(now_s)
            return out
        if self.state is not AgentState.NEGOTIATING:
            return []
        holder = self.order[self._holder]
        if holder == self.agent_id:
            return []
        limit = timeout * (2.0 if self.last_step == 0 else 1.0)
        if now_s - self._last_heard_s > limit:
            return self._drop(holder, WithdrawReason.TIMEOUT, now_s, announce=True)
        return []

    def withdraw(self) -> list[Message]:
        """Leave the negotiation voluntarily; returns the ``Withdraw`` to broadcast."""
        if self.negotiation_id is None or self.state is AgentState.DONE:
            return []
        message = Withdraw(
            self.negotiation_id, self.agent_id, self.last_step, self.agent_id,
            WithdrawReason.VOLUNTARY,
        )
        self.state, self.outcome = AgentState.DONE, Outcome.FAILED
        return [message]

    @property
    def participants(self) -> tuple[int, ...]:
        """The participants still in the negotiation, in turn order."""
        return tuple(self.order)

    def agreed_claims(self) -> dict[int, np.ndarray]:
        """Latest claim of every remaining participant (the agreement once ``AGREED``)."""
        return {p: self.claims[p].copy() for p in self.order if p in self.claims}

    # --- protocol internals ---------------------------------------------------------------
    def _open(self, start: Start, now_s: float) -> None:
        self.negotiation_id = start.negotiation_id
        self.order = list(start.participants)
        self.max_steps = start.max_steps
        self._last_heard_s = now_s
        self.last_step = 0
        self._holder = 0

    def _on_start(self, message: Start, now_s: float) -> list[Message]:
        if self.state is not AgentState.IDLE or self.agent_id not in message.participants:
            return []
        self._open(message, now_s)
        if message.task_digest != self.task.digest():
            self.state, self.outcome = AgentState.DONE, Outcome.FAILED
            return [
                Withdraw(
                    message.negotiation_id, self.agent_id, 0, self.agent_id,
                    WithdrawReason.TASK_MISMATCH,
                )
            ]
        self.state = AgentState.NEGOTIATING
        return [OkToNegotiate(message.negotiation_id, self.agent_id)]

    def _begin(self, now_s: float) -> list[Message]:
        self.state = AgentState.NEGOTIATING
        return self._act_if_my_turn(now_s)

    def _finish(self, outcome: Outcome) -> None:
        self.state, self.outcome = AgentState.DONE, outcome

    def _record(self, message: Offer | Accept) -> None:
        """Apply one move (own or received) to the shared view of the negotiation."""
        params = np.asarray(message.params, dtype=float)
        self.claims[message.sender] = params
        self.last_step = message.step
        claim_share = float(self.task.dims(params[None, :])[0]) / self.task.dim_total
        self._model.record_claim(message.sender, claim_share)
        if isinstance(message, Offer):
            self._accepts_in_row = 0
            self._offer_seen = True
            self._model.record_offer(message.sender, message.turn, claim_share)
        else:
            self._accepts_in_row += 1
        if self._offer_seen and self._accepts_in_row >= len(self.order) - 1:
            self._finish(Outcome.AGREED)
            return
        if message.step >= self.max_steps:
            self._finish(Outcome.STEP_LIMIT)
            return
        self._holder = (self.order.index(message.sender) + 1) % len(self.order)

    def _drop(
        self, subject: int, reason: WithdrawReason, now_s: float, announce: bool
    ) -> list[Message]:
        if subject not in self.order:
            return []
        index = self.order.index(subject)
        was_holder = index == self._holder
        self.order.remove(subject)
        self.dropped.append(subject)
        self.claims.pop(subject, None)
        self._model.forget(subject)
        self._oks.discard(subject)
        self._accepts_in_row = 0
        self._last_heard_s = now_s
        if index < self._holder:
            self._holder -= 1
        elif was_holder:
            self._holder = index % max(len(self.order), 1)
        self._emit(AgentDropped(self.last_step, self.agent_id, subject, reason.name.lower()))
        if subject == self.agent_id or len(self.order) < 2:
            self._finish(Outcome.FAILED)
            return []
        out: list[Message] = []
        is_next = self.order[self._holder] == self.agent_id
        if announce and (is_next or self.state is AgentState.STARTING):
            out.append(
                Withdraw(self.negotiation_id or 0, self.agent_id, self.last_step, subject, reason)
            )
        if self.state is AgentState.NEGOTIATING and was_holder:
            out += self._act_if_my_turn(now_s)
        return out

    def _act_if_my_turn(self, now_s: float) -> list[Message]:
        if self.state is not AgentState.NEGOTIATING or self.order[self._holder] != self.agent_id:
            return []
        move = self._move()
        self._record(move)
        self._last_heard_s = now_s
        return [move]

    # --- the two levels: protocol (targets) and proposals (search) --------------------------
    def estimated_discount(self, participant: int) -> float | None:
        """This agent's estimate of ``participant``'s δ (None before it shrank twice)."""
        return self._model.estimate(participant)

    def _others_moved(self, others: np.ndarray) -> bool:
        """Did any other claim change since this agent's previous turn? (and remember)"""
        moved = self._seen_others is None or self._seen_others.shape != others.shape or bool(
            np.any(np.abs(self._seen_others - others) > 1e-7)
        )
        self._seen_others = others.copy()
        return moved

    def _others(self) -> np.ndarray:
        rows = [self.claims[p] for p in self.order if p != self.agent_id and p in self.claims]
        if not rows:
            return np.empty((0, self.task.param_count))
        return np.vstack(rows)

    def _move(self) -> Offer | Accept:
        task, settings = self.task, self.settings
        step = self.last_step + 1
        others = self._others()
        if self._turn == 0:
            estimates: tuple[tuple[int, float], ...] = ()
            target = 1.0
        else:
            floor, self.predicted_share, estimates = self._model.floor(
                self.order, self._turn, self._others_moved(others)
            )
            target = max(self.discount_factor * self.target_share, floor or 0.0)
        own = self.claims.get(self.agent_id, task.whole_claim())
        share_left, left_claim = 0.0, None
        if len(others):
            left_claim, share_left = self._proposals.best_left(others, own)
        self.target_share = target
        if left_claim is not None and share_left >= target - settings.accept_tolerance:
            closing = self._offer_seen and self._accepts_in_row >= len(self.order) - 2
            claim = left_claim if closing else self._proposals.fit_target(
                target, others, own, left_claim
            )
            move: Offer | Accept = Accept(
                self.negotiation_id or 0, self.agent_id, step, self._turn, self.last_step,
                tuple(claim),
            )
        else:
            # The first claim is the maximum possible for this agent: it ignores the others.
            versus = others if self._turn > 0 else np.empty((0, task.param_count))
            claim = self._proposals.counteroffer(target, versus, own, left_claim)
            move = Offer(self.negotiation_id or 0, self.agent_id, step, self._turn, tuple(claim))
        self._emit(
            AgentDecision(
                step, self.agent_id, "accept" if isinstance(move, Accept) else "offer",
                move.params,
                float(task.dims(np.asarray(move.params)[None, :])[0]) / task.dim_total,
                share_left, target, self.predicted_share, estimates,
            )
        )
        self._turn += 1
        return move

    def _emit(self, event: object) -> None:
        if self.observer is not None:
            self.observer(event)  # type: ignore[arg-type]
