"""The values a run works with: options, per-vehicle state, the result, the console."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from fleet.config import VehicleConfig
from fleet.planning import FleetPlan, VehiclePlan
from mavlink_io.vehicle import Vehicle
from missions.geodesy import GeoPoint
from missions.items import MissionItem as PlanItem
from negotiation.area_survey import AreaAgreement

Negotiate = Callable[..., AreaAgreement]


class LinkFailure(RuntimeError):
    """No vehicle could be reached (exit code: link failure)."""


class UploadFailure(RuntimeError):
    """A mission could not be uploaded and verified (exit code: upload failure)."""


@dataclass(frozen=True)
class RunOptions:
    start: bool = False
    connect_timeout_s: float = 15.0
    lost_after_s: float = 3.0
    upload_attempts: int = 3
    survey_timeout_s: float = 3600.0
    poll_period_s: float = 0.1
    kind: str = "run"  # what the recording calls this run: run, demo
    time_scale_hint: float = 1.0  # how much faster than real time the vehicles fly (sims)


class Console:
    """Where a run reports to a person (the CLI prints; tests collect)."""

    def line(self, text: str) -> None:  # noqa: D102
        pass

    def progress(self, vehicle: str, sent: int, total: int) -> None:  # noqa: D102
        pass


@dataclass
class VehicleRun:
    config: VehicleConfig
    vehicle: Vehicle | None = None
    start: GeoPoint | None = None
    plan: VehiclePlan | None = None
    items: list[PlanItem] = field(default_factory=list)
    verified: bool = False
    attempts: int = 0
    upload_s: float = 0.0
    upload_error: str | None = None
    started: bool = False
    finished: bool = False
    lost: bool = False
    left_out: str | None = None
    track_m: list[tuple[float, float]] = field(default_factory=list)
    airborne: bool = False
    flown_m: float = 0.0

    @property
    def name(self) -> str:
        return self.config.name


@dataclass
class RunResult:
    plan: FleetPlan | None
    vehicles: dict[str, VehicleRun]
    covered_fraction: float | None
    events: list[str]
    renegotiations: int
    wall_time_s: float
    all_verified: bool

    def summary(self) -> dict[str, object]:
        return {
            "vehicles": [
                {"name": r.name, "system_id": r.vehicle.system_id if r.vehicle else None,
                 "left_out": r.left_out, "verified": r.verified, "attempts": r.attempts,
                 "upload_s": round(r.upload_s, 3), "upload_error": r.upload_error,
                 "items": len(r.items), "started": r.started, "finished": r.finished,
                 "lost": r.lost, "flown_m": round(r.flown_m, 1)}
                for r in self.vehicles.values()
            ],
            "all_verified": self.all_verified,
            "covered_fraction": None if self.covered_fraction is None
            else round(self.covered_fraction, 6),
            "renegotiations": self.renegotiations,
            "events": self.events,
            "wall_time_s": round(self.wall_time_s, 3),
        }
