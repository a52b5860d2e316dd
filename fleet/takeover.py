"""Taking over a vehicle's part: when it is lost mid-survey, stalls, or its mission could
not be verified or started, the part it has not flown is renegotiated among the vehicles
still flying, whose missions are extended, uploaded, verified and resumed.

The part handed over is what is left unflown of the vehicle's *current* assignment:
for a vehicle that had itself taken over a piece, that piece is included. Each
survivor's :class:`~fleet.vehicle_state.Assignment` is replaced whole (its piece grown
by the new part, its spliced mission, the next revision), so the written files, the
recording and the next takeover all see the new mission.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig
from fleet.convert import to_wire_items
from fleet.coverage import footprint, unflown_part
from fleet.mission_splice import last_position, remaining_survey_items, splice
from fleet.negotiation_inputs import Survey
from fleet.planning import PlanningError, plan_vehicle_mission
from fleet.run_recorder import RunRecorder
from fleet.run_state import Negotiate, RunOptions, VehicleRun
from fleet.vehicle_calls import resume_survey, start_survey
from fleet.vehicle_state import Assignment, VehicleState
from mavlink_io.types import MavlinkIoError, MissionError
from missions.geodesy import GeoPoint

Piece = Polygon | MultiPolygon


@dataclass(frozen=True)
class Handover:
    """One vehicle's unflown remainder, as it was handed to the others."""

    from_vehicle: str
    remainder_m: Piece
    pieces: dict[str, Piece]  # what each survivor was given of it


class Takeover:
    """Hands remainders over; owns nothing but the count and the list of handovers."""

    def __init__(self, config: FleetConfig, survey: Survey, recorder: RunRecorder,
                 options: RunOptions, negotiate: Negotiate, lock: threading.Lock,
                 event: Callable[[str, str], None], now_s: Callable[[], float],
                 assignment_changed: Callable[[VehicleRun], None]) -> None:
        self.config = config
        self.survey = survey
        self.rec = recorder
        self.options = options
        self.negotiate = negotiate
        self._lock = lock
        self.event = event
        self.now_s = now_s
        self.assignment_changed = assignment_changed
        self.handovers: list[Handover] = []

    @property
    def renegotiations(self) -> int:
        return len(self.handovers)

    def remainder_of(self, r: VehicleRun) -> Piece:
        """What ``r`` has not flown of its current piece."""
        assert r.assignment is not None
        with self._lock:
            track = list(r.track_m)
        swath_m = self.survey.swath_m[r.name]
        return unflown_part(r.assignment.piece_m, footprint(track, swath_m), swath_m)

    def hand_over(self, r: VehicleRun, survivors: list[VehicleRun]) -> None:
        """Give what ``r`` has not flown of its current assignment to ``survivors``."""
        if r.assignment is None:
            return
        remainder = self.remainder_of(r)
        if remainder.is_empty:
            self.event("info", f"{r.name}: nothing left unflown")
            return
        if not survivors:
            self.event("error", f"{r.name}: no vehicle left to take over the unflown part")
            return
        self.reassign(r.name, remainder, survivors)

    def reassign(self, from_name: str, remainder: Piece, survivors: list[VehicleRun]) -> None:
        starts: dict[str, GeoPoint] = {}
        for s in survivors:
            assert s.vehicle is not None and s.start is not None
            pos = s.vehicle.telemetry.position
            starts[s.name] = GeoPoint(pos.latitude_deg, pos.longitude_deg) if pos else s.start
        names = [s.name for s in survivors]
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
                pieces = without_slivers(dict(agreement.sub_areas))
        self.handovers.append(Handover(from_name, remainder, pieces))
        for s in survivors:
            piece = pieces.get(s.name)
            if piece is None or piece.is_empty or piece.area <= 0:
                continue
            self._extend_mission(s, piece, starts[s.name])

    def _extend_mission(self, s: VehicleRun, piece: Piece, position: GeoPoint) -> None:
        assert s.vehicle is not None and s.assignment is not None
        old = s.assignment
        progress = s.vehicle.telemetry.mission_progress
        current = progress.current_index if progress is not None else 0
        # At its final return (or landed already, perhaps before its heartbeat said so)
        # it starts the new mission afresh; in the middle of its survey it resumes.
        done = s.state is VehicleState.DONE or current >= old.return_index
        keep = [] if done else remaining_survey_items(list(old.items), current)
        start = last_position(keep) or position
        try:
            extra = plan_vehicle_mission(self.config, self.survey, s.config, piece, start)
        except PlanningError as exc:
            self.event("error", f"{s.name}: cannot plan its new part: {exc}")
            return
        items = splice(list(old.items), keep, list(extra.items))
        before_start = s.state is VehicleState.VERIFIED
        if before_start:
            s.advance(VehicleState.UPLOADING, "takes over a piece before the start")
        try:
            report = s.vehicle.mission.upload(to_wire_items(items), verify=True,
                                              attempts=self.options.upload_attempts)
            verified, error = bool(report.verified), None if report.verified else \
                "read-back did not match"
            attempts = report.attempts
        except MissionError as exc:
            verified, error, attempts = False, str(exc), self.options.upload_attempts
        self.rec.upload_result(s.name, verified, attempts, error, self.now_s())
        if not verified:
            self.event("error", f"{s.name}: new mission not uploaded and verified ({error}); "
                       "not resumed")
            if before_start:
                s.upload_error = error
                s.verified = False
                s.advance(VehicleState.NOT_VERIFIED, error or "")
            return
        s.assignment = Assignment(piece_m=merged_piece(old.piece_m, piece), items=tuple(items),
                                  revision=old.revision + 1)
        self.rec.extended_mission(s.name, piece, self.survey, extra, self.now_s())
        self.assignment_changed(s)
        if before_start:
            s.advance(VehicleState.VERIFIED, "extended mission verified")
            self.event("info", f"{s.name}: takes over {piece.area:.0f} m² before the start; "
                       "new mission uploaded and verified")
            return
        try:
            if done:
                s.advance(VehicleState.STARTING, "takes over a piece after its own")
                s.ever_airborne = False  # it landed: "disarmed" must mean after this start
                start_survey(s.vehicle, self.options.start_deadline_s)
                s.advance(VehicleState.FLYING)
            else:
                resume_survey(s.vehicle)
        except (MavlinkIoError, ValueError) as exc:
            self.event("error", f"{s.name}: could not resume: {exc}")
            if s.state is VehicleState.STARTING:
                s.advance(VehicleState.FAILED, f"could not resume: {exc}")
            return
        self.event("info", f"{s.name}: new mission uploaded, verified and resumed "
                   f"(+{piece.area:.0f} m²)")


