"""``fleet run``: connect, negotiate, plan, upload, verify, and optionally fly the survey.

The run in stages (each logged to the recording and reported to the console); every
vehicle moves through the states of :mod:`fleet.vehicle_state`:

1. connect: one ground station over every vehicle's link; wait for each vehicle's
   heartbeat and readiness; a vehicle that never answers is left out;
2. negotiate with the live positions (ground or on board) and plan the missions; the
   mission files are written at once;
3. upload every mission at once (one thread per vehicle), verified by read-back,
   retried, then reported; a vehicle whose mission is not verified is never started;
4. with ``start``: arm, start, follow the survey. A vehicle lost mid-survey (link
   silent, or a failsafe mode before its mission's end) or stalled (progress stopped
   while it flies away; sent to hold, then RTL) has the unflown part of its current
   piece renegotiated among the others, whose extended missions are uploaded, resumed
   and written. The run ends when no vehicle is flying its mission.

A run that gives up (survey timeout, Ctrl-C / SIGTERM, an internal error) first sends
every vehicle still in the air to RTL, or as ``options.on_exit`` says: it never leaves
one armed in AUTO with no one watching.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import replace

from shapely.geometry import Point

from fleet.config import FleetConfig, VehicleConfig
from fleet.convert import to_fence_items, to_wire_items
from fleet.coverage import SURVEY_ALTITUDE_FRACTION, covered_fraction, footprint
from fleet.errors import LinkFailure, UploadFailure
from fleet.mission_files import MissionFiles
from fleet.negotiation_inputs import Survey, altitude_for, load_survey
from fleet.planning import (
    FleetPlan,
    PlanningError,
    negotiate_ground,
    plan_missions,
    whole_area_agreement,
)
from fleet.planning_worker import PlanningWorker
from fleet.progress_watch import ProgressWatch, StallRule
from fleet.run_recorder import RunRecorder
from fleet.run_state import Console, Negotiate, RunOptions, RunResult, VehicleRun
from fleet.takeover import Takeover
from fleet.vehicle_calls import (
    NotReady,
    OnExit,
    in_failsafe,
    make_ready,
    mode_for,
    recall,
    start_survey,
    wait_mode,
)
from fleet.vehicle_state import Assignment, VehicleState
from mavlink_io.autopilots import FlightIntent
from mavlink_io.gcs import GroundStation, VehicleEvent
from mavlink_io.signing import SigningConfig
from mavlink_io.tunnel import ONBOARD_COMPONENT_ID
from mavlink_io.types import MavlinkIoError, MissionError, MissionType
from mavlink_io.vehicle import (
    MissionProgress,
    Position,
    StreamConfig,
    TelemetryValue,
    TransferProgress,
    Vehicle,
)
from missions.errors import MissionsError
from missions.items import MavCmd
from missions.mission import SurveyMission
from negotiation.area_negotiation import AreaAgreement

__all__ = ["Console", "FleetRun", "RunOptions", "RunResult"]

S = VehicleState
#: A plane whose mission ends in a loiter at home is done once it is this close to it
#: (or within three turn radii, whichever is larger).
LOITER_DONE_RADIUS_M = 150.0
#: How long the run waits for a vehicle to report the mode it was sent to.
MODE_CONFIRM_S = 3.0
#: A larger ground negotiation runs in a planning process of its own (see
#: :mod:`fleet.planning_worker`).
PLANNING_PROCESS_MIN_VEHICLES = 16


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
        self.survey: Survey | None = None
        self.plan: FleetPlan | None = None
        self.gcs: GroundStation | None = None
        self.takeover: Takeover | None = None
        self.files = (MissionFiles(config, self.options.out_folder)
                      if self.options.out_folder is not None else None)
        self.timed_out = False
        self.covered: float | None = None
        self._watches: dict[str, ProgressWatch] = {}
        self._furthest: dict[str, int] = {}  # furthest current item of each one's mission
        self._silent_since: dict[str, float] = {}  # link went silent (monotonic s)
        self._signing_problems: list[str] = []  # why silent vehicles were, if signing
        self._answered: set[str] = set()  # vehicles whose heartbeat came (ready or not)
        self._lock = threading.Lock()
        self._worker: PlanningWorker | None = None

    # --- helpers ----------------------------------------------------------------------

    def now_s(self) -> float:
        return time.monotonic() - self.t0

    def event(self, level: str, text: str) -> None:
        self.events.append(text)
        self.rec.event(self.now_s(), level, text)
        self.console.line(text)

    @property
    def renegotiations(self) -> int:
        return self.takeover.renegotiations if self.takeover is not None else 0

    def result(self) -> RunResult:
        """What the run has done so far (complete once :meth:`run` returned)."""
        planned = [r for r in self.runs.values() if r.assignment is not None
                   and r.state is not S.LEFT_OUT]
        return RunResult(self.plan, self.runs, self.covered, self.events, self.renegotiations,
                         self.now_s(), bool(planned) and all(r.verified for r in planned),
                         started=self.options.start, timed_out=self.timed_out,
                         files=list(self.files.files) if self.files else [])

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
        self.takeover = Takeover(self.config, self.survey, self.rec, self.options,
                                 self.negotiate, self._lock, self.event, self.now_s,
                                 self._assignment_changed)
        try:
            rate = self.options.position_rate_hz
            streams = StreamConfig(rates_hz={"GLOBAL_POSITION_INT": rate}) if rate else None
            # The station relays only the on-board agents' frames between the vehicles
            # (their offers travel through it); the autopilots' telemetry is for the
            # station alone: relayed, a hundred vehicles' links would each carry the whole
            # fleet's traffic.
            gcs = GroundStation(connections, signing=signing, lost_after_s=self.options.lost_after_s,
                                heartbeat_period_s=0.5, route_between_links=onboard,
                                relayed_components=(ONBOARD_COMPONENT_ID,),
                                stream_config=streams)
        except (ValueError, MavlinkIoError, OSError) as exc:
            raise LinkFailure(f"cannot open the vehicles' links: {exc}") from None
        self.gcs = gcs
        if self._plans_in_worker():
            self._worker = PlanningWorker()
        try:
            with gcs:
                gcs.add_listener(self._on_vehicle_event)
                try:
                    self._stages(gcs, connections)
                except BaseException as exc:
                    # Whatever ends the run early (Ctrl-C, SIGTERM, a bug), nothing stays
                    # in AUTO unwatched.
                    why = "interrupted" if isinstance(exc, KeyboardInterrupt) else \
                        f"run ended by an error ({type(exc).__name__})"
                    self._give_up(why)
                    raise
        finally:
            if self._worker is not None:
                self._worker.close()
                self._worker = None
        return self.result()

    def _plans_in_worker(self) -> bool:
        """Whether the first negotiation and planning run in a :class:`PlanningWorker`:
        as ``options.planning_process`` says, else for a ground negotiation among more
        than :data:`PLANNING_PROCESS_MIN_VEHICLES` vehicles (a smaller one agrees in
        well under a second, less than the worker takes to start)."""
        if self.config.negotiation.mode == "onboard" or self.negotiate is not negotiate_ground:
            return False
        if self.options.planning_process is not None:
            return self.options.planning_process
        return len(self.config.vehicles) > PLANNING_PROCESS_MIN_VEHICLES

    def _stages(self, gcs: GroundStation, connections: list[str]) -> None:
        self._connect(gcs, connections)
        ready = [r for r in self.runs.values() if r.state is S.READY]
        if not ready:
            if self._signing_problems:
                raise LinkFailure(f"no vehicle answered: {self._signing_problems[0]}")
            not_ready = [r for r in self.runs.values() if r.vehicle is None
                         and r.state is S.LEFT_OUT and r.name in self._answered]
            if not_ready:
                # They answered but never became ready: say why, not "no answer".
                r = not_ready[0]
                raise LinkFailure(f"no vehicle became ready within --connect-timeout: "
                                  f"{r.name}: {r.sm.reason}")
            raise LinkFailure("no vehicle answered; check the connection strings and that "
                              "the vehicles (or `fleet sim`) are running")
        self._negotiate_and_plan([r.name for r in ready])
        self._upload([r for r in self.runs.values() if r.state is S.PLANNED])
        if self.options.start:
            self._fly()
            self.covered = self._coverage()
            self.rec.coverage(self.now_s(), self.covered)  # the final figure, for the review

    def _connect(self, gcs: GroundStation, connections: list[str]) -> None:
        """Wait for every vehicle at once (one slow or absent vehicle must not eat the
        others' time): heartbeat first, then readiness."""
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
            why = self._why_silent(links[r.config.connection])
            if why is not None:
                self._signing_problems.append(why)
            r.advance(S.LEFT_OUT, why or "never answered")
            self.event("warning", f"{r.name}: no heartbeat within "
                       f"{self.options.connect_timeout_s:g} s"
                       f"{f' ({why})' if why else ''}; left out of the survey")
        ready_deadline = max(deadline, time.monotonic() + 2.0)
        self._answered = set(found)
        for name, vehicle in found.items():
            r = self.runs[name]
            try:
                r.start = make_ready(vehicle, max(0.1, ready_deadline - time.monotonic()))
            except NotReady as exc:
                r.advance(S.LEFT_OUT, str(exc))
                self.event("warning", f"{r.name}: {exc}; left out of the survey")
                continue
            r.vehicle = vehicle
            r.advance(S.READY)
            self.console.line(f"{r.name}: system {vehicle.system_id} ({vehicle.autopilot.name}) "
                              f"at {r.start.latitude_deg:.6f}, {r.start.longitude_deg:.6f}")

    def _why_silent(self, link: object) -> str | None:
        """A signing problem seen on a silent vehicle's link, in words (None: none seen)."""
        stats = getattr(link, "stats", None)
        if stats is None or self.config.signing_key_file is None:
            return None
        if stats.unsigned_rejected > 0:
            return ("its frames arrive unsigned but the fleet file sets [signing]: give it "
                    "the key with `fleet keys provision FLEET.toml`")
        if stats.bad_signature_rejected > 0:
            return ("its frames are signed with another key: `fleet keys provision "
                    "FLEET.toml --over-key OLD.key`")
        return None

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
        starts = {}
        for n in names:
            start = self.runs[n].start
            assert start is not None, f"{n} is ready, so make_ready gave it a start"
            starts[n] = start
        missions: dict[str, SurveyMission] | None = None
        if len(names) == 1:
            self.console.line(f"{names[0]} is the only vehicle: it takes the whole area")
            agreement = whole_area_agreement(self.survey, names[0])
        elif self.config.negotiation.mode == "onboard":
            self.console.line(f"negotiating among {', '.join(names)} (onboard)")
            agreement = self._negotiate_onboard(names)
        else:
            self.console.line(f"negotiating among {', '.join(names)} (ground)")
            observer = self.rec.negotiation_observer(agreement_names=names)
            if self._worker is not None:
                planned = self._worker.negotiate_and_plan(self.config, starts, names)
                if observer is not None:
                    for event in planned.events:
                        observer(event)
                agreement, missions = planned.agreement, planned.missions
            else:
                agreement = self.negotiate(self.config, self.survey, starts, names=names,
                                           observer=observer)
        self.plan = plan_missions(self.config, self.survey, agreement, starts, missions)
        self.rec.plan(self.config, self.plan, self.now_s())
        for name, vp in self.plan.vehicles.items():
            r = self.runs[name]
            r.assignment = Assignment(vp.sub_area_m, tuple(vp.mission.items), 0)
            r.advance(S.PLANNED)
            self.console.line(f"{name}: {vp.share:.1%} of the area, {len(vp.mission.items)} items, "
                              f"{vp.mission.estimates.path_length_m:.0f} m, "
                              f"~{vp.mission.estimates.flight_time_s / 60:.1f} min")
        idle = [n for n in names if n not in self.plan.vehicles and self.runs[n].state is S.READY]
        for name in idle:
            # Its transit and climb would cost more than its share saves (a hundred
            # vehicles on a 1 km² field): it stays on the ground, and says so.
            self.runs[name].advance(S.IDLE, "the division gave it no piece: the others "
                                    "finish sooner without it")
        if idle:
            self.console.line(f"{len(idle)} vehicle(s) not needed, staying on the ground: "
                              f"{', '.join(idle[:5])}{', …' if len(idle) > 5 else ''}")
        self._write_files()

    def _negotiate_onboard(self, names: list[str]) -> AreaAgreement:
        """Each vehicle's agent negotiates on its companion computer (``fleet agent``);
        the ground station opens the session and collects the agreement."""
        from fleet.onboard.coordinator import negotiate_onboard

        assert self.gcs is not None
        # Agent ids are places among the vehicles that joined, known only once they have.
        result = negotiate_onboard(self.config, self.gcs, names,
                                   observer_for=self.rec.negotiation_observer)
        for name in result.left_out:
            self.runs[name].advance(S.LEFT_OUT, "its agent never joined the negotiation")
            self.event("warning", f"{name}: its on-board agent never answered; left out")
        for name, reason in result.refused.items():
            self.runs[name].advance(S.LEFT_OUT, f"its agent refused: {reason}")
            self.event("warning", f"{name}: its on-board agent refused ({reason}); left out")
        if not result.agreement.sub_areas:
            raise PlanningError("the on-board negotiation reached no agreement; check that "
                                "`fleet agent` runs on every vehicle's companion computer")
        return result.agreement

    def _write_files(self) -> None:
        if self.files is None or self.plan is None:
            return
        assignments = {r.name: r.assignment for r in self.runs.values()
                       if r.assignment is not None and r.name in self.plan.vehicles}
        if not any(r.started for r in self.runs.values()):
            self.files.write(self.plan, assignments)  # a failure here is the run's end
            return
        try:
            self.files.write(self.plan, assignments)
        except MissionsError as exc:
            # In flight, a file that cannot be written must not stop the watching.
            self.event("error", f"could not write the mission files: {exc}")

    def _assignment_changed(self, r: VehicleRun) -> None:
        self._furthest.pop(r.name, None)
        self._write_files()
        assert r.assignment is not None
        self.console.line(f"{r.name}: mission revision {r.assignment.revision} "
                          f"({len(r.assignment.items)} items)")

    def _upload(self, runs: list[VehicleRun]) -> None:
        by_id = {r.vehicle.system_id: r for r in runs if r.vehicle and r.assignment}
        plans = {sysid: to_wire_items(list(r.assignment.items)) for sysid, r in by_id.items()
                 if r.assignment is not None}
        for r in by_id.values():
            r.advance(S.UPLOADING)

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
        for sysid, r in by_id.items():
            result = results.get(sysid)
            if result is None:
                r.upload_error = "no upload report (the upload never ran)"
                r.attempts = 0
            elif isinstance(result, MissionError):
                r.upload_error = str(result)
                r.attempts = self.options.upload_attempts
            else:
                r.verified = bool(result.verified)
                r.attempts = result.attempts
                r.upload_s = result.total_s
                if not r.verified:
                    r.upload_error = "read-back did not match what was sent"
        self._upload_fences([r for r in by_id.values() if r.verified])
        for r in by_id.values():
            if r.verified:
                r.advance(S.VERIFIED)
            else:
                r.advance(S.NOT_VERIFIED, r.upload_error or "")
                self.event("error", f"{r.name}: mission upload failed: {r.upload_error}")
            self.rec.upload_result(r.name, r.verified, r.attempts, r.upload_error, self.now_s())
        if not any(r.verified for r in runs):
            raise UploadFailure("no mission could be uploaded and verified; see the errors above")

    def _upload_fences(self, runs: list[VehicleRun]) -> None:
        """Each vehicle given turnaround room gets the survey's outer limit as its
        geofence (the one in its ``.plan``), read back intact, or it does not fly: a
        wing that turns outside the area without it is held by nothing. The autopilot's
        fence stays as its owner set it enabled or not (``FENCE_ENABLE``)."""
        assert self.plan is not None and self.gcs is not None
        fenced: dict[int, VehicleRun] = {}
        fences = {}
        for r in runs:
            vp = self.plan.vehicles.get(r.name)
            if r.vehicle is not None and vp is not None and vp.fence_geo is not None:
                fenced[r.vehicle.system_id] = r
                fences[r.vehicle.system_id] = to_fence_items(vp.fence_geo)
        if not fences:
            return
        results = self.gcs.upload_missions(fences, verify=True,
                                           attempts=self.options.upload_attempts,
                                           mission_type=MissionType.FENCE)
        for sysid, r in fenced.items():
            result = results.get(sysid)
            if isinstance(result, MissionError):
                r.verified, r.upload_error = False, f"geofence upload failed: {result}"
            elif result is None or not result.verified:
                r.verified, r.upload_error = False, "geofence read-back not checked"
            else:
                r.fence_items = result.items
                self.event("info", f"{r.name}: geofence (the survey's outer limit) uploaded "
                           f"and verified ({result.items} items)")

    # --- flight -----------------------------------------------------------------------

    def _on_vehicle_event(self, ev: VehicleEvent) -> None:
        if ev.kind != "lost":
            return
        with self._lock:
            for r in self.runs.values():
                if r.vehicle is not None and r.vehicle.system_id == ev.vehicle.system_id:
                    self._silent_since.setdefault(r.name, time.monotonic())

    def _confirmed_silent(self) -> list[str]:
        """Vehicles whose link is still silent ``lost_after_s`` after the ground station
        said so: a loaded station (or radio) that was late with a heartbeat is no loss."""
        now = time.monotonic()
        confirmed = []
        with self._lock:
            for name, since in list(self._silent_since.items()):
                vehicle = self.runs[name].vehicle
                if vehicle is not None and not vehicle.lost:
                    del self._silent_since[name]  # it is back
                elif now - since >= self.options.lost_after_s:
                    del self._silent_since[name]
                    confirmed.append(name)
        return confirmed

    def _survivors(self) -> list[VehicleRun]:
        return [s for s in self.runs.values()
                if s.state in (S.VERIFIED, S.FLYING, S.DONE) and s.vehicle is not None]

    def _fly(self) -> None:
        assert self.takeover is not None
        verified = [r for r in self.runs.values() if r.state is S.VERIFIED]
        for r in self.runs.values():
            if r.state is S.NOT_VERIFIED and verified:
                # Never started on an unverified mission: its part goes to the others.
                self.event("warning", f"{r.name}: not started (mission not verified); its "
                           "piece is renegotiated among the verified vehicles")
                assert r.assignment is not None
                self.takeover.reassign(r.name, r.assignment.piece_m, self._survivors())
        flying = [r for r in self.runs.values() if r.state is S.VERIFIED]
        # Every position report is taken as it arrives (not polled), so fast vehicles and
        # simulations at a high time scale still leave a dense track.
        removers = [r.vehicle.telemetry.add_listener(self._telemetry_listener(r))
                    for r in flying if r.vehicle is not None]
        try:
            for r in flying:
                if self._start(r, "", "the mission"):
                    self._watches[r.name] = ProgressWatch(self._stall_rule(r.config))
                    self.event("info", f"{r.name}: mission started")
            for r in flying:
                if r.state is S.FAILED and self._survivors():
                    self.takeover.hand_over(r, [s for s in self._survivors()
                                                if s.state is S.FLYING])
            self._follow()
        finally:
            for remove in removers:
                remove()

    def _stall_rule(self, vc: VehicleConfig) -> StallRule:
        rule = self.options.stall
        # A plane circling onto a waypoint swings up to a turn diameter away from it.
        return replace(rule, away_m=max(rule.away_m, 4.0 * vc.min_turn_radius_m))

    def _follow(self) -> None:
        deadline = time.monotonic() + self.options.survey_timeout_s
        last_cov = 0.0
        while True:
            if time.monotonic() >= deadline:
                self.timed_out = True
                self.event("warning", f"survey timeout after {self.options.survey_timeout_s:g} s: "
                           "some vehicles were still flying")
                self._give_up("survey timeout")
                break
            time.sleep(self.options.poll_period_s)
            for name in self._confirmed_silent():
                self._handle_lost(name, "link silent")
            for r in list(self.runs.values()):
                if r.active:
                    self._check(r)
            if time.monotonic() - last_cov > 2.0:
                last_cov = time.monotonic()
                self.covered = self._coverage()
                self.rec.coverage(self.now_s(), self.covered)
                self.console.line(self._status_line(self.covered))
            if not any(r.state in (S.STARTING, S.FLYING, S.STALLED) for r in self.runs.values()):
                self._wait_recalled(deadline)
                break

    def _wait_recalled(self, deadline: float) -> None:
        """Vehicles the run sent home are followed until they land (or the deadline)."""
        while time.monotonic() < deadline and any(r.state is S.RECALLED
                                                  for r in self.runs.values()):
            time.sleep(self.options.poll_period_s)
            for r in self.runs.values():
                if r.state is S.RECALLED:
                    self._check(r)

    def _check(self, r: VehicleRun) -> None:
        """One look at a vehicle in the air: landed, loitering at home, failsafe, stall."""
        assert r.vehicle is not None and r.assignment is not None
        telemetry = r.vehicle.telemetry
        progress = telemetry.mission_progress
        index = progress.current_index if progress is not None else 0
        if r.state is S.FLYING:
            # The furthest item since this mission took effect: some autopilots reset
            # MISSION_CURRENT once landed and disarmed.
            self._furthest[r.name] = max(self._furthest.get(r.name, 0), index)
        at_end = (self._furthest.get(r.name, 0) >= r.assignment.return_index
                  or self._past_last_waypoint(r.assignment, progress))
        if r.ever_airborne and telemetry.armed is False:
            if r.state is S.RECALLED:
                r.advance(S.DONE, f"landed ({r.sm.reason})")
                self.event("info", f"{r.name}: {r.sm.reason}")
            elif at_end:
                r.advance(S.DONE, "landed")
                self.event("info", f"{r.name}: landed, mission done")
            elif self._landed_before_its_new_mission(r):
                self._restart(r)
            else:
                self._handle_lost(r.name, f"landed at item {index} of "
                                  f"{len(r.assignment.items)}, before its mission's end")
            return
        if r.state is not S.FLYING:
            return
        if not at_end:
            failsafe = in_failsafe(r.vehicle)
            if failsafe is not None:
                self._handle_lost(r.name, f"failsafe ({failsafe}) at item {index}")
                return
        if self._loitering_at_home(r, index):
            r.advance(S.DONE, "loitering at home")
            self.event("info", f"{r.name}: done (loitering at home)")
            return
        stall = self._stall(r, index)
        if stall is not None:
            self._handle_stall(r, stall)

    @staticmethod
    def _past_last_waypoint(a: Assignment, progress: MissionProgress | None) -> bool:
        """The last waypoint before the mission's end is current and reached. PX4 flies
        its mission's RTL item in its RTL mode (src/modules/navigator/mission.cpp), and
        that heartbeat can come before the MISSION_CURRENT that names the item, so the
        RTL mode is then the mission's own end, not a failsafe."""
        last = a.last_waypoint_index
        if progress is None or progress.reached_index is None or last is None:
            return False
        return progress.current_index >= last and progress.reached_index >= last

    def _landed_before_its_new_mission(self, r: VehicleRun) -> bool:
        """Landed in its mission mode at the start of an extended mission: it had finished
        the old one (its heartbeat said so too late) before the new one arrived."""
        assert r.vehicle is not None and r.assignment is not None
        return (r.state is S.FLYING and r.assignment.revision > 0
                and self._furthest.get(r.name, 0) <= 1 and in_failsafe(r.vehicle) is None
                and r.vehicle.telemetry.mode == mode_for(r.vehicle, FlightIntent.MISSION))

    def _start(self, r: VehicleRun, why: str, what: str) -> bool:
        """STARTING, the autopilot's start sequence, then FLYING; FAILED (and said) if the
        vehicle refuses. ``what`` names the mission in the message."""
        assert r.vehicle is not None
        r.advance(S.STARTING, why)
        try:
            start_survey(r.vehicle, self.options.start_deadline_s)
        except (MavlinkIoError, ValueError) as exc:
            r.advance(S.FAILED, f"could not start {what}: {exc}")
            self.event("error", f"{r.name}: could not start {what}: {exc}")
            return False
        r.advance(S.FLYING)
        return True

    def _restart(self, r: VehicleRun) -> None:
        r.ever_airborne = False  # it landed: "disarmed" must mean after this start
        if self._start(r, "landed before its extended mission arrived: started again",
                       "its extended mission"):
            self.event("info", f"{r.name}: had landed before its extended mission arrived; "
                       "started again")

    def _loitering_at_home(self, r: VehicleRun, index: int) -> bool:
        """A mission ending in an unlimited loiter (or a plane's RTL, which circles home
        until told otherwise: ArduPlane/mode_rtl.cpp) is done once its last item is
        current and the vehicle is near it."""
        assert r.assignment is not None and r.vehicle is not None and self.survey is not None
        a = r.assignment
        plane = r.config.min_turn_radius_m > 0
        if a.ending is None or index < a.final_index:
            return False
        if a.ending is MavCmd.NAV_LOITER_UNLIM:
            target = a.target_of(a.final_index)
        elif a.ending is MavCmd.NAV_RETURN_TO_LAUNCH and plane:
            target = (r.start.latitude_deg, r.start.longitude_deg) if r.start else None
        else:
            return False
        pos = r.vehicle.telemetry.position
        if target is None or pos is None:
            return False
        frame = self.survey.frame
        x, y = frame.to_local(pos.latitude_deg, pos.longitude_deg)
        tx, ty = frame.to_local(*target)
        radius_m = max(LOITER_DONE_RADIUS_M, 3.0 * r.config.min_turn_radius_m)
        return bool(((x - tx) ** 2 + (y - ty) ** 2) ** 0.5 <= radius_m)

    def _stall(self, r: VehicleRun, index: int) -> str | None:
        assert r.vehicle is not None and r.assignment is not None and self.survey is not None
        watch = self._watches.get(r.name)
        pos = r.vehicle.telemetry.position
        if watch is None or pos is None or index >= r.assignment.return_index:
            return None
        if r.vehicle.telemetry.mode != mode_for(r.vehicle, FlightIntent.MISSION):
            return None
        frame = self.survey.frame
        x, y = frame.to_local(pos.latitude_deg, pos.longitude_deg)
        target = r.assignment.target_of(index)
        distance = None
        if target is not None:
            tx, ty = frame.to_local(*target)
            distance = float(((x - tx) ** 2 + (y - ty) ** 2) ** 0.5)
        outside = float(r.assignment.piece_m.distance(Point(float(x), float(y))))
        return watch.observe(time.monotonic(), index, distance, outside)

    def _handle_stall(self, r: VehicleRun, why: str) -> None:
        """Hold (stop flying away), then RTL; its unflown part goes to the others."""
        assert r.vehicle is not None and self.takeover is not None
        r.advance(S.STALLED, why)
        self.event("warning", f"{r.name}: stalled ({why}); sent to hold, then RTL")
        try:
            recall(r.vehicle, OnExit.HOLD)
            time.sleep(max(0.0, self.options.stall_hold_s))
            mode = recall(r.vehicle, OnExit.RTL)
        except (MavlinkIoError, ValueError) as exc:
            self.event("error", f"{r.name}: could not send it home after the stall: {exc}")
            return
        r.advance(S.RECALLED, f"stalled: {why}; sent to {mode}")
        self.takeover.hand_over(r, [s for s in self._survivors() if s.state is not S.VERIFIED])

    def _handle_lost(self, name: str, why: str) -> None:
        assert self.takeover is not None
        r = self.runs[name]
        if r.state not in (S.STARTING, S.FLYING, S.STALLED, S.RECALLED):
            return
        handed_over = r.state is not S.RECALLED  # a recalled vehicle's part is gone already
        r.advance(S.LOST, why)
        self.event("warning", f"{name}: lost mid-survey ({why}); renegotiating the part of "
                   "its current piece it has not flown" if handed_over
                   else f"{name}: lost on its way home ({why})")
        if handed_over:
            self.takeover.hand_over(r, [s for s in self._survivors()
                                        if s.state is not S.VERIFIED])

    def _give_up(self, why: str) -> None:
        """Every vehicle still in the air is taken off its mission as ``on_exit`` says."""
        how = self.options.on_exit
        for r in self.runs.values():
            if r.state not in (S.STARTING, S.FLYING, S.STALLED) or r.vehicle is None:
                continue
            if how is OnExit.NONE:
                self.event("warning", f"{r.name}: {why}; left as it is (--on-exit none)")
                continue
            try:
                mode = recall(r.vehicle, how)
            except (MavlinkIoError, ValueError) as exc:
                self.event("error", f"{r.name}: {why}; could not send it to {how.value}: {exc}")
                continue
            confirmed = mode is not None and wait_mode(r.vehicle, mode, MODE_CONFIRM_S)
            r.advance(S.RECALLED, f"{why}; sent to {mode}")
            self.event("warning", f"{r.name}: {why}; sent to {mode}" +
                       ("" if confirmed else " (not yet confirmed by its heartbeat)"))

    def _status_line(self, covered: float) -> str:
        parts = []
        for r in self.runs.values():
            if not r.started:
                continue
            if r.state is S.FLYING and r.vehicle is not None and r.assignment is not None:
                progress = r.vehicle.telemetry.mission_progress
                item = progress.current_index if progress is not None else 0
                parts.append(f"{r.name} item {item}/{len(r.assignment.items)}")
            else:
                parts.append(f"{r.name} {r.state.value}")
        return f"  survey {covered:6.1%} covered | " + ", ".join(parts)

    def _telemetry_listener(self, r: VehicleRun) -> Callable[[TelemetryValue], None]:
        assert r.vehicle is not None and self.survey is not None
        telemetry = r.vehicle.telemetry
        frame = self.survey.frame
        survey_altitude_m = SURVEY_ALTITUDE_FRACTION * altitude_for(self.config, r.config)

        def listener(value: TelemetryValue) -> None:
            if r.state is S.LOST or not isinstance(value, Position):
                return
            pos = value
            started = r.started
            if telemetry.armed and started:
                r.ever_airborne = True
            x, y = frame.to_local(pos.latitude_deg, pos.longitude_deg)
            point = (float(x), float(y))
            if pos.relative_altitude_m >= survey_altitude_m and started:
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
        prints = [footprint(t, self.survey.swath_m[c.name]) for t, c in tracks]
        return covered_fraction(self.survey.area_m, prints)
