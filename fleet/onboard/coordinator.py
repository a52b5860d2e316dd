"""The ground station's side of an on-board negotiation: open, watch, collect, close.

The ground station does not negotiate. :func:`negotiate_onboard` opens a session with
the vehicles' agents (:mod:`fleet.onboard.agent_process`, one per companion computer),
waits ``join_timeout_s`` for them to join, leaves out those that never answer, tells
the others to go (in turn order, the first one starts), watches the moves they copy to
it, collects every agent's report of the end and closes the session. It routes the
agents' TUNNEL frames between its links for them unless something else already does
(a :class:`mavlink_io.gcs.GroundStation` built with ``route_between_links=True``).

The result carries the same :class:`negotiation.area_negotiation.AreaAgreement` that the
ground mode's :func:`negotiation.area_negotiation.negotiate_area` returns for the vehicles
that took part (same seed, same agreement), plus what only an on-board run knows: who
was left out, who refused, whether every report agreed, the tunnel's counts.

Example (agents already running on the vehicles' companion computers)::

    from mavlink_io.gcs import GroundStation
    with GroundStation(["udpin:0.0.0.0:14550"], route_between_links=True) as gcs:
        result = negotiate_onboard(config, gcs)
    print(result.agreement.shares, result.left_out)
"""

from __future__ import annotations

import dataclasses
import logging
import secrets
import time
from collections.abc import Callable, Sequence

import numpy as np

from fleet.config import FleetConfig
from fleet.negotiation_inputs import agent_spec, load_survey, starts_from_config
from fleet.onboard.agreement import area_agreement, parts_to_check, repaired_parts
from fleet.onboard.control import (
    Close,
    ControlMessage,
    Go,
    Join,
    Open,
    Part,
    Refuse,
    Report,
    Verdict,
    decode_control,
    encode_control,
)
from fleet.onboard.errors import OnboardSetupError
from fleet.onboard.results import OnboardResult, Settled
from fleet.onboard.system_ids import vehicle_system_ids
from fleet.onboard.views import GroundView
from fleet.planning import negotiate_ground
from mavlink_io.gcs import GroundStation
from mavlink_io.links import Link
from mavlink_io.router import Router
from mavlink_io.tunnel import (
    ONBOARD_COMPONENT_ID,
    Address,
    Delivery,
    RetransmitPolicy,
    TunnelEndpoint,
    TunnelFormatError,
)
from negotiation.area_negotiation import AreaAgentSpec, AreaAgreement, team_discount_factors
from negotiation.errors import MessageDecodeError, PartitionError
from negotiation.events import (
    NegotiationEnded,
    NegotiationEvent,
    NegotiationStarted,
    Observer,
    Outcome,
)
from negotiation.messages import decode

_log = logging.getLogger(__name__)

#: Given the vehicles that take part (agent ``k`` is ``names[k - 1]``), an observer or None.
ObserverFactory = Callable[[Sequence[str]], Observer | None]


