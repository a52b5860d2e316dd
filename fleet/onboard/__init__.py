"""Negotiation on board: each vehicle's agent on its companion computer, offers over TUNNEL.

The pieces, bottom up: :mod:`~mavlink_io.tunnel.frames` (the bytes in a TUNNEL payload),
:mod:`~mavlink_io.tunnel.endpoint` (reliable ordered messages: fragments, ACKs, resends,
sessions, signing), :mod:`~fleet.onboard.control` (the session messages),
:mod:`~fleet.onboard.agent_process` (:func:`run_agent`, one vehicle's side) and
:mod:`~fleet.onboard.coordinator` (:func:`negotiate_onboard`, the ground station's side).
``docs/onboard-wire-format.md`` describes every byte.
"""

from fleet.onboard.agent_process import AgentOutcome, AgentStatus, run_agent
from fleet.onboard.coordinator import OnboardCoordinator, OnboardResult, negotiate_onboard
from mavlink_io.tunnel import ONBOARD_COMPONENT_ID, TUNNEL_PAYLOAD_TYPE, RetransmitPolicy

__all__ = [
    "ONBOARD_COMPONENT_ID",
    "TUNNEL_PAYLOAD_TYPE",
    "AgentOutcome",
    "AgentStatus",
    "OnboardCoordinator",
    "OnboardResult",
    "RetransmitPolicy",
    "negotiate_onboard",
    "run_agent",
]
