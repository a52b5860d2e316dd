"""A vehicle's place in a run: one state, the transitions allowed between states (one
table), and the one object that holds its piece of the area and its mission together.

States move only along :data:`TRANSITIONS`; anything else raises
:class:`IllegalTransition` (a bug in the run, never a vehicle's fault). A takeover
replaces a vehicle's :class:`Assignment` whole, so the written files, the recording and
the next takeover all see the same, current piece and mission.

Example:
    >>> s = StateMachine("quad")
    >>> s.advance(VehicleState.READY); s.advance(VehicleState.PLANNED)
    >>> s.state
    <VehicleState.PLANNED: 'planned'>
    >>> s.advance(VehicleState.FLYING)
    Traceback (most recent call last):
    ...
    fleet.vehicle_state.IllegalTransition: quad: planned -> flying is not allowed (from planned: uploading)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property

from shapely.geometry import MultiPolygon, Polygon

from missions.items import MavCmd
from missions.items import MissionItem as PlanItem


class VehicleState(StrEnum):
    """Where one vehicle is in the run."""

    CONNECTING = "connecting"  #: waiting for its heartbeat and a position
    READY = "ready"  #: answered, with a position: takes part in the negotiation
    LEFT_OUT = "left_out"  #: never answered, no position, or its agent did not join
    IDLE = "idle"  #: ready, but the division gave it no piece: the others finish sooner
    PLANNED = "planned"  #: has a piece and a mission
    UPLOADING = "uploading"
    VERIFIED = "verified"  #: the mission read back equal to what was sent
    NOT_VERIFIED = "not_verified"  #: upload failed: never started, its piece handed over
    STARTING = "starting"  #: arm and start sent
    FLYING = "flying"  #: flying its mission
    STALLED = "stalled"  #: progress stopped while it moved away: sent to hold, then RTL
    #: taken off its mission by the run (stall, timeout, interrupt, error): sent to RTL,
    #: hold or land as ``--on-exit`` says
    RECALLED = "recalled"
    DONE = "done"  #: flew its mission: landed and disarmed, or loitering at home (plane)
    LOST = "lost"  #: link silent or a failsafe mode mid-survey: its remainder handed over
    FAILED = "failed"  #: could not be started


S = VehicleState
#: Every allowed move. A takeover before the start re-uploads a VERIFIED vehicle; one
#: that was DONE, or FLYING its final return, is started again on its extended mission.
TRANSITIONS: dict[VehicleState, frozenset[VehicleState]] = {
    S.CONNECTING: frozenset({S.READY, S.LEFT_OUT}),
    S.READY: frozenset({S.PLANNED, S.IDLE, S.LEFT_OUT}),
    S.LEFT_OUT: frozenset(),
    S.IDLE: frozenset(),
    S.PLANNED: frozenset({S.UPLOADING}),
    S.UPLOADING: frozenset({S.VERIFIED, S.NOT_VERIFIED}),
    S.VERIFIED: frozenset({S.UPLOADING, S.STARTING}),
    S.NOT_VERIFIED: frozenset(),
    S.STARTING: frozenset({S.FLYING, S.FAILED, S.RECALLED, S.LOST}),
    S.FLYING: frozenset({S.STALLED, S.RECALLED, S.DONE, S.LOST, S.STARTING}),
    S.STALLED: frozenset({S.RECALLED, S.LOST}),
    S.RECALLED: frozenset({S.DONE, S.LOST}),
    S.DONE: frozenset({S.STARTING}),
    S.LOST: frozenset(),
    S.FAILED: frozenset(),
}
#: Armed and in the air as far as the run knows: what a safe exit must bring home.
AIRBORNE_STATES = frozenset({S.STARTING, S.FLYING, S.STALLED})
#: The run follows these until they end.
ACTIVE_STATES = frozenset({S.STARTING, S.FLYING, S.STALLED, S.RECALLED})


class IllegalTransition(RuntimeError):
    """A state change the table does not allow (a bug in the run)."""


class StateMachine:
    """One vehicle's state, changed only through :meth:`advance`; keeps the history."""

    def __init__(self, name: str, state: VehicleState = VehicleState.CONNECTING) -> None:
        self.name = name
        self.state = state
        self.history: list[tuple[VehicleState, str]] = [(state, "")]
        self.reason = ""  # why it entered its current state (left out, lost, failed...)

    def can(self, new: VehicleState) -> bool:
        return new in TRANSITIONS[self.state]

    def advance(self, new: VehicleState, reason: str = "") -> None:
        if new not in TRANSITIONS[self.state]:
            allowed = ", ".join(sorted(s.value for s in TRANSITIONS[self.state])) or "nothing"
            raise IllegalTransition(f"{self.name}: {self.state.value} -> {new.value} is not "
                                    f"allowed (from {self.state.value}: {allowed})")
        self.state = new
        self.reason = reason
        self.history.append((new, reason))

    def __repr__(self) -> str:
        return f"<StateMachine {self.name} {self.state.value}>"


_END_COMMANDS = frozenset({MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.NAV_LAND,
                           MavCmd.NAV_LOITER_UNLIM})


@dataclass(frozen=True)
class Assignment:
    """A vehicle's piece of the area (local metres) and the mission that flies it.

    ``revision`` is 0 for the negotiated plan and goes up by one with each takeover
    (the written files are ``NAME.rN.plan``).
    """

    piece_m: Polygon | MultiPolygon
    items: tuple[PlanItem, ...]
    revision: int = 0

    @property
    def final_index(self) -> int:
        """The index of the mission's last item."""
        return len(self.items) - 1

    @property
    def ending(self) -> MavCmd | None:
        """How the mission ends: RTL, LAND or LOITER_UNLIM (None: it just stops)."""
        if not self.items:
            return None
        last = self.items[-1].command
        return MavCmd(last) if last in _END_COMMANDS else None

    @property
    def return_index(self) -> int:
        """The first index of the final RTL/land/loiter (the survey ends before it)."""
        return self.final_index if self.ending is not None else len(self.items)

    @cached_property
    def last_waypoint_index(self) -> int | None:
        """The index of the last item before the mission's end that the vehicle flies to
        (None if there is none); derived once, since a run looks at it on every poll."""
        return max((i for i in range(self.return_index) if self.target_of(i) is not None),
                   default=None)

    def target_of(self, index: int) -> tuple[float, float] | None:
        """The (lat, lon) the vehicle flies to for item ``index``, if it has one."""
        if not 0 <= index < len(self.items):
            return None
        item = self.items[index]
        if item.command not in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM):
            return None
        return (item.latitude_deg, item.longitude_deg)