class OnboardCoordinator:
    """Runs on-board negotiation sessions over the ground station's links.

    ``links``: a :class:`GroundStation`, one link or several. ``route``: forward the
    agents' frames between (and within) the links for the session; default: yes,
    unless the ground station already routes. Close it (or use ``with``) to stop.
    """

    def __init__(
        self,
        config: FleetConfig,
        links: GroundStation | Link | Sequence[Link],
        *,
        route: bool | None = None,
        observer: Observer | None = None,
        observer_for: ObserverFactory | None = None,
        policy: RetransmitPolicy | None = None,
    ) -> None:
        self.config = config
        self.observer = observer
        self.observer_for = observer_for
        if isinstance(links, GroundStation):
            link_list = list(links.links)
            already_routed = links.router is not None
        else:
            link_list = [links] if isinstance(links, Link) else list(links)
            already_routed = False
        if not link_list:
            raise OnboardSetupError("the ground station has no links to negotiate over")
        key = config.signing_key()
        if key is not None:
            for link in link_list:
                signing = link.codec.signing
                if signing is None or signing.secret_key != key:
                    raise OnboardSetupError(
                        f"{config.path} signs the fleet but link {link.name} is "
                        f"{'unsigned' if signing is None else 'signed with another key'}; "
                        "open it with signing_for_link(config.signing_key())")
        self.survey = load_survey(config, zones_of=())  # the station needs no zones here
        self.task = self.survey.task()
        self.system_ids = vehicle_system_ids(config)
        self.tunnel = TunnelEndpoint(link_list, policy=policy, require_signed=key is not None)
        route = (not already_routed) if route is None else route
        self._router = Router(link_list, own_system_id=self.tunnel.address.system_id) \
            if route else None

    def close(self) -> None:
        self.tunnel.close()
        if self._router is not None:
            self._router.close()

    def __enter__(self) -> OnboardCoordinator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- one session ----------------------------------------------------------------

    def negotiate(
        self,
        participants: Sequence[str] | None = None,
        *,
        session_id: int | None = None,
        join_timeout_s: float | None = None,
        stall_timeout_s: float | None = None,
    ) -> OnboardResult:
        """Negotiate among ``participants`` (vehicle names, turn order; default: all).

        ``join_timeout_s`` (default the fleet's ``agent_timeout_s``) is how long agents
        have to join; ``stall_timeout_s`` (default 3 × that + 2 s) how long the ground
        waits without hearing anything before it settles for the reports it has.
        """
        names = self._check_participants(participants)
        settings = self.config.negotiation
        timeout_s = settings.agent_timeout_s
        join_timeout_s = timeout_s if join_timeout_s is None else join_timeout_s
        stall_timeout_s = 3.0 * timeout_s + 2.0 if stall_timeout_s is None else stall_timeout_s
        session = session_id if session_id is not None else secrets.randbelow(2**32 - 1) + 1
        self.tunnel.accept_sessions({session})
        began = time.monotonic()
        events: list[NegotiationEvent] = []

        def emit(event: NegotiationEvent) -> None:
            events.append(event)
            for sink in sinks:
                sink(event)

        invitation = Open(tuple(self.system_ids[n] for n in names), self.task.digest(),
                          settings.seed, settings.max_steps, timeout_s)
        joined, refused, early = self._collect_joins(names, session, invitation,
                                                     join_timeout_s)
        order = [n for n in names if n in joined]
        left_out = tuple(n for n in names if n not in joined and n not in refused)
        for name in left_out:
            _log.warning("vehicle %s never answered the invitation; going on without it", name)
        for name in names:
            if name not in joined:
                self.tunnel.cancel(self._address(name))
        sinks = [self.observer] if self.observer is not None else []
        if self.observer_for is not None and len(order) >= 2:
            bound = self.observer_for(tuple(order))  # agent k is order[k - 1]
            if bound is not None:
                sinks.append(bound)
        view = GroundView(self.task, emit)
        reports: dict[str, Report] = {}
        if len(order) >= 2:
            go = Go(tuple(self.system_ids[n] for n in order))
            for name in order:
                self._send(self._address(name), session, go)
            emit(NegotiationStarted(session, tuple(range(1, len(order) + 1)), self.task.kind,
                                    self.task.dim_total))
            for delivery in early:
                self._observe(delivery, order, view)
            reports = self._collect_reports(order, session, view, stall_timeout_s)
        try:
            end = self._settle(order, reports, session, stall_timeout_s)
        finally:
            for name in order:
                self._send(self._address(name), session, Close())
            self.tunnel.flush(min(2.0, timeout_s))
        agreement = area_agreement(
            self.task, self._public_specs(order), self._deltas(order), outcome=end.outcome,
            steps=end.steps if end.steps is not None else view.step, remaining=end.remaining,
            dropped=end.dropped, claims=end.claims, repaired=end.parts,
            wall_time_s=time.monotonic() - began, messages=view.messages,
            wire_bytes=view.wire_bytes, events=events)
        if agreement.sub_areas and len(agreement.sub_areas) >= 2:
            agreement = self._station_division(list(agreement.sub_areas), agreement)
        emit(NegotiationEnded(session, agreement.outcome, agreement.steps,
                              tuple((order.index(n) + 1, s) for n, s in agreement.shares.items()),
                              agreement.global_coverage_m2, agreement.wall_time_s))
        return OnboardResult(
            agreement=agreement, session_id=session, invited=tuple(names),
            joined=tuple(order), left_out=left_out, refused=refused,
            missing_reports=end.missing, unverified=end.unverified, consistent=end.consistent,
            reports=reports, tunnel=self.tunnel.stats)

    def _station_division(self, names: list[str], session: AreaAgreement) -> AreaAgreement:
        """The division among the vehicles that took part, its cut bargains run here.

        The on-board session settles who takes part (joined, answered, not dropped); the
        recursive cut bargains of :mod:`negotiation.division` then run at the station
        with the station's copy of the fleet file, so both modes reach the same division
        for the same seed. (Carrying the cut bargains over TUNNEL is still to do.)"""
        # Only the vehicles taking part: a refusing agent's zone may cover everything.
        config = dataclasses.replace(self.config, vehicles=tuple(
            v for v in self.config.vehicles if v.name in names))
        survey = load_survey(config)
        division = negotiate_ground(config, survey, starts_from_config(config, survey),
                                    names=names)
        division.events[:0] = session.events  # the session's traffic, for the record
        division.dropped = session.dropped
        return division

    def _check_participants(self, participants: Sequence[str] | None) -> list[str]:
        names = list(participants) if participants is not None else \
            [v.name for v in self.config.vehicles]
        for name in names:
            self.config.vehicle(name)  # ConfigError naming the vehicles there are
        if len(set(names)) != len(names):
            raise OnboardSetupError(f"participants {names} repeat a vehicle")
        if not names:
            raise OnboardSetupError("no participants: name at least two vehicles")
        return names

    def _collect_joins(self, names: list[str], session: int, invitation: Open,
                       timeout_s: float) -> tuple[set[str], dict[str, str], list[Delivery]]:
        """Invite every vehicle and wait for the answers. An invitation given up after the
        resend budget (an agent still booting) is sent again while the window lasts."""
        joined: set[str] = set()
        refused: dict[str, str] = {}
        early: list[Delivery] = []
        pending = {name: self._send(self._address(name), session, invitation)
                   for name in names}
        deadline = time.monotonic() + timeout_s
        name: str | None  # also a delivery's sender, None when no vehicle of ours sent it
        while len(joined) + len(refused) < len(names) and time.monotonic() < deadline:
            given_up = set(self.tunnel.abandoned())
            for name, sequence in list(pending.items()):
                if (self._address(name), session, sequence) in given_up:
                    pending[name] = self._send(self._address(name), session, invitation)
            delivery = self.tunnel.receive(0.05)
            if delivery is None or delivery.session_id != session:
                continue
            name = self._vehicle_at(delivery.sender, names)
            if name is None:
                continue
            if not delivery.control:
                early.append(delivery)
                continue
            message = self._control(delivery)
            if isinstance(message, Join):
                if message.task_digest == self.task.digest():
                    joined.add(name)
                else:
                    refused[name] = "its survey area differs"
            elif isinstance(message, Refuse):
                refused[name] = message.reason.name.lower().replace("_", " ")
            if name in joined or name in refused:
                pending.pop(name, None)
        return joined, refused, early

    def _collect_reports(self, order: list[str], session: int, view: GroundView,
                         stall_timeout_s: float) -> dict[str, Report]:
        reports: dict[str, Report] = {}
        last_heard = time.monotonic()
        while time.monotonic() - last_heard < stall_timeout_s:
            if self._all_reported(order, reports):
                break
            delivery = self.tunnel.receive(0.05)
            if delivery is None or delivery.session_id != session:
                continue
            last_heard = time.monotonic()
            name = self._vehicle_at(delivery.sender, order)
            if name is None:
                continue
            if delivery.control:
                message = self._control(delivery)
                if isinstance(message, Report) and message.agent_id == self.system_ids[name]:
                    reports[name] = message
            else:
                self._observe(delivery, order, view)
        return reports

    @staticmethod
    def _all_reported(order: list[str], reports: dict[str, Report]) -> bool:
        viewer = _viewer(order, reports)
        if viewer is None:
            return False
        return all(order[i - 1] in reports for i in viewer.participants)

    def _observe(self, delivery: Delivery, order: list[str], view: GroundView) -> None:
        try:
            message = decode(delivery.data)
        except MessageDecodeError as exc:
            _log.warning("undecodable negotiation message from %s: %s", delivery.sender, exc)
            return
        if not 1 <= message.sender <= len(order) or \
                self._address(order[message.sender - 1]) != delivery.sender:
            return
        view.messages += 1
        view.wire_bytes += len(delivery.data)
        view.feed.push(message, 0.0)

    def _settle(self, order: list[str], reports: dict[str, Report], session: int,
                timeout_s: float) -> Settled:
        """From the reports to the parts: the viewer's claims, the merged repair, and the
        check of every part that grew (raises PartitionError if a zone forbids one)."""
        viewer = _viewer(order, reports)
        if viewer is None:
            remaining = order if len(order) == 1 else []
            claims: dict[str, tuple[float, ...]] = {n: (0.0, 1.0) for n in remaining}
            return Settled(Outcome.FAILED, None, remaining, [], claims,
                            repaired_parts(remaining, claims, {}), tuple(order), (), not reports)
        remaining = [order[i - 1] for i in viewer.participants]
        claims = {order[i - 1]: params for i, params in viewer.claims}
        finals = {n: reports[n].final_claim for n in remaining if n in reports}
        parts = repaired_parts(remaining, claims, finals)
        consistent = all(
            (r.outcome, r.steps, r.participants, r.claims) ==
            (viewer.outcome, viewer.steps, viewer.participants, viewer.claims)
            for n, r in reports.items() if n in remaining)
        named = [n for n in remaining if n in parts]
        to_check = [named[i] for i in parts_to_check(
            np.vstack([parts[n] for n in named]), [finals.get(n) for n in named])] \
            if len(named) >= 2 else []
        verdicts = self._check_parts(session, {n: parts[n] for n in to_check}, timeout_s)
        refused = [n for n, ok in verdicts.items() if not ok]
        if refused:
            raise PartitionError(
                f"the repaired part of {refused[0]!r} crosses one of its private no-fly zones "
                "after a neighbour's zone moved their shared cut: nobody may survey what lies "
                "between them; split the area or lift a zone")
        unverified = tuple(n for n in to_check if n not in verdicts)
        return Settled(viewer.outcome, viewer.steps, remaining,
                        [order[i - 1] for i in viewer.dropped], claims, parts,
                        tuple(n for n in remaining if n not in reports), unverified, consistent)

    def _check_parts(self, session: int, parts: dict[str, np.ndarray], timeout_s: float
                     ) -> dict[str, bool]:
        """Ask each agent whose part grew whether it is clear of its zones."""
        name: str | None  # also a delivery's sender, None when no vehicle of ours sent it
        for name, (low, high) in parts.items():
            self._send(self._address(name), session, Part(float(low), float(high)))
        verdicts: dict[str, bool] = {}
        deadline = time.monotonic() + timeout_s
        while len(verdicts) < len(parts) and time.monotonic() < deadline:
            delivery = self.tunnel.receive(0.05)
            if delivery is None or not delivery.control or delivery.session_id != session:
                continue
            name = self._vehicle_at(delivery.sender, list(parts))
            message = self._control(delivery)
            if name is not None and isinstance(message, Verdict):
                verdicts[name] = message.ok
        return verdicts

    def _public_specs(self, order: list[str]) -> list[AreaAgentSpec]:
        """Capabilities from the ground's fleet file; discount factors as far as it knows."""
        return [
            dataclasses.replace(
                agent_spec(self.config, self.survey, n, private=False),
                discount_factor=self.config.vehicle(n).discount_factor)
            for n in order
        ]

    def _deltas(self, order: list[str]) -> list[float]:
        specs = self._public_specs(order)
        if len(specs) >= 2:
            return team_discount_factors(specs)
        return [s.discount_factor or 1.0 for s in specs]

    # --- helpers --------------------------------------------------------------------

    def _address(self, name: str) -> Address:
        return Address(self.system_ids[name], ONBOARD_COMPONENT_ID)

    def _vehicle_at(self, address: Address, names: list[str]) -> str | None:
        for name in names:
            if self._address(name) == address:
                return name
        return None

    def _send(self, to: Address, session: int, message: ControlMessage) -> int:
        return self.tunnel.send(to, session, encode_control(message), control=True)

    def _control(self, delivery: Delivery) -> ControlMessage | None:
        try:
            return decode_control(delivery.data)
        except TunnelFormatError as exc:
            _log.warning("bad session message from %s: %s", delivery.sender, exc)
            return None