#: Holes and parts smaller than this are float dust of a union, not geometry (m²).
SLIVER_AREA_M2 = 1.0


#: A survivor's share of a remainder below this fraction of it is not worth a new mission
#: (an upload, a resume, a transit): it goes to the survivor with the largest share.
SLIVER_SHARE = 0.02


def without_slivers(pieces: dict[str, Piece]) -> dict[str, Piece]:
    """``pieces`` with every share under :data:`SLIVER_SHARE` of their total merged into
    the largest one, so nothing is lost and no vehicle flies a 1 m² errand.

    >>> from shapely.geometry import box
    >>> shares = without_slivers({"a": box(0, 0, 100, 10), "b": box(100, 0, 101, 10)})
    >>> sorted(shares), shares["a"].area
    (['a'], 1010.0)
    """
    total = sum(p.area for p in pieces.values())
    if total <= 0 or len(pieces) < 2:
        return pieces
    largest = max(pieces, key=lambda name: pieces[name].area)
    kept = {n: p for n, p in pieces.items() if n == largest or p.area >= SLIVER_SHARE * total}
    for name, piece in pieces.items():
        if name not in kept:
            kept[largest] = merged_piece(kept[largest], piece)
    return kept


def merged_piece(a: Piece, b: Piece) -> Piece:
    """``a`` and ``b`` as one piece, without the zero-width holes and slivers a union of
    two touching pieces leaves along their shared edge.

    >>> from shapely.geometry import box
    >>> merged_piece(box(0, 0, 10, 10), box(10, 0, 20, 10)).area
    200.0
    """
    union = a.union(b).buffer(0)
    parts = [g for g in getattr(union, "geoms", [union])
             if isinstance(g, Polygon) and g.area > SLIVER_AREA_M2]
    clean = [Polygon(p.exterior, [h for h in p.interiors if Polygon(h).area > SLIVER_AREA_M2])
             for p in parts]
    return clean[0] if len(clean) == 1 else MultiPolygon(clean)
