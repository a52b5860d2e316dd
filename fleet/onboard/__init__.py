"""Negotiation on board: each vehicle's agent on its companion computer, offers over TUNNEL.

The session logic over the TUNNEL transport of :mod:`mavlink_io.tunnel` (reliable
ordered messages: fragments, ACKs, resends, sessions, signing), bottom up:
:mod:`~fleet.onboard.control` (the session messages),
:mod:`~fleet.onboard.agent_process` (:func:`run_agent`, one vehicle's side) and
:mod:`~fleet.onboard.coordinator` (:func:`negotiate_onboard`, the ground station's side).
``docs/onboard-wire-format.md`` describes every byte.
"""

from fleet.onboard.agent_process import AgentOutcome, AgentStatus, run_agent
from fleet.onboard.coordinator import OnboardCoordinator, OnboardResult, negotiate_onboard

__all__ = [
    "AgentOutcome",
    "AgentStatus",
    "OnboardCoordinator",
    "OnboardResult",
    "negotiate_onboard",
    "run_agent",
]
