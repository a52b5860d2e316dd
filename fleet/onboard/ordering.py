"""Feed an agent the negotiation's messages in the order the in-process runner would.

The tunnel keeps each sender's messages in order, but messages of different senders
travel different paths and may overtake each other: the move of step 8 can arrive
before the move of step 7 it answers. :class:`NegotiationAgent` ignores a move that is
not the next step (as it must, for a stale duplicate), so a move that arrives early is
held here until the steps before it have been handled:

* ``Offer``/``Accept`` of step ``s``: handled when the agent is at step ``s − 1``; held
  while it is further behind; dropped once it is past ``s`` (stale).
* ``Withdraw`` announced at step ``s``: handled once the agent has reached ``s`` (before
  a move of the same step-plus-one from anyone, since a drop changes whose turn it is).
* ``Start`` and ``OkToNegotiate``: at once.

With every message delivered, the agent therefore sees exactly the sequence a runner
would give it, whatever the network did, which is why the same seed gives the same
agreement on board as on the ground.

    >>> from negotiation.messages import Offer
    >>> feed = CausalFeed(handle=lambda message, now_s: [], step=lambda: 0)
    >>> feed.push(Offer(1, sender=2, step=2, turn=0, params=(0.0, 1.0)), now_s=0.0)
    []
    >>> feed.held
    1
"""

from __future__ import annotations

from collections.abc import Callable

from negotiation.messages import Accept, Message, Offer, Withdraw


class CausalFeed:
    """Holds early messages; ``push`` returns what the agent answered, in order.

    ``handle(message, now_s)`` is the agent's handler, ``step()`` its current step
    (``agent.last_step``).
    """

    def __init__(self, handle: Callable[[Message, float], list[Message]],
                 step: Callable[[], int]) -> None:
        self._handle = handle
        self._step = step
        self._moves: dict[int, list[Offer | Accept]] = {}
        self._withdraws: list[Withdraw] = []
        self.stale = 0

    @property
    def held(self) -> int:
        """Messages waiting for earlier steps."""
        return sum(len(v) for v in self._moves.values()) + len(self._withdraws)

    def push(self, message: Message, now_s: float) -> list[Message]:
        """Take one received message; return the agent's answers to everything it freed."""
        if isinstance(message, Offer | Accept):
            if message.step <= self._step():
                self.stale += 1
                return []
            self._moves.setdefault(message.step, []).append(message)
        elif isinstance(message, Withdraw):
            self._withdraws.append(message)
        else:
            return self._handle(message, now_s) + self.drain(now_s)
        return self.drain(now_s)

    def drain(self, now_s: float) -> list[Message]:
        """Hand over every held message that has become due (call after the agent moved)."""
        out: list[Message] = []
        while True:
            step = self._step()
            due = [w for w in self._withdraws if w.step <= step]
            if due:
                self._withdraws = [w for w in self._withdraws if w.step > step]
                for withdraw in due:
                    out += self._handle(withdraw, now_s)
                continue
            for old in [s for s in self._moves if s <= step]:
                self.stale += len(self._moves.pop(old))
            moves = self._moves.pop(step + 1, None)
            if not moves:
                return out
            for move in moves:
                out += self._handle(move, now_s)
