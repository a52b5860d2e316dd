"""What the negotiation looks like from outside: the per-step summary, and the ground's replay.

The agents copy every move to the ground station; :class:`GroundView` replays the copies
in step order (they may arrive out of it) and reports one
:class:`negotiation.events.StepSummary` per move, as the in-process runner does, so a
recording of an on-board run shows the same timeline as one of a ground run.
"""

from __future__ import annotations

import numpy as np

from fleet.onboard.ordering import CausalFeed
from negotiation.events import Observer, StepSummary
from negotiation.messages import Accept, Message, Offer, Withdraw
from negotiation.tasks.area import AreaSurveyTask


def step_summary(task: AreaSurveyTask, claims: dict[int, np.ndarray], message: Offer | Accept
                 ) -> StepSummary:
    """The whole configuration after one move, as the in-process runner reports it."""
    ids = list(claims)
    matrix = np.vstack([claims[i] for i in ids])
    shares = task.dims(matrix) / task.dim_total
    return StepSummary(
        step=message.step, agent_id=message.sender,
        action="offer" if isinstance(message, Offer) else "accept",
        shares=tuple((i, float(s)) for i, s in zip(ids, shares, strict=True)),
        global_coverage=task.global_coverage(matrix), overlap=task.total_overlap(matrix),
        uncovered=task.uncovered(matrix), dim_total=task.dim_total)


class GroundView:
    """The moves as the agents copied them, replayed in step order for the events."""

    def __init__(self, task: AreaSurveyTask, emit: Observer) -> None:
        self.task = task
        self.step = 0
        self.messages = 0
        self.wire_bytes = 0
        self._claims: dict[int, np.ndarray] = {}
        self._emit = emit
        self.feed = CausalFeed(self._apply, lambda: self.step)

    def _apply(self, message: Message, now_s: float) -> list[Message]:
        if isinstance(message, Offer | Accept) and message.step == self.step + 1:
            self.step = message.step
            self._claims[message.sender] = np.asarray(message.params, dtype=float)
            self._emit(step_summary(self.task, self._claims, message))
        elif isinstance(message, Withdraw):
            self._claims.pop(message.subject, None)
        return []