def _viewer(order: list[str], reports: dict[str, Report]) -> Report | None:
    """The report to go by: the most advanced one of an agent still in its own view."""
    candidates = [r for n, r in reports.items()
                  if order.index(n) + 1 in r.participants] or list(reports.values())
    if not candidates:
        return None
    return max(candidates, key=lambda r: (r.steps, -r.agent_id))


def negotiate_onboard(
    config: FleetConfig,
    links: GroundStation | Link | Sequence[Link],
    participants: Sequence[str] | None = None,
    *,
    observer: Observer | None = None,
    observer_for: ObserverFactory | None = None,
    session_id: int | None = None,
    join_timeout_s: float | None = None,
    stall_timeout_s: float | None = None,
    route: bool | None = None,
    policy: RetransmitPolicy | None = None,
) -> OnboardResult:
    """Open one on-board session over ``links`` and return its :class:`OnboardResult`.

    ``participants`` are vehicle names in turn order (default: the fleet file's order);
    the first one that joins starts. Events name agents by their place in the vehicles
    that joined (agent ``k`` is ``result.joined[k - 1]``): ``observer_for(joined)`` is
    called with those names once they are known and may return the observer to use
    (e.g. ``RunRecorder.negotiation_observer``). See :class:`OnboardCoordinator`.
    """
    with OnboardCoordinator(config, links, route=route, observer=observer,
                            observer_for=observer_for, policy=policy) as coordinator:
        return coordinator.negotiate(participants, session_id=session_id,
                                     join_timeout_s=join_timeout_s,
                                     stall_timeout_s=stall_timeout_s)
