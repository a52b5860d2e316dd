"""``fleet run``: connect, negotiate, plan, upload, verify, and optionally fly the survey.

The run in stages (each logged to the recording and reported to the console):

1. connect: one ground station over every vehicle's link; wait for each vehicle's
   heartbeat and position; a vehicle that never answers is left out;
2. negotiate with the live positions (ground or on board) and plan the missions;
3. upload every mission at once (one thread per vehicle), verified by read-back,
   retried, then reported; a vehicle whose mission is not verified is never started;
4. with ``start``: arm, start, follow the survey (progress, coverage so far); a vehicle
   lost mid-survey has the unflown part of its sub-area renegotiated among the others,
   whose extended missions are uploaded and resumed; the run ends when every vehicle
   is back on the ground.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig, VehicleConfig
from fleet.convert import to_wire_items
from fleet.coverage import SURVEY_ALTITUDE_FRACTION, covered_fraction, footprint, unflown_part
from fleet.planning import (
    FleetPlan,
    PlanningError,
    Survey,
    VehiclePlan,
    altitude_for,
    load_survey,
    negotiate_ground,
    plan_missions,
    plan_vehicle_mission,
    swath_for,
)
from fleet.recorder_bridge import RunRecorder
from mavlink_io.autopilots import FlightIntent
from mavlink_io.gcs import GroundStation, VehicleEvent
from mavlink_io.transfer_common import TransferProgress
from mavlink_io.types import MavlinkIoError, MissionError
from mavlink_io.vehicle import Vehicle
from mavlink_io.wire import SigningConfig
from missions.geodesy import GeoPoint
from missions.items import MavCmd
from missions.items import MissionItem as PlanItem
from negotiation.area_survey import AreaAgreement
from negotiation.events import Outcome
from negotiation.tasks.area import AreaSurveyTask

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
    missions_flown: int = 0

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


class FleetRun:
    """One run of the fleet file against live (or simulated) vehicles."""

    def __init__(self, config: FleetConfig, recorder: RunRecorder, console: Console | None = None,
                 options: RunOptions | None = None, negotiate: Negotiate | None = None) -> None:
        self.config = config
        self.rec = recorder
        self.console = console or Console()
        self.options = options or RunOptions()
        self.negotiate = negotiate or negotiate_ground
        self.t0 = time.monotonic()
        self.runs = {v.name: VehicleRun(v) for v in config.vehicles}
        self.events: list[str] = []
        self.renegotiations = 0
        self.survey: Survey | None = None
        self.plan: FleetPlan | None = None
        self.gcs: GroundStation | None = None
        self._lost_queue: list[str] = []
        self._lock = threading.Lock()

    # --- helpers ----------------------------------------------------------------------

    def now_s(self) -> float:
        return time.monotonic() - self.t0

    def event(self, level: str, text: str) -> None:
        self.events.append(text)
        self.rec.event(self.now_s(), level, text)
        self.console.line(text)

    # --- stages -----------------------------------------------------------------------

    def run(self) -> RunResult:
        key = self.config.signing_key()
        signing = SigningConfig(key) if key is not None else None
        connections = list(dict.fromkeys(v.connection for v in self.config.vehicles))
        self.survey = load_survey(self.config)
        # On board, the zones are the vehicles' secrets: the station's recording leaves them out.
        onboard = self.config.negotiation.mode == "onboard"
        self.rec.survey(self.config, self.survey, kind=self.options.kind,
                        private_zones_of=() if onboard else None)
        try:
            gcs = GroundStation(connections, signing=signing, lost_after_s=self.options.lost_after_s,
                                heartbeat_period_s=0.5, route_between_links=True)
        except (ValueError, MavlinkIoError, OSError) as exc:
            raise LinkFailure(f"cannot open the vehicles' links: {exc}") from None
        self.gcs = gcs
        with gcs:
            gcs.add_listener(self._on_vehicle_event)
            self._connect(gcs, connections)
            active = [r for r in self.runs.values() if r.left_out is None]
            if not active:
                raise LinkFailure("no vehicle answered; check the connection strings and that "
                                  "the vehicles (or `fleet sim`) are running")
            self._negotiate_and_plan([r.name for r in active])
            self._upload([r for r in self.runs.values() if r.plan is not None])
            all_verified = all(r.verified for r in active if r.plan is not None)
            covered = None
            if self.options.start:
                self._fly(gcs)
                covered = self._coverage()
                self.rec.coverage(self.now_s(), covered)  # the final figure, for the review
        return RunResult(self.plan, self.runs, covered, self.events, self.renegotiations,
                         self.now_s(), all_verified)

    def _connect(self, gcs: GroundStation, connections: list[str]) -> None:
        """Wait for every vehicle at once (one slow or absent vehicle must not eat the
        others' time): heartbeat first, then a position."""
        deadline = time.monotonic() + self.options.connect_timeout_s
        links = dict(zip(connections, gcs.links, strict=True))
        found: dict[str, Vehicle] = {}
        claimed: set[int] = set()
        pending = list(self.runs.values())
        while pending and time.monotonic() < deadline:
            for r in list(pending):
                vehicle = self._match(gcs, r.config, links[r.config.connection], claimed)
                if vehicle is not None:
                    claimed.add(vehicle.system_id)
                    found[r.name] = vehicle
                    pending.remove(r)
            if pending:
                time.sleep(0.05)
        for r in pending:
            r.left_out = "never answered"
            self.event("warning", f"{r.name}: no heartbeat within "
                       f"{self.options.connect_timeout_s:g} s; left out of the survey")
        position_deadline = max(deadline, time.monotonic() + 2.0)
        for name, vehicle in found.items():
            r = self.runs[name]
            remaining = max(0.1, position_deadline - time.monotonic())
            if not vehicle.telemetry.wait_for(lambda t: t.position is not None, remaining):
                r.left_out = "no position"
                self.event("warning", f"{r.name}: no position within the connect timeout; "
                           "left out of the survey")
                continue
            pos = vehicle.telemetry.position
            assert pos is not None
            r.vehicle = vehicle
            r.start = GeoPoint(pos.latitude_deg, pos.longitude_deg)
            self.console.line(f"{r.name}: system {vehicle.system_id} ({vehicle.autopilot.name}) "
                              f"at {pos.latitude_deg:.6f}, {pos.longitude_deg:.6f}")

    @staticmethod
    def _match(gcs: GroundStation, vc: VehicleConfig, link: object,
               claimed: set[int]) -> Vehicle | None:
        """The discovered vehicle that is ``vc``: by system id, else the one on its link."""
        for v in list(gcs.vehicles.values()):
            if v.system_id in claimed:
                continue
            if vc.system_id is not None and v.system_id == vc.system_id:
                return v
            if vc.system_id is None and v.link is link:
                return v
        return None

    def _negotiate_and_plan(self, names: list[str]) -> None:
        assert self.survey is not None
        starts = {n: self.runs[n].start for n in names}
        self.console.line(f"negotiating among {', '.join(names)} "
                          f"({self.config.negotiation.mode})")
        if len(names) == 1:
            agreement = _single(self.survey.area_m, names[0], self.negotiate, self.config,
                                self.survey, starts)
        elif self.config.negotiation.mode == "onboard":
            agreement = self._negotiate_onboard(names)
        else:
            agreement = self.negotiate(self.config, self.survey, starts, names=names,
                                       observer=self.rec.negotiation_observer(agreement_names=names))
        self.plan = plan_missions(self.config, self.survey, agreement, starts)
        self.rec.plan(self.config, self.plan, self.now_s())
        for name, vp in self.plan.vehicles.items():
            self.runs[name].plan = vp
            self.runs[name].items = list(vp.mission.items)
            self.console.line(f"{name}: {vp.share:.1%} of the area, {len(vp.mission.items)} items, "
                              f"{vp.mission.estimates.path_length_m:.0f} m, "
                              f"~{vp.mission.estimates.flight_time_s / 60:.1f} min")

    def _negotiate_onboard(self, names: list[str]) -> AreaAgreement:
        """Each vehicle's agent negotiates on its companion computer (``fleet agent``);
        the ground station opens the session and collects the agreement."""
        from fleet.onboard.coordinator import negotiate_onboard

        assert self.gcs is not None
        # Agent ids are places among the vehicles that joined, known only once they have.
        result = negotiate_onboard(self.config, self.gcs, names,
                                   observer_for=self.rec.negotiation_observer)
        for name in result.left_out:
            self.runs[name].left_out = "its agent never joined the negotiation"
            self.event("warning", f"{name}: its on-board agent never answered; left out")
        for name, reason in result.refused.items():
            self.runs[name].left_out = f"its agent refused: {reason}"
            self.event("warning", f"{name}: its on-board agent refused ({reason}); left out")
        if not result.agreement.sub_areas:
            raise PlanningError("the on-board negotiation reached no agreement; check that "
                                "`fleet agent` runs on every vehicle's companion computer")
        return result.agreement

    def _upload(self, runs: list[VehicleRun]) -> None:
        plans = {r.vehicle.system_id: to_wire_items(r.items) for r in runs if r.vehicle}
        by_id = {r.vehicle.system_id: r for r in runs if r.vehicle}

        def progress(sysid: int) -> Callable[[TransferProgress], None]:
            r = by_id[sysid]

            def cb(p: TransferProgress) -> None:
                if p.phase != "upload":
                    return  # the read-back for verification is not the upload's progress
                self.console.progress(r.name, p.items_done, p.items_total)
                self.rec.upload_progress(r.name, p.items_done, p.items_total, self.now_s())

            return cb

        started = time.monotonic()
        results = _upload_all(self._gcs_of(runs), plans, self.options.upload_attempts, progress)
        for sysid, result in results.items():
            r = by_id[sysid]
            if isinstance(result, MissionError):
                r.verified, r.upload_error = False, str(result)
                r.attempts = self.options.upload_attempts
                self.event("error", f"{r.name}: mission upload failed: {result}")
            else:
                r.verified = bool(result.verified)
                r.attempts = int(getattr(result, "attempts", 1))
                r.upload_s = float(getattr(result, "total_s", time.monotonic() - started))
                if not r.verified:
                    r.upload_error = "read-back did not match"
            self.rec.upload_result(r.name, r.verified, r.attempts, r.upload_error, self.now_s())
        if not any(r.verified for r in runs):
            raise UploadFailure("no mission could be uploaded and verified; see the errors above")

    def _gcs_of(self, runs: list[VehicleRun]) -> dict[int, Vehicle]:
        return {r.vehicle.system_id: r.vehicle for r in runs if r.vehicle is not None}

    # --- flying -----------------------------------------------------------------------

    def _on_vehicle_event(self, ev: VehicleEvent) -> None:
        if ev.kind != "lost":
            return
        with self._lock:
            for r in self.runs.values():
                if r.vehicle is not None and r.vehicle.system_id == ev.vehicle.system_id:
                    self._lost_queue.append(r.name)

    def _fly(self, gcs: GroundStation) -> None:
        flying = [r for r in self.runs.values() if r.verified and r.vehicle is not None]
        for r in self.runs.values():
            if r.plan is not None and not r.verified and flying:
                # Never started on an unverified mission: its part goes to the others.
                self.event("warning", f"{r.name}: not started (mission not verified); its "
                           "sub-area is renegotiated among the verified vehicles")
                self._reassign(r.plan.sub_area_m, flying)
        # Every position report is taken as it arrives (not polled), so fast vehicles and
        # simulations at a high time scale still leave a dense track.
        removers = [r.vehicle.telemetry.add_listener(self._telemetry_listener(r))
                    for r in flying]
        try:
            for r in flying:
                try:
                    _start_mission(r.vehicle)
                    r.started = True
                    r.missions_flown = 1
                    self.event("info", f"{r.name}: mission started")
                except (MavlinkIoError, ValueError) as exc:
                    self.event("error", f"{r.name}: could not start the mission: {exc}")
            self._follow(flying)
        finally:
            for remove in removers:
                remove()

    def _follow(self, flying: list[VehicleRun]) -> None:
        deadline = time.monotonic() + self.options.survey_timeout_s
        last_cov = 0.0
        while time.monotonic() < deadline:
            time.sleep(self.options.poll_period_s)
            with self._lock:
                lost, self._lost_queue = self._lost_queue, []
            for name in lost:
                self._handle_lost(name)
            for r in flying:
                if r.started and not r.lost and not r.finished and r.airborne \
                        and r.vehicle.telemetry.armed is False:
                    r.finished = True
                    self.event("info", f"{r.name}: landed, mission done")
            if time.monotonic() - last_cov > 2.0:
                last_cov = time.monotonic()
                covered = self._coverage()
                self.rec.coverage(self.now_s(), covered)
                self.console.line(self._status_line(flying, covered))
            if all(r.finished or r.lost or not r.started for r in flying):
                break
        else:
            self.event("warning", "survey timeout: some vehicles were still flying")

    @staticmethod
    def _status_line(flying: list[VehicleRun], covered: float) -> str:
        parts = []
        for r in flying:
            if r.lost:
                parts.append(f"{r.name} lost")
            elif r.finished:
                parts.append(f"{r.name} done")
            else:
                progress = r.vehicle.telemetry.mission_progress if r.vehicle else None
                item = progress.current_index if progress is not None else 0
                parts.append(f"{r.name} item {item}/{len(r.items)}")
        return f"  survey {covered:6.1%} covered | " + ", ".join(parts)

    def _telemetry_listener(self, r: VehicleRun) -> Callable[[str, object], None]:
        assert r.vehicle is not None and self.survey is not None
        telemetry = r.vehicle.telemetry
        frame = self.survey.frame
        survey_altitude_m = SURVEY_ALTITUDE_FRACTION * altitude_for(self.config, r.config)

        def listener(kind: str, value: object) -> None:
            if r.lost:
                return
            if kind == "status_texts":
                if "failsafe" in getattr(value, "text", "").lower() and r.started \
                        and not r.finished:
                    with self._lock:
                        if r.name not in self._lost_queue:
                            self._lost_queue.append(r.name)
                return
            if kind != "position":
                return
            pos = value
            if telemetry.armed:
                r.airborne = True
            x, y = frame.to_local(pos.latitude_deg, pos.longitude_deg)
            point = (float(x), float(y))
            if pos.relative_altitude_m >= survey_altitude_m and r.started:
                with self._lock:
                    if r.track_m:
                        px, py = r.track_m[-1]
                        r.flown_m += ((x - px) ** 2 + (y - py) ** 2) ** 0.5
                    if not r.track_m or r.track_m[-1] != point:
                        r.track_m.append(point)
            battery = telemetry.battery.remaining_percent if telemetry.battery else None
            progress = telemetry.mission_progress
            current = progress.current_index if progress else None
            self.rec.telemetry(r.name, self.now_s(), pos.latitude_deg, pos.longitude_deg,
                               pos.relative_altitude_m, pos.ground_speed_m_s, battery, current)

        return listener

    def _coverage(self) -> float:
        assert self.survey is not None
        with self._lock:
            tracks = [(list(r.track_m), r.config) for r in self.runs.values() if r.track_m]
        prints = [footprint(t, swath_for(self.config, c)) for t, c in tracks]
        return covered_fraction(self.survey.area_m, prints)

    def _handle_lost(self, name: str) -> None:
        r = self.runs[name]
        if r.lost or r.finished or not r.started or r.plan is None:
            return
        r.lost = True
        self.event("warning", f"{name}: lost mid-survey (link silent or failsafe); "
                   "renegotiating the part it has not flown")
        assert self.survey is not None
        with self._lock:
            track = list(r.track_m)
        flown = footprint(track, swath_for(self.config, r.config))
        remainder = unflown_part(r.plan.sub_area_m, flown, swath_for(self.config, r.config))
        if remainder.is_empty:
            self.event("info", f"{name}: nothing left unflown")
            return
        survivors = [s for s in self.runs.values()
                     if s.started and not s.lost and s.vehicle is not None]
        if not survivors:
            self.event("error", "no vehicle left to take over the unflown part")
            return
        self._reassign(remainder, survivors)

    def _reassign(self, remainder: Polygon | MultiPolygon, survivors: list[VehicleRun]) -> None:
        assert self.survey is not None
        starts = {}
        for s in survivors:
            pos = s.vehicle.telemetry.position
            starts[s.name] = GeoPoint(pos.latitude_deg, pos.longitude_deg) if pos else s.start
        names = [s.name for s in survivors]
        self.renegotiations += 1
        if len(names) == 1:
            pieces = {names[0]: remainder}
        else:
            try:
                agreement = self.negotiate(
                    self.config, self.survey, starts, area_m=remainder, names=names,
                    observer=self.rec.negotiation_observer(agreement_names=names))
            except (PlanningError, ValueError) as exc:
                self.event("error", f"renegotiation failed: {exc}; giving the remainder to "
                           f"{names[0]}")
                pieces = {names[0]: remainder}
            else:
                pieces = dict(agreement.sub_areas)
        for s in survivors:
            piece = pieces.get(s.name)
            if piece is None or piece.is_empty or piece.area <= 0:
                continue
            self._extend_mission(s, piece, starts[s.name])

    def _extend_mission(self, s: VehicleRun, piece: Polygon | MultiPolygon,
                        position: GeoPoint) -> None:
        assert self.survey is not None and s.vehicle is not None
        progress = s.vehicle.telemetry.mission_progress
        current = progress.current_index if progress is not None else 0
        keep = [] if s.finished else _remaining_survey_items(s.items, current)
        start = _last_position(keep) or position
        try:
            extra = plan_vehicle_mission(self.config, self.survey, s.config, piece, start)
        except PlanningError as exc:
            self.event("error", f"{s.name}: cannot plan its new part: {exc}")
            return
        items = _splice(s.items, keep, list(extra.items))
        wire = to_wire_items(items)
        try:
            report = s.vehicle.mission.upload(wire, verify=True,
                                              attempts=self.options.upload_attempts)
        except MissionError as exc:
            self.event("error", f"{s.name}: new mission upload failed: {exc}")
            return
        if not report.verified:
            self.event("error", f"{s.name}: new mission not verified; not resumed")
            return
        s.items = items
        self.rec.extended_mission(s.name, piece, self.survey, extra, self.now_s())
        self.rec.upload_result(s.name, True, int(getattr(report, "attempts", 1)), None,
                               self.now_s())
        if not s.started:
            self.event("info", f"{s.name}: takes over {piece.area:.0f} m² before the start; "
                       "new mission uploaded and verified")
            return
        try:
            if s.finished:
                s.finished = False
                _start_mission(s.vehicle)
            else:
                s.vehicle.action.set_current_item(1)  # past the takeoff: go on where it was
                s.vehicle.action.start_mission()
        except (MavlinkIoError, ValueError) as exc:
            self.event("error", f"{s.name}: could not resume: {exc}")
            return
        s.missions_flown += 1
        self.event("info", f"{s.name}: new mission uploaded, verified and resumed "
                   f"(+{piece.area:.0f} m²)")


def _single(area_m: object, name: str, negotiate: Negotiate, config: FleetConfig,
            survey: Survey, starts: dict) -> AreaAgreement:
    """One vehicle left: it takes the whole area (no negotiation needed)."""
    del negotiate, starts, config
    task = AreaSurveyTask(survey.area_m)
    return AreaAgreement(
        outcome=Outcome.FAILED, steps=0, wall_time_s=0.0, messages=0, wire_bytes=0,
        names=(name,), dropped=(), claims={name: (0.0, 1.0)}, sub_areas={name: survey.area_m},
        shares={name: 1.0}, repaired_shares={name: 1.0}, predicted_shares={name: 1.0},
        capability_shares={name: 1.0}, discount_factors={name: 1.0},
        dim_total_m2=task.dim_total, global_coverage_m2=task.dim_total,
        global_coverage_repaired_m2=task.dim_total, task=task)


def _upload_all(vehicles: dict[int, Vehicle], plans: dict, attempts: int,
                progress: Callable[[int], Callable[[object], None]]) -> dict:
    import concurrent.futures

    def one(sysid: int) -> object:
        return vehicles[sysid].mission.upload(plans[sysid], verify=True, attempts=attempts,
                                              progress=progress(sysid))

    results: dict = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, len(plans))) as pool:
        futures = {pool.submit(one, s): s for s in plans}
        for fut in concurrent.futures.as_completed(futures):
            try:
                results[futures[fut]] = fut.result()
            except MissionError as exc:
                results[futures[fut]] = exc
    return results


