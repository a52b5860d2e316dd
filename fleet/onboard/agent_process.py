"""One vehicle's side of an on-board negotiation, run on its companion computer.

:func:`run_agent` connects to the vehicle (or straight to the ground station), waits
for the ground station to open a session, builds this vehicle's
:class:`negotiation.agent.NegotiationAgent` from the fleet file and *only its own*
private constraints (its no-fly zones, its own discount factor), negotiates with the
other vehicles' agents over TUNNEL (:mod:`mavlink_io.tunnel.endpoint`), reports the end to the
ground station and returns an :class:`AgentOutcome` whose ``exit_code`` a process can
exit with. The session protocol is in :mod:`fleet.onboard.control`.

Identity: the agent speaks as the vehicle's system id (``system_id``, else its place in
the fleet file) with component 191 (MAV_COMP_ID_ONBOARD_COMPUTER), sends a 1 Hz
heartbeat (MAV_TYPE_ONBOARD_CONTROLLER) so routers learn where it is, and signs every
frame when the fleet file names a signing key (unsigned frames are then refused).

Its agent id in the negotiation is its 1-based place in the ground station's ``Go``
list, as :func:`negotiation.area_negotiation.negotiate_area` numbers agents, and its discount
factor (unless the fleet file gives one) derives from the capabilities of exactly the
vehicles in that list: so the same seed gives the same agreement as the ground mode
among the same vehicles.

From a shell (exit status: :data:`EXIT_CODES`)::

    python -m fleet.onboard fleet.toml --vehicle quad --connect udpout:127.0.0.1:14592
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from enum import StrEnum

from fleet.config import FleetConfig, load_fleet
from fleet.exit_codes import ExitCode
from fleet.negotiation_inputs import load_survey
from fleet.onboard.agent_session import AgentSession, SessionEnd
from fleet.onboard.system_ids import vehicle_system_ids
from mavlink_io.links import Link, Message, open_link
from mavlink_io.signing import signing_for_link
from mavlink_io.tunnel import ONBOARD_COMPONENT_ID, RetransmitPolicy, TunnelEndpoint, TunnelStats
from negotiation.events import Observer

MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4


class AgentStatus(StrEnum):
    """How an agent's run ended."""

    #: The negotiation closed with an agreement this vehicle is part of.
    AGREED = "agreed"
    #: ``max_steps`` moves without agreement (the claims so far are reported).
    STEP_LIMIT = "step_limit"
    #: The negotiation failed for this vehicle: it was dropped, or too few were left.
    FAILED = "failed"
    #: It joined, but the ground station went on without it (it answered too late).
    LEFT_OUT = "left_out"
    #: It declined: its fleet file describes another survey area.
    REFUSED = "refused"
    #: No ground station opened a session within the timeout.
    NO_SESSION = "no_session"
    #: The ground station closed the session early, or the caller asked it to stop.
    ABORTED = "aborted"


#: Process exit status per outcome, from the one table of :class:`fleet.exit_codes.ExitCode`
#: (as ``fleet agent``): no ground station ever opened a session is a link failure; any
#: other ending without an agreement is a negotiation failure. A fleet-file error is
#: ExitCode.CONFIG, a link that cannot open ExitCode.LINK.
EXIT_CODES = {
    AgentStatus.AGREED: ExitCode.OK, AgentStatus.STEP_LIMIT: ExitCode.NEGOTIATION,
    AgentStatus.FAILED: ExitCode.NEGOTIATION, AgentStatus.LEFT_OUT: ExitCode.NEGOTIATION,
    AgentStatus.REFUSED: ExitCode.NEGOTIATION, AgentStatus.NO_SESSION: ExitCode.LINK,
    AgentStatus.ABORTED: ExitCode.NEGOTIATION,
}


@dataclass(frozen=True)
class AgentOutcome:
    """What one agent saw: its status, the session, the claims, its own final part.

    ``claims`` are every remaining participant's agreed claim by vehicle name (float32
    values, as they crossed the wire); ``final_part`` is this vehicle's part after the
    exact repair checked against its own zones (``None`` if it has none).
    """

    status: AgentStatus
    vehicle_name: str
    system_id: int
    detail: str
    session_id: int | None = None
    steps: int = 0
    participants: tuple[str, ...] = ()
    dropped: tuple[str, ...] = ()
    claims: dict[str, tuple[float, ...]] = field(default_factory=dict)
    final_part: tuple[float, ...] | None = None
    wall_time_s: float = 0.0
    tunnel: TunnelStats = field(default_factory=TunnelStats)

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.status]

    def summary(self) -> str:
        """One line for a terminal."""
        share = ""
        if self.final_part is not None and len(self.final_part) == 2:
            share = f", part {self.final_part[0]:.4f}..{self.final_part[1]:.4f} of the area"
        return (f"{self.vehicle_name}: {self.status.value} after {self.steps} steps{share}"
                f" ({self.detail})")

    def to_dict(self) -> dict[str, object]:
        """Plain values (for JSON): the status as its string, the tunnel counts as a dict."""
        data = asdict(self)
        data["status"] = self.status.value
        return data


class _Heartbeat:
    """A companion computer's 1 Hz heartbeat: routers and udpin links learn its address."""

    def __init__(self, link: Link, period_s: float = 1.0) -> None:
        self._link = link
        self._period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="agent heartbeat")

    def _run(self) -> None:
        while not self._stop.is_set() and not self._link.closed:
            self._link.send(self._link.codec.build(
                "HEARTBEAT", type=MAV_TYPE_ONBOARD_CONTROLLER, autopilot=MAV_AUTOPILOT_INVALID,
                base_mode=0, custom_mode=0, system_status=MAV_STATE_ACTIVE, mavlink_version=3))
            self._stop.wait(self._period_s)

    def __enter__(self) -> _Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


