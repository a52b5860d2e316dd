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

from fleet.config import FleetConfig, VehicleConfig
from fleet.convert import to_wire_items
from fleet.coverage import SURVEY_ALTITUDE_FRACTION, covered_fraction, footprint
from fleet.planning import (
    FleetPlan,
    PlanningError,
    Survey,
    altitude_for,
    load_survey,
    negotiate_ground,
    plan_missions,
    swath_for,
    whole_area_agreement,
)
from fleet.recorder_bridge import RunRecorder
from fleet.run_state import (
    Console,
    LinkFailure,
    Negotiate,
    RunOptions,
    RunResult,
    UploadFailure,
    VehicleRun,
)
from fleet.takeover import TakeoverMixin, start_mission
from mavlink_io.gcs import GroundStation, VehicleEvent
from mavlink_io.telemetry import Position, StatusText, TelemetryValue
from mavlink_io.transfer_common import TransferProgress
from mavlink_io.types import MavlinkIoError, MissionError
from mavlink_io.vehicle import Vehicle
from mavlink_io.wire import SigningConfig
from missions.geodesy import GeoPoint
from negotiation.area_survey import AreaAgreement


class FleetRun(TakeoverMixin):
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
            agreement = whole_area_agreement(self.survey, names[0])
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

        assert self.gcs is not None
        results = self.gcs.upload_missions(plans, verify=True,
                                           attempts=self.options.upload_attempts,
                                           progress=progress)
        for sysid, result in results.items():
            r = by_id[sysid]
            if isinstance(result, MissionError):
                r.verified, r.upload_error = False, str(result)
                r.attempts = self.options.upload_attempts
                self.event("error", f"{r.name}: mission upload failed: {result}")
            else:
                r.verified = bool(result.verified)
                r.attempts = result.attempts
                r.upload_s = result.total_s
                if not r.verified:
                    r.upload_error = "read-back did not match"
            self.rec.upload_result(r.name, r.verified, r.attempts, r.upload_error, self.now_s())
        if not any(r.verified for r in runs):
            raise UploadFailure("no mission could be uploaded and verified; see the errors above")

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
                    start_mission(r.vehicle)
                    r.started = True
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

    def _telemetry_listener(self, r: VehicleRun) -> Callable[[TelemetryValue], None]:
        assert r.vehicle is not None and self.survey is not None
        telemetry = r.vehicle.telemetry
        frame = self.survey.frame
        survey_altitude_m = SURVEY_ALTITUDE_FRACTION * altitude_for(self.config, r.config)

        def listener(value: TelemetryValue) -> None:
            if r.lost:
                return
            if isinstance(value, StatusText):
                if "failsafe" in value.text.lower() and r.started and not r.finished:
                    with self._lock:
                        if r.name not in self._lost_queue:
                            self._lost_queue.append(r.name)
                return
            if not isinstance(value, Position):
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