def _start_mission(vehicle: Vehicle) -> None:
    """Arm and fly the uploaded mission from its first item."""
    vehicle.action.set_intent(FlightIntent.MISSION)
    vehicle.action.arm()
    vehicle.action.start_mission()


_END_COMMANDS = {MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.NAV_LAND}


def _remaining_survey_items(items: list[PlanItem], current: int) -> list[PlanItem]:
    """The items still to fly from ``current`` on, without the final RTL/land."""
    rest = items[max(current, 0):]
    return [i for i in rest if i.command not in _END_COMMANDS]


def _last_position(items: list[PlanItem]) -> GeoPoint | None:
    for item in reversed(items):
        if item.command == MavCmd.NAV_WAYPOINT:
            return GeoPoint(item.latitude_deg, item.longitude_deg)
    return None


def _splice(old: list[PlanItem], keep: list[PlanItem], extra: list[PlanItem]) -> list[PlanItem]:
    """A new mission: a takeoff (completes at once when airborne), what was left of the
    old mission, the new part's survey (without its own takeoff), then the old ending."""
    takeoff = next((i for i in old if i.command == MavCmd.NAV_TAKEOFF), None)
    ending = [i for i in old[-2:] if i.command in _END_COMMANDS] or \
        [i for i in extra if i.command in _END_COMMANDS]
    body = [i for i in extra if i.command not in _END_COMMANDS and i.command != MavCmd.NAV_TAKEOFF]
    keep = [i for i in keep if i.command != MavCmd.NAV_TAKEOFF]
    head = [takeoff] if takeoff is not None else []
    merged = head + keep + body + ending[-1:]
    return [i.with_seq(k) for k, i in enumerate(merged)]