class _PositionWatch:
    """The vehicle's latest GLOBAL_POSITION_INT (degrees), heard on the agent's link."""

    def __init__(self, link: Link, system_id: int) -> None:
        self.latest_deg: tuple[float, float] | None = None
        self._system_id = system_id
        self._heard = threading.Event()
        self._remove = link.add_listener(self._on_message)

    def _on_message(self, msg: Message, link: Link) -> None:
        if msg.get_type() == "GLOBAL_POSITION_INT" and msg.get_srcSystem() == self._system_id \
                and msg.get_srcComponent() != ONBOARD_COMPONENT_ID and (msg.lat or msg.lon):
            self.latest_deg = (msg.lat * 1e-7, msg.lon * 1e-7)
            self._heard.set()

    def wait(self, timeout_s: float) -> tuple[float, float] | None:
        self._heard.wait(timeout_s)
        return self.latest_deg

    def close(self) -> None:
        self._remove()


def run_agent(
    config: FleetConfig,
    vehicle_name: str,
    connection: str,
    *,
    timeout_s: float | None = None,
    observer: Observer | None = None,
    observer_for: Callable[[Sequence[str]], Observer | None] | None = None,
    position_deg: tuple[float, float] | None = None,
    policy: RetransmitPolicy | None = None,
    stop: threading.Event | None = None,
) -> AgentOutcome:
    """Run ``vehicle_name``'s agent over ``connection`` until its negotiation ends.

    ``timeout_s`` bounds the wait for the ground station to open a session (``None``:
    wait until ``stop`` is set). The vehicle's position is ``position_deg``, else the
    fleet file's ``start``, else the vehicle's own GLOBAL_POSITION_INT on the link,
    else :func:`fleet.negotiation_inputs.default_start` (as the ground's plan would place it).
    ``observer`` receives the negotiation's events as this agent sees them (its own
    decisions, the steps, drops), for an on-board recording; agent ``k`` in them is the
    ``k``-th vehicle of the ground's ``Go`` list, which ``observer_for(names)`` receives
    (once known) to return the observer to use instead.

    Raises :class:`fleet.config.ConfigError` / :class:`OnboardSetupError` for an
    unusable fleet file and :class:`mavlink_io.links.LinkError` for a link that cannot
    be opened; every other ending is an :class:`AgentOutcome`.
    """
    vehicle = config.vehicle(vehicle_name)
    system_id = vehicle_system_ids(config)[vehicle.name]
    survey = load_survey(config, zones_of=())  # its own zones: read by the session, once
    task = survey.task()
    key = config.signing_key()
    signing = signing_for_link(key) if key is not None else None
    link = open_link(connection, system_id=system_id, component_id=ONBOARD_COMPONENT_ID,
                     signing=signing)
    watch = _PositionWatch(link, system_id)
    try:
        with _Heartbeat(link), TunnelEndpoint([link], policy=policy,
                                              require_signed=key is not None) as tunnel:

            def position_m() -> tuple[float, float] | None:
                if position_deg is not None:
                    return survey.to_local(*position_deg)
                if vehicle.start_deg is not None:
                    return None  # the spec reads the fleet file's start itself
                # No start in the file: the vehicle's own position, if it reports one
                # soon; else where the ground's plan would put it (default_start).
                live = watch.wait(min(3.0, config.negotiation.agent_timeout_s))
                return None if live is None else survey.to_local(*live)

            session = AgentSession(config, vehicle.name, system_id, survey, task, tunnel,
                                   observer=observer, observer_for=observer_for,
                                   position_m=position_m,
                                   stop=stop or threading.Event())
            end = session.run(timeout_s)
            return _outcome(end, vehicle.name, system_id, tunnel.stats)
    finally:
        watch.close()
        link.close()


def _outcome(end: SessionEnd, name: str, system_id: int, stats: TunnelStats) -> AgentOutcome:
    return AgentOutcome(
        status=AgentStatus(end.status), vehicle_name=name, system_id=system_id,
        detail=end.detail, session_id=end.session_id, steps=end.steps,
        participants=end.participants, dropped=end.dropped, claims=end.claims,
        final_part=end.final_part, wall_time_s=end.wall_time_s, tunnel=stats)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m fleet.onboard",
        description="Run one vehicle's side of an on-board negotiation (on its companion "
        "computer) and exit with its outcome.",
        epilog="example: python -m fleet.onboard fleet.toml --vehicle quad "
        "--connect udpout:127.0.0.1:14592",
    )
    parser.add_argument("fleet", help="the fleet file (TOML)")
    parser.add_argument("--vehicle", required=True, help="this vehicle's name in the fleet file")
    parser.add_argument("--connect", required=True,
                        help="connection string to the vehicle or ground station")
    parser.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="give up if no session opens within S seconds (default: wait)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    return parser


def main(argv: Sequence[str] | None = None,
         print_line: Callable[[str], None] = print) -> int:
    args = build_parser().parse_args(argv)
    began = time.monotonic()
    # Errors propagate: ``python -m fleet.onboard`` maps them through the one table
    # (fleet.error_codes), as ``fleet agent`` does.
    config = load_fleet(args.fleet)
    outcome = run_agent(config, args.vehicle, args.connect, timeout_s=args.timeout)
    if args.json:
        print_line(json.dumps(outcome.to_dict() | {"run_s": time.monotonic() - began}))
    else:
        print_line(outcome.summary())
    return outcome.exit_code
