"""The values a run works with: options, per-vehicle state, the result, the console."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from fleet.config import VehicleConfig
from fleet.planning import FleetPlan
from fleet.progress_watch import StallRule
from fleet.vehicle_calls import OnExit
from fleet.vehicle_state import (
    ACTIVE_STATES,
    AIRBORNE_STATES,
    Assignment,
    StateMachine,
    VehicleState,
)
from mavlink_io.vehicle import Vehicle
from missions.geodesy import GeoPoint
from negotiation.area_negotiation import AreaAgreement

Negotiate = Callable[..., AreaAgreement]

__all__ = ["Console", "Negotiate", "RunOptions", "RunResult", "VehicleRun"]


@dataclass(frozen=True)
class RunOptions:
    start: bool = False
    connect_timeout_s: float = 15.0
    lost_after_s: float = 3.0
    upload_attempts: int = 3
    survey_timeout_s: float = 3600.0
    poll_period_s: float = 0.1
    kind: str = "run"  # what the recording calls this run: run, demo
    on_exit: OnExit = OnExit.RTL  # what a run that gives up does with airborne vehicles
    stall: StallRule = StallRule()
    stall_hold_s: float = 2.0  # a stalled vehicle holds this long before its RTL
    start_deadline_s: float = 30.0  # how long a start may retry temporary refusals
    out_folder: Path | None = None  # where mission files are written as soon as planned
    #: GLOBAL_POSITION_INT rate asked of every vehicle (None: the autopilot module's,
    #: 5 Hz); a simulation faster than real time wants more for a smooth track.
    position_rate_hz: float | None = None
    #: Negotiate and plan in a process of their own (None: for more than 16 vehicles
    #: negotiating at the ground station; :mod:`fleet.planning_worker`).
    planning_process: bool | None = None


class Console:
    """Where a run reports to a person (the CLI prints; tests collect)."""

    def line(self, text: str) -> None:  # noqa: D102
        pass

    def progress(self, vehicle: str, sent: int, total: int) -> None:  # noqa: D102
        pass


@dataclass
class VehicleRun:
    """One vehicle in a run: its state machine, its assignment (piece + mission), what
    the upload reported, and its flown track."""

    config: VehicleConfig
    vehicle: Vehicle | None = None
    start: GeoPoint | None = None
    assignment: Assignment | None = None
    verified: bool = False  # its current mission read back intact
    attempts: int = 0
    upload_s: float = 0.0
    upload_error: str | None = None
    fence_items: int = 0  # its geofence's items, uploaded and read back intact (0: none)
    track_m: list[tuple[float, float]] = field(default_factory=list)
    flown_m: float = 0.0
    ever_airborne: bool = False  # seen armed since its start
    sm: StateMachine = field(init=False)

    def __post_init__(self) -> None:
        self.sm = StateMachine(self.config.name)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def state(self) -> VehicleState:
        return self.sm.state

    def advance(self, new: VehicleState, reason: str = "") -> None:
        self.sm.advance(new, reason)

    @property
    def started(self) -> bool:
        return any(s is VehicleState.STARTING for s, _ in self.sm.history)

    @property
    def active(self) -> bool:
        return self.state in ACTIVE_STATES

    @property
    def airborne(self) -> bool:
        return self.state in AIRBORNE_STATES

    @property
    def error(self) -> str | None:
        """What went wrong with this vehicle, in one line (None: nothing)."""
        s = self.state
        if s is VehicleState.NOT_VERIFIED:
            return f"mission not verified: {self.upload_error or 'no upload report'}"
        if s in (VehicleState.LEFT_OUT, VehicleState.LOST, VehicleState.FAILED,
                 VehicleState.STALLED, VehicleState.RECALLED):
            return f"{s.value}: {self.sm.reason}" if self.sm.reason else s.value
        if any(st is VehicleState.STALLED for st, _ in self.sm.history):
            stalled = next(r for st, r in self.sm.history if st is VehicleState.STALLED)
            return f"stalled: {stalled}"
        return None

    def summary(self) -> dict[str, object]:
        a = self.assignment
        return {
            "name": self.name, "system_id": self.vehicle.system_id if self.vehicle else None,
            "state": self.state.value,
            "done": self.sm.reason if self.state is VehicleState.DONE else None,
            "error": self.error,
            "left_out": self.sm.reason if self.state is VehicleState.LEFT_OUT else None,
            "verified": self.verified, "attempts": self.attempts,
            "upload_s": round(self.upload_s, 3), "upload_error": self.upload_error,
            "items": len(a.items) if a else 0, "revision": a.revision if a else None,
            "fence_items": self.fence_items,
            "started": self.started, "finished": self.state is VehicleState.DONE,
            "lost": self.state is VehicleState.LOST, "flown_m": round(self.flown_m, 1),
        }


@dataclass
class RunResult:
    plan: FleetPlan | None
    vehicles: dict[str, VehicleRun]
    covered_fraction: float | None
    events: list[str]
    renegotiations: int
    wall_time_s: float
    all_verified: bool
    started: bool = False
    timed_out: bool = False
    files: list[Path] = field(default_factory=list)
    coverage_floor: float = 0.995

    @property
    def outcome(self) -> str:
        """``ok`` when every mission was verified and (with a start) the survey was flown
        and covered; else what stopped it: ``not_verified``, ``timeout``, ``incomplete``."""
        if not self.all_verified:
            return "not_verified"
        if not self.started:
            return "ok"
        if self.timed_out:
            return "timeout"
        covered = self.covered_fraction
        flown = [r for r in self.vehicles.values() if r.started]
        if covered is None or covered < self.coverage_floor or not flown:
            return "incomplete"
        return "ok"

    def summary(self) -> dict[str, object]:
        return {
            "outcome": self.outcome,
            "vehicles": [r.summary() for r in self.vehicles.values()],
            "all_verified": self.all_verified,
            "covered_fraction": None if self.covered_fraction is None
            else round(self.covered_fraction, 6),
            "renegotiations": self.renegotiations,
            "timed_out": self.timed_out,
            "events": self.events,
            "files": [str(f) for f in self.files],
            "wall_time_s": round(self.wall_time_s, 3),
        }
