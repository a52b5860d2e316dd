"""When the tunnel resends an unacknowledged fragment, and when it gives up (the resend budget).

    >>> round(RetransmitPolicy().give_up_after_s(), 2)   # no RTT sample yet: 0.25, 0.5, 1, 1...
    10.75
"""

from __future__ import annotations

from dataclasses import dataclass

from mavlink_io.types import TunnelSetupError


@dataclass(frozen=True)
class RetransmitPolicy:
    """When to resend, and when to give up.

    ``first_timeout_s`` is the retry interval before the first RTT sample of a peer;
    afterwards it is ``2·srtt + 4·rttvar`` clamped to ``[min_timeout_s, max_timeout_s]``,
    multiplied by ``backoff`` at every resend of the same fragment (again at most
    ``max_timeout_s``). ``max_sends`` bounds the sends of one fragment, the first one
    included. The defaults give up after about 10 s of silence.

    >>> RetransmitPolicy(max_sends=0)
    Traceback (most recent call last):
    ...
    mavlink_io.types.TunnelSetupError: max_sends=0 must be at least 1 (the first send)
    """

    first_timeout_s: float = 0.25
    min_timeout_s: float = 0.05
    max_timeout_s: float = 1.0
    backoff: float = 2.0
    max_sends: int = 12

    def __post_init__(self) -> None:
        if not 0 < self.min_timeout_s <= self.first_timeout_s <= self.max_timeout_s:
            raise TunnelSetupError(
                f"retransmit timeouts must satisfy 0 < min ({self.min_timeout_s} s) <= first "
                f"({self.first_timeout_s} s) <= max ({self.max_timeout_s} s)")
        if not self.backoff >= 1.0:
            raise TunnelSetupError(f"backoff={self.backoff} must be >= 1 (2 doubles)")
        if self.max_sends < 1:
            raise TunnelSetupError(f"max_sends={self.max_sends} must be at least 1 (the first "
                                    "send)")

    def give_up_after_s(self) -> float:
        """Worst-case time from the first send to giving up, without RTT samples."""
        total, timeout = 0.0, self.first_timeout_s
        for _ in range(self.max_sends):
            total += timeout
            timeout = min(self.max_timeout_s, timeout * self.backoff)
        return total
