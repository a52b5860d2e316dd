"""The agent's session, step by step: Open -> Join -> Go -> negotiate -> Report -> Close.

:class:`AgentSession` is the protocol logic behind :func:`fleet.onboard.agent_process.run_agent`
(which owns the link, the heartbeat and the tunnel). It never prints; it reports the
negotiation's events to the observer and returns a :class:`SessionEnd`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fleet.config import FleetConfig
from fleet.negotiation_inputs import Survey, SurveyInputError, agent_spec
from fleet.onboard.control import (
    Close,
    ControlMessage,
    Go,
    Join,
    Open,
    Part,
    Refuse,
    RefuseReason,
    Report,
    Verdict,
    decode_control,
    encode_control,
)
from fleet.onboard.errors import OnboardSetupError
from fleet.onboard.ordering import CausalFeed
from fleet.onboard.system_ids import vehicle_system_ids
from fleet.onboard.views import step_summary
from mavlink_io.tunnel import (
    ONBOARD_COMPONENT_ID,
    Address,
    Delivery,
    TunnelEndpoint,
    TunnelFormatError,
)
from missions.errors import MissionsError
from negotiation.agent import AgentState, NegotiationAgent
from negotiation.area_negotiation import build_area_agent, team_discount_factors
from negotiation.errors import MessageDecodeError, NegotiationInputError, PartitionError
from negotiation.events import (
    NegotiationEnded,
    NegotiationEvent,
    NegotiationStarted,
    Observer,
    Outcome,
)
from negotiation.messages import Accept, Message, Offer, Withdraw, decode, encode
from negotiation.partition import repair_intervals
from negotiation.settings import NegotiationSettings
from negotiation.tasks.area import AreaSurveyTask
from negotiation.tasks.area_constraints import ForbiddenZone

_log = logging.getLogger(__name__)
_TICK_S = 0.02  # how often the agent's timeouts are polled while nothing arrives


@dataclass
class SessionEnd:
    """How the session ended (``status`` is an :class:`AgentStatus` value)."""

    status: str
    detail: str
    session_id: int | None = None
    steps: int = 0
    participants: tuple[str, ...] = ()
    dropped: tuple[str, ...] = ()
    claims: dict[str, tuple[float, ...]] = field(default_factory=dict)
    final_part: tuple[float, ...] | None = None
    wall_time_s: float = 0.0


class AgentSession:
    """One vehicle's agent through one session (see the module docstring)."""

    def __init__(
        self,
        config: FleetConfig,
        vehicle_name: str,
        system_id: int,
        survey: Survey,
        task: AreaSurveyTask,
        tunnel: TunnelEndpoint,
        *,
        observer: Observer | None,
        observer_for: Callable[[Sequence[str]], Observer | None] | None = None,
        position_m: Callable[[], tuple[float, float] | None],
        stop: threading.Event,
    ) -> None:
        self.config = config
        self.name = vehicle_name
        self.system_id = system_id
        self.survey = survey  # public; its own zones are added once, before joining
        self.task = task
        self.tunnel = tunnel
        self.observer = observer
        self._observer_for = observer_for
        self._position_m = position_m
        self._position_asked = False
        self._position: tuple[float, float] | None = None
        self._stop = stop
        self._names = {sysid: name for name, sysid in vehicle_system_ids(config).items()}
        self._began = time.monotonic()
        self._session_id = 0
        self._ground: Address | None = None
        self._order: tuple[int, ...] = ()  # system ids in Go order; agent id = index + 1
        self._agent: NegotiationAgent | None = None
        self._claims_seen: dict[int, np.ndarray] = {}

    # --- the phases -----------------------------------------------------------------

    def run(self, timeout_s: float | None) -> SessionEnd:
        opened = self._wait_open(timeout_s)
        if isinstance(opened, SessionEnd):
            return opened
        timeout = opened.agent_timeout_s
        early: list[Delivery] = []
        go = self._wait_go(4.0 * timeout + 2.0, early)
        if isinstance(go, SessionEnd):
            return self._close(go, timeout)
        try:
            agent = self._build_agent(opened, go)
        except (OnboardSetupError, SurveyInputError, NegotiationInputError) as exc:
            # Joined, then could not build: the others drop it after their timeout.
            return self._close(self._end("failed", f"cannot build the agent: {exc}"), timeout)
        aborted = self._negotiate(agent, early)
        if aborted is not None:
            return self._close(aborted, timeout)
        return self._report_and_close(agent, timeout)

    def _wait_open(self, timeout_s: float | None) -> Open | SessionEnd:
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not self._stop.is_set():
            if deadline is not None and time.monotonic() >= deadline:
                return self._end("no_session", f"no ground station opened a session within "
                                               f"{timeout_s:g} s")
            delivery = self.tunnel.receive(0.1)
            message = self._control(delivery)
            if not isinstance(message, Open) or delivery is None:
                continue
            if self.system_id not in message.participants:
                self._send_control(delivery.sender, delivery.session_id,
                                   Refuse(self.system_id, RefuseReason.NOT_INVITED))
                continue
            self._session_id, self._ground = delivery.session_id, delivery.sender
            if message.task_digest != self.task.digest():
                self._send_control(self._ground, self._session_id,
                                   Refuse(self.system_id, RefuseReason.TASK_MISMATCH))
                self.tunnel.flush(2.0)
                return self._end("refused", "the ground station's survey area differs from "
                                            f"{self.config.survey.area}; use the same area file")
            self.tunnel.accept_sessions({self._session_id})
            problem = self._check_own_constraints()
            if problem:
                self._send_control(self._ground, self._session_id,
                                   Refuse(self.system_id, RefuseReason.SETUP_FAILED))
                self.tunnel.flush(2.0)
                return self._end("refused", f"cannot take part: {problem}")
            self._send_control(self._ground, self._session_id,
                               Join(self.system_id, self.task.digest()))
            return message
        return self._end("aborted", "stopped before a session opened")

    def _wait_go(self, timeout_s: float, early: list[Delivery]) -> Go | SessionEnd:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self._stop.is_set():
            delivery = self.tunnel.receive(0.05)
            if delivery is None:
                continue
            if not delivery.control:
                early.append(delivery)  # the starter's Start may overtake our Go
                continue
            control = self._control(delivery)
            if isinstance(control, Close):
                return self._end("aborted", "the ground station closed the session")
            if isinstance(control, Go):
                if self.system_id not in control.participants:
                    return self._end("left_out", "the ground station went on without this "
                                                 "vehicle (it joined too late)")
                self._order = control.participants
                return control
        if self._stop.is_set():
            return self._end("aborted", "stopped before the negotiation began")
        return self._end("failed", f"the ground station never said go within {timeout_s:g} s")

    def _own_position_m(self) -> tuple[float, float] | None:
        """The position (asked once: a live one may take a moment to arrive)."""
        if not self._position_asked:
            self._position_asked, self._position = True, self._position_m()
        return self._position

    def _check_own_constraints(self) -> str:
        """Build this vehicle's private valuation once before joining: a zone covering the
        whole area, say, is a refusal now rather than a silent agent later."""
        try:
            if self.name not in self.survey.no_fly_m:
                self.survey = self.survey.with_zones_of(self.config, [self.name])
            spec = agent_spec(self.config, self.survey, self.name,
                              position_m=self._own_position_m())
            build_area_agent(self.task, spec, 1, spec.discount_factor or 1.0)
        except (SurveyInputError, MissionsError, NegotiationInputError) as exc:
            return str(exc)
        return ""

    def _build_agent(self, opened: Open, go: Go) -> NegotiationAgent:
        names = [self._names[s] for s in go.participants if s in self._names]
        if len(names) != len(go.participants):
            unknown = [s for s in go.participants if s not in self._names]
            raise OnboardSetupError(f"systems {unknown} are not vehicles of {self.config.path}")
        specs = [
            agent_spec(self.config, self.survey, name, private=name == self.name,
                       position_m=self._own_position_m() if name == self.name else None)
            for name in names
        ]
        if self._observer_for is not None:
            bound = self._observer_for(tuple(names))  # agent k is names[k - 1]
            self.observer = bound if bound is not None else self.observer
        index = names.index(self.name)
        delta = team_discount_factors(specs)[index]
        settings = NegotiationSettings(
            max_steps=opened.max_steps, timeout_s=opened.agent_timeout_s, seed=opened.seed,
            negotiation_id=self._session_id)
        agent = build_area_agent(self.task, specs[index], index + 1, delta, settings,
                                 self._emit)
        self._agent = agent
        self._emit(NegotiationStarted(self._session_id, tuple(range(1, len(names) + 1)),
                                      self.task.kind, self.task.dim_total))
        return agent

    def _negotiate(self, agent: NegotiationAgent, early: list[Delivery]) -> SessionEnd | None:
        feed = CausalFeed(self._handler(agent), lambda: agent.last_step)
        now = self._now()
        out: list[Message] = []
        if agent.agent_id == 1:
            out += self._record_own(agent.start(list(range(1, len(self._order) + 1)), now))
        delivery: Delivery | None  # None below when nothing arrived within a tick
        for delivery in early:
            message = self._negotiation_message(delivery)
            if message is not None:
                out += feed.push(message, now)
        self._broadcast(agent, out)
        # The agent's own timeouts only run once the negotiation has opened: without a
        # Start (the starter failed or was cut off) give up here, and report it.
        start_deadline = now + 3.0 * agent.settings.timeout_s
        while agent.state is not AgentState.DONE:
            if agent.state is AgentState.IDLE and self._now() > start_deadline:
                return None
            if self._stop.is_set():
                self._broadcast(agent, agent.withdraw())
                return self._end("aborted", "stopped during the negotiation")
            delivery = self.tunnel.receive(_TICK_S)
            now = self._now()
            out = []
            if delivery is not None:
                if delivery.control:
                    if isinstance(self._control(delivery), Close):
                        return self._end("aborted", "the ground station closed the session "
                                                    "during the negotiation")
                else:
                    message = self._negotiation_message(delivery)
                    if message is not None:
                        out += feed.push(message, now)
            polled = self._record_own(agent.poll(now))
            if polled:
                out += polled + feed.drain(now)
            self._broadcast(agent, out)
        return None

    def _report_and_close(self, agent: NegotiationAgent, timeout_s: float) -> SessionEnd:
        claims = agent.agreed_claims()
        final = self._final_part(agent, claims)
        outcome = agent.outcome or Outcome.FAILED
        self._emit(NegotiationEnded(self._session_id, outcome, agent.last_step,
                                    self._shares(claims), self._coverage(claims),
                                    self._now()))
        assert self._ground is not None
        report = Report(self.system_id, outcome, agent.last_step, agent.participants,
                        tuple(agent.dropped),
                        tuple((i, tuple(float(v) for v in c)) for i, c in claims.items()),
                        final if final is not None else ())
        self._send_control(self._ground, self._session_id, report)
        if agent.state is AgentState.IDLE:
            end = self._end("failed", "the starting vehicle never opened the negotiation")
        elif agent.agent_id not in agent.participants:
            end = self._end("failed", "dropped from the negotiation by the others")
        elif outcome is Outcome.AGREED:
            end = self._end("agreed", "agreement reached")
        elif outcome is Outcome.STEP_LIMIT:
            end = self._end("step_limit", "step limit reached without agreement")
        else:
            end = self._end("failed", "too few participants left to negotiate")
        end.steps = agent.last_step
        end.participants = tuple(self._name_of(i) for i in agent.participants)
        end.dropped = tuple(self._name_of(i) for i in agent.dropped)
        end.claims = {self._name_of(i): tuple(float(v) for v in c) for i, c in claims.items()}
        end.final_part = final if final else None
        return self._close(end, timeout_s)

    def _close(self, end: SessionEnd, timeout_s: float) -> SessionEnd:
        """Keep answering (ACKs) until the ground's Close, then flush what we still owe."""
        deadline = time.monotonic() + 2.0 * timeout_s
        while self._ground is not None and time.monotonic() < deadline and \
                not self._stop.is_set():
            message = self._control(self.tunnel.receive(0.05))
            if isinstance(message, Close):
                break
            if isinstance(message, Part):
                ok = self._part_is_clear(message)
                if end.final_part is not None and ok:
                    end.final_part = (message.low, message.high)
                self._send_control(self._ground, self._session_id, Verdict(ok))
        agent = self._agent
        if agent is not None:  # nobody waits for what we still owe the participants dropped
            for agent_id in agent.dropped:
                self.tunnel.cancel(Address(self._order[agent_id - 1], ONBOARD_COMPONENT_ID))
        self.tunnel.flush(min(2.0, timeout_s))
        end.wall_time_s = self._now()
        return end

    # --- helpers --------------------------------------------------------------------

    def _handler(self, agent: NegotiationAgent) -> Callable[[Message, float], list[Message]]:
        def handle(message: Message, now_s: float) -> list[Message]:
            before = agent.last_step
            answers = agent.handle(message, now_s)
            if isinstance(message, Offer | Accept) and agent.last_step > before:
                self._summarise(agent, message)
            return self._record_own(answers)

        return handle

    def _record_own(self, messages: list[Message]) -> list[Message]:
        agent = self._agent
        if agent is not None:
            for message in messages:
                if isinstance(message, Offer | Accept):
                    self._summarise(agent, message)
        return messages

    def _summarise(self, agent: NegotiationAgent, message: Offer | Accept) -> None:
        self._claims_seen[message.sender] = np.asarray(message.params, dtype=float)
        for gone in agent.dropped:
            self._claims_seen.pop(gone, None)
        if self.observer is not None:
            self._emit(step_summary(self.task, self._claims_seen, message))

    def _final_part(self, agent: NegotiationAgent, claims: dict[int, np.ndarray]
                    ) -> tuple[float, ...] | None:
        """Own part of the exact repair, checked against own zones only (() if infeasible)."""
        remaining = [p for p in agent.participants if p in claims]
        if agent.agent_id not in remaining:
            return None
        if len(remaining) == 1:
            return (0.0, 1.0)
        spans = [c.spans for c in agent.valuation.constraints if isinstance(c, ForbiddenZone)]
        own = np.vstack(spans) if spans else None
        matrix = np.vstack([claims[p] for p in remaining])
        index = remaining.index(agent.agent_id)
        forbidden = [own if k == index else None for k in range(len(remaining))]
        try:
            fixed = repair_intervals(matrix, forbidden)
        except PartitionError as exc:
            _log.warning("%s: the agreement is infeasible for this vehicle: %s", self.name, exc)
            return ()
        return (float(fixed[index, 0]), float(fixed[index, 1]))

    def _part_is_clear(self, part: Part) -> bool:
        """Whether a grown part stays clear of every own forbidden span."""
        agent = self._agent
        if agent is None:
            return False
        for zone in agent.valuation.constraints:
            if isinstance(zone, ForbiddenZone):
                for low, high in zone.spans:
                    if min(part.high, high) - max(part.low, low) > 1e-12:
                        return False
        return True

    def _broadcast(self, agent: NegotiationAgent, messages: list[Message]) -> None:
        """Every move to every other participant still in, and a copy to the ground."""
        for message in messages:
            data = encode(message)
            targets = set(agent.participants)
            if isinstance(message, Withdraw):
                targets.add(message.subject)  # it must learn that it is out
            for agent_id in sorted(targets - {agent.agent_id}):
                system_id = self._order[agent_id - 1]
                self.tunnel.send(Address(system_id, ONBOARD_COMPONENT_ID), self._session_id, data)
            if self._ground is not None:
                self.tunnel.send(self._ground, self._session_id, data)

    def _negotiation_message(self, delivery: Delivery) -> Message | None:
        try:
            message = decode(delivery.data)
        except MessageDecodeError as exc:
            _log.warning("%s: undecodable negotiation message from %s: %s", self.name,
                         delivery.sender, exc)
            return None
        if not 1 <= message.sender <= len(self._order):
            return None
        if Address(self._order[message.sender - 1], ONBOARD_COMPONENT_ID) != \
                delivery.sender:
            _log.warning("%s: %s sent a message in the name of agent %d; ignored", self.name,
                         delivery.sender, message.sender)
            return None
        return message

    def _control(self, delivery: Delivery | None) -> ControlMessage | None:
        if delivery is None or not delivery.control:
            return None
        if self._ground is not None and delivery.sender != self._ground:
            return None  # only the ground station that opened our session directs it
        try:
            return decode_control(delivery.data)
        except TunnelFormatError as exc:
            _log.warning("%s: bad session message from %s: %s", self.name, delivery.sender, exc)
            return None

    def _send_control(self, to: Address, session_id: int, message: ControlMessage) -> None:
        self.tunnel.send(to, session_id, encode_control(message), control=True)

    def _emit(self, event: NegotiationEvent) -> None:
        if self.observer is not None:
            self.observer(event)

    def _name_of(self, agent_id: int) -> str:
        return self._names.get(self._order[agent_id - 1], str(agent_id))

    def _shares(self, claims: dict[int, np.ndarray]) -> tuple[tuple[int, float], ...]:
        return tuple((i, float(self.task.dims(c[None, :])[0] / self.task.dim_total))
                     for i, c in claims.items())

    def _coverage(self, claims: dict[int, np.ndarray]) -> float:
        return self.task.global_coverage(np.vstack(list(claims.values()))) if claims else 0.0

    def _now(self) -> float:
        return time.monotonic() - self._began

    def _end(self, status: str, detail: str) -> SessionEnd:
        return SessionEnd(status, detail, session_id=self._session_id or None,
                          wall_time_s=self._now())
