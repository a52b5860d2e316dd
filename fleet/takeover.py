"""Taking over a vehicle's part: when it is lost mid-survey (or its mission could not be
verified before the start), the part it has not flown is renegotiated among the vehicles
still flying, whose missions are extended, uploaded, verified and resumed."""

from __future__ import annotations

import threading
from collections.abc import Callable

from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig
from fleet.convert import to_wire_items
from fleet.coverage import footprint, unflown_part
from fleet.mission_splice import last_position, remaining_survey_items, splice
from fleet.planning import PlanningError, Survey, plan_vehicle_mission, swath_for
from fleet.recorder_bridge import RunRecorder
from fleet.run_state import Negotiate, RunOptions, VehicleRun
from mavlink_io.autopilots import FlightIntent
from mavlink_io.types import MavlinkIoError, MissionError
from mavlink_io.vehicle import Vehicle
from missions.geodesy import GeoPoint


class TakeoverMixin:
    """The takeover half of :class:`fleet.run.FleetRun` (it provides these attributes)."""

    config: FleetConfig
    rec: RunRecorder
    options: RunOptions
    negotiate: Negotiate
    runs: dict[str, VehicleRun]
    survey: Survey | None
    renegotiations: int
    _lock: threading.Lock
    event: Callable[[str, str], None]
    now_s: Callable[[], float]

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
        keep = [] if s.finished else remaining_survey_items(s.items, current)
        start = last_position(keep) or position
        try:
            extra = plan_vehicle_mission(self.config, self.survey, s.config, piece, start)
        except PlanningError as exc:
            self.event("error", f"{s.name}: cannot plan its new part: {exc}")
            return
        items = splice(s.items, keep, list(extra.items))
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
        self.rec.upload_result(s.name, True, report.attempts, None,
                               self.now_s())
        if not s.started:
            self.event("info", f"{s.name}: takes over {piece.area:.0f} m² before the start; "
                       "new mission uploaded and verified")
            return
        try:
            if s.finished:
                s.finished = False
                start_mission(s.vehicle)
            else:
                s.vehicle.action.set_current_item(1)  # past the takeoff: go on where it was
                s.vehicle.action.start_mission()
        except (MavlinkIoError, ValueError) as exc:
            self.event("error", f"{s.name}: could not resume: {exc}")
            return
        self.event("info", f"{s.name}: new mission uploaded, verified and resumed "
                   f"(+{piece.area:.0f} m²)")


def start_mission(vehicle: Vehicle) -> None:
    """Arm and fly the uploaded mission from its first item."""
    vehicle.action.set_intent(FlightIntent.MISSION)
    vehicle.action.arm()
    vehicle.action.start_mission()
