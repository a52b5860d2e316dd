"""Links: a socket or serial port carrying MAVLink 2 frames, with a receiver thread.

Each link owns a :class:`~mavlink_io.wire.MavCodec` (our identity on that link, its
signing set-up and its rejection counts) and calls its listeners from its receiver
thread with every message that decodes. ``send`` may be called from any thread.

Example:
    >>> with open_link("udpin:127.0.0.1:0") as ground, \\
    ...      open_link(f"udpout:127.0.0.1:{ground.local_port}", system_id=1,
    ...                component_id=1) as vehicle:
    ...     got = []
    ...     _ = ground.add_listener(lambda msg, link: got.append(msg.get_type()))
    ...     sent = vehicle.send(vehicle.codec.build("HEARTBEAT", type=2, autopilot=3,
    ...                         base_mode=0, custom_mode=0, system_status=4, mavlink_version=3))
    ...     wait_until(lambda: got, timeout_s=2.0)
    ...     got
    True
    ['HEARTBEAT']
"""

from __future__ import annotations

from mavlink_io.connection_strings import (
    ConnectionStringError,
    LinkAddress,
    LinkError,
    parse_connection_string,
)
from mavlink_io.link_base import Link, LinkStats, Listener, wait_until
from mavlink_io.links_serial import SerialLink
from mavlink_io.links_tcp import TcpClientLink, TcpServerLink
from mavlink_io.links_udp import UdpLink
from mavlink_io.wire import MavCodec, Message, SigningConfig

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER, what QGroundControl uses

__all__ = ["ConnectionStringError", "Link", "LinkAddress", "LinkError", "LinkStats", "Listener",
           "Message",
           "SerialLink", "TcpClientLink", "TcpServerLink", "UdpLink", "open_link",
           "parse_connection_string", "wait_until"]


def open_link(
    connection: str | LinkAddress,
    *,
    system_id: int = GCS_SYSTEM_ID,
    component_id: int = GCS_COMPONENT_ID,
    signing: SigningConfig | None = None,
) -> Link:
    """Open a link from a connection string; MAVLink 2 always, signed if ``signing`` is given.

    ``system_id``/``component_id`` are our identity on the link (a ground station's
    255/190 by default). Raises :class:`ConnectionStringError` for a string we cannot
    read and :class:`LinkError` when the socket or port cannot be opened.
    """
    address = connection if isinstance(connection, LinkAddress) else \
        parse_connection_string(connection)
    codec = MavCodec(system_id, component_id, signing)
    if address.kind in ("udpin", "udpout"):
        return UdpLink(address, codec)
    if address.kind == "tcp":
        return TcpClientLink(address, codec)
    if address.kind == "tcpin":
        return TcpServerLink(address, codec)
    return SerialLink(address, codec)
