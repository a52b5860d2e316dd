"""A transport of its own: reliable, ordered messages between MAVLink components, carried
in ``TUNNEL`` frames over :class:`mavlink_io.links.Link` objects.

Bottom up: :mod:`~mavlink_io.tunnel.frames` (the bytes in a TUNNEL payload: header,
fragments, reassembly), :mod:`~mavlink_io.tunnel.streams` (one ordered stream per sender,
receiver and session), :mod:`~mavlink_io.tunnel.retransmit` (when to resend and when to
give up) and :mod:`~mavlink_io.tunnel.endpoint` (:class:`TunnelEndpoint`: ACKs, resends,
sessions, signing). What travels in it is the user's: :mod:`fleet.onboard` carries a
negotiation's session messages. ``docs/onboard-wire-format.md`` describes every byte.
"""

from mavlink_io.tunnel.endpoint import (
    ONBOARD_COMPONENT_ID,
    Address,
    Delivery,
    RetransmitPolicy,
    TunnelEndpoint,
    TunnelStats,
)
from mavlink_io.tunnel.frames import TUNNEL_PAYLOAD_TYPE
from mavlink_io.types import TunnelFormatError, TunnelSetupError

__all__ = [
    "ONBOARD_COMPONENT_ID",
    "TUNNEL_PAYLOAD_TYPE",
    "Address",
    "Delivery",
    "RetransmitPolicy",
    "TunnelEndpoint",
    "TunnelFormatError",
    "TunnelSetupError",
    "TunnelStats",
]
