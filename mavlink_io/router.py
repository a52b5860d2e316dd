"""A small MAVLink router: forwards frames between links by target system.

Routes are learnt from who speaks where (a system's frames arrive on its link). A frame
addressed to a known system goes to that system's link only; a broadcast (target 0, or
a message without a target) goes to every other link; a frame for an unknown system
goes everywhere but back. Frames are forwarded byte for byte, signature included, so
end-to-end signing survives. Within one link that serves several peers (udpin, tcpin)
addressed frames are relayed too: that is how the companion computers of two vehicles
on one ground-station port exchange TUNNEL messages.

``relayed_components`` narrows what crosses: only frames sent by those components (the
vehicles' companion computers, say) are relayed. A station with a hundred vehicles that
relayed every autopilot's telemetry to every other vehicle would send each link the
whole fleet's traffic (100 vehicles: about 99 times its own), which no radio carries
and which starved the simulator of a 100-vehicle `fleet run`.

Example:
    >>> from mavlink_io.links import open_link
    >>> with open_link("udpin:127.0.0.1:0") as a, open_link("udpin:127.0.0.1:0") as b:
    ...     with Router([a, b]) as router:
    ...         router.routes
    {}
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

from mavlink_io.links import Link, TcpServerLink, UdpLink
from mavlink_io.wire import Message


@dataclass(frozen=True)
class RouterStats:
    forwarded: int
    broadcast: int
    not_forwarded: int  # addressed to us, or to a system on the link it came from


def _multi_peer(link: Link) -> bool:
    return isinstance(link, TcpServerLink) or (
        isinstance(link, UdpLink) and link.address.kind == "udpin")


class Router:
    """Forward frames among ``links``; frames for ``own_system_id`` stay local; with
    ``relayed_components``, only frames from those source components are relayed."""

    def __init__(self, links: Sequence[Link], *, own_system_id: int | None = None,
                 relayed_components: Collection[int] | None = None) -> None:
        self.own_system_id = own_system_id
        self.relayed_components = (frozenset(relayed_components)
                                   if relayed_components is not None else None)
        self._lock = threading.Lock()
        self._links: list[Link] = []
        self._removers: list[Callable[[], None]] = []
        self._routes: dict[int, Link] = {}
        self._forwarded = self._broadcast = self._not_forwarded = 0
        for link in links:
            self.add_link(link)

    def add_link(self, link: Link) -> None:
        with self._lock:
            self._links.append(link)
        self._removers.append(link.add_listener(self._on_message))

    @property
    def routes(self) -> dict[int, str]:
        """System id -> name of the link it was last heard on."""
        with self._lock:
            return {sysid: link.name for sysid, link in self._routes.items()}

    @property
    def stats(self) -> RouterStats:
        return RouterStats(self._forwarded, self._broadcast, self._not_forwarded)

    def _on_message(self, msg: Message, link: Link) -> None:
        src = msg.get_srcSystem()
        with self._lock:
            self._routes[src] = link
        if (self.relayed_components is not None
                and msg.get_srcComponent() not in self.relayed_components):
            self._not_forwarded += 1
            return
        with self._lock:
            target = getattr(msg, "target_system", 0) or 0
            route = self._routes.get(target) if target else None
            links = list(self._links)
        frame = bytes(msg.get_msgbuf())
        if target and target == self.own_system_id:
            self._not_forwarded += 1
            return
        if route is not None:
            if route is link and not (_multi_peer(link) and target != src):
                self._not_forwarded += 1
                return
            route.send_frame(frame, target_system=target)
            self._forwarded += 1
            return
        # Broadcast, or a target we have not heard yet: every other link.
        for other in links:
            if other is not link:
                other.send_frame(frame)
        self._broadcast += 1

    def close(self) -> None:
        for remove in self._removers:
            remove()
        self._removers.clear()

    def __enter__(self) -> Router:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
