"""The simulated vehicle's link layer: its sockets, the faults on them, and routing.

:class:`VehicleRadio` owns the :class:`~mavlink_io.sim.endpoint.SimEndpoint` and the two
:class:`~mavlink_io.sim.faults.ImpairedChannel` directions. Frames going out are encoded
per peer (each peer its own sequence numbers) and pass the outbound faults; messages
coming in pass the inbound faults, then :meth:`VehicleRadio.route` decides, as an
autopilot's router does, whether they are for this vehicle, for others, or both:

- no target or target system 0: for us, and forwarded to every other peer;
- our system, component 0 or ours: for us (component 0 also reaches our other
  components, e.g. a companion computer on another link);
- our system, another component: forwarded to the peer where that component was seen;
- another system: forwarded to the peers where that system was seen.

Forwarded frames keep their bytes (and so their signatures). ``silent(now)`` (the
vehicle's: dead, rebooting, in an outage) drops everything both ways.
"""

from __future__ import annotations

from collections.abc import Callable

from mavlink_io.sim.config import SimVehicleConfig
from mavlink_io.sim.endpoint import Peer, SimEndpoint
from mavlink_io.sim.faults import Faults, ImpairedChannel
from mavlink_io.wire import CodecStats, Message, SigningConfig


class VehicleRadio:
    """Sockets + faults + routing for one simulated vehicle (used by its reactor thread)."""

    def __init__(self, config: SimVehicleConfig, faults: Faults,
                 silent: Callable[[float], bool]) -> None:
        self._me = (config.system_id, config.component_id)
        self._faults = faults
        self._silent = silent
        self.endpoint = SimEndpoint(
            config.system_id, config.component_id, bind_host=config.bind_host,
            udp_port=config.udp_port, tcp_port=config.tcp_port, udp_targets=config.udp_targets,
            peer_timeout_s=config.peer_timeout_s)
        self.inbound = ImpairedChannel(config.seed, "in")
        self.outbound = ImpairedChannel(config.seed, "out")
        self._signing_version = -1
        self.now_s = 0.0  # the reactor's clock, set at each tick

    # --- sockets ----------------------------------------------------------------------

    def open(self) -> None:
        self.endpoint.open()

    def close(self) -> None:
        self.endpoint.close()

    def peers(self) -> list[Peer]:
        return self.endpoint.peers()

    def stats(self) -> CodecStats:
        return self.endpoint.stats()

    def next_due_s(self) -> float | None:
        times = [t for t in (self.inbound.next_due_s(), self.outbound.next_due_s())
                 if t is not None]
        return min(times, default=None)

    def apply_signing(self) -> str | None:
        """Follow the faults' signing requirement; a description when it changed."""
        version, req = self._faults.signing()
        if version == self._signing_version:
            return None
        self._signing_version = version
        self.endpoint.set_signing(None if req is None else SigningConfig(
            secret_key=req.secret_key, link_id=0, sign_outgoing=True,
            allow_unsigned_ids=req.allow_unsigned_ids))
        return "required" if req is not None else "off"

    def reboot(self) -> None:
        """Frames in flight are lost; peers and codecs start afresh."""
        self.endpoint.forget_peers()
        self.inbound.clear()
        self.outbound.clear()

    def drop_in_flight(self) -> None:
        self.inbound.clear()
        self.outbound.clear()

    # --- frames -----------------------------------------------------------------------

    def receive(self, ready: list, now: float) -> list[tuple[Peer, Message]]:
        """What arrived and passed the inbound faults at once (delayed ones come from
        :meth:`due_inbound`)."""
        out: list[tuple[Peer, Message]] = []
        for peer, msg in self.endpoint.read(ready, now):
            if self._silent(now):
                continue
            impairment = self._faults.impairment("in")
            out.extend(self.inbound.submit(now, impairment, len(msg.get_msgbuf()), (peer, msg)))
        return out

    def due_inbound(self, now: float) -> list[tuple[Peer, Message]]:
        return self.inbound.due(now)

    def flush(self, now: float) -> None:
        """Put delayed outbound frames on the wire when their time has come."""
        for peer, frame in self.outbound.due(now):
            if not self._silent(now):
                self.endpoint.send(peer, frame)

    def send(self, peer: Peer, msg: Message) -> None:
        if self._silent(self.now_s):
            return
        self._transmit(peer, peer.codec.encode(msg))

    def broadcast(self, msg: Message) -> None:
        if self._silent(self.now_s):
            return
        for peer in self.endpoint.peers():
            self._transmit(peer, peer.codec.encode(msg))

    def _transmit(self, peer: Peer, frame: bytes) -> None:
        impairment = self._faults.impairment("out")
        for p, f in self.outbound.submit(self.now_s, impairment, len(frame), (peer, frame)):
            self.endpoint.send(p, f)

    # --- routing ----------------------------------------------------------------------

    def route(self, peer: Peer, msg: Message) -> bool:
        """Learn where the sender is, forward the message where it is addressed, and say
        whether this vehicle should handle it too."""
        me_sys, me_comp = self._me
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src == self._me:
            return False  # our own frame come back round a loop
        peer.routes.add(src)
        target_system = int(getattr(msg, "target_system", 0) or 0)
        target_component = int(getattr(msg, "target_component", 0) or 0)
        if target_system == 0:
            self._forward(peer, msg, lambda p: True)
            return True
        if target_system != me_sys:
            self._forward(peer, msg, lambda p: any(s == target_system for s, _ in p.routes))
            return False
        if target_component == 0:
            self._forward(peer, msg, lambda p: any(s == me_sys for s, _ in p.routes))
            return True
        if target_component != me_comp:
            self._forward(peer, msg, lambda p: (me_sys, target_component) in p.routes)
            return False
        return True

    def _forward(self, source: Peer, msg: Message, wanted: Callable[[Peer], bool]) -> None:
        frame = None
        for peer in self.endpoint.peers():
            if peer is not source and wanted(peer):
                frame = frame or bytes(msg.get_msgbuf())
                self._transmit(peer, frame)
