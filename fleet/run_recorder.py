"""Domain values (survey, agreement, missions, telemetry) to the Recorder's plain values.

The recorder (:mod:`fleet.recording`) knows nothing of the other packages; this module
converts at the edge, and keeps the cost of a call small (the run's hot loop calls
:meth:`RunRecorder.telemetry` at the telemetry rate).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from shapely.geometry.base import BaseGeometry

from fleet.config import FleetConfig
from fleet.convert import lat_lon
from fleet.negotiation_inputs import Survey, altitude_for
from fleet.planning import FleetPlan
from fleet.recording import Recorder
from missions.geodesy import GeoPoint, GeoPolygon, LocalFrame
from missions.mission import SurveyMission
from negotiation.area_negotiation import AreaAgreement
from negotiation.events import (
    AgentDecision,
    AgentDropped,
    NegotiationEnded,
    NegotiationEvent,
    NegotiationStarted,
    StepSummary,
)


def _polygons(polys: Sequence[GeoPolygon]) -> list[list[tuple[float, float]]]:
    """Every ring (exteriors and holes) of ``polys``, as the recorder's map draws them."""
    return [lat_lon(r) for p in polys for r in (p.exterior, *p.holes)]


class RunRecorder:
    """The run's recording, in the run's own terms. ``recorder=None`` records nothing.

    Negotiation steps and dropped agents are stamped with the recorder's clock
    (:meth:`Recorder.elapsed_s`), which starts as the run opens its recording; the run's
    own events carry the run's ``t_s``.
    """

    def __init__(self, recorder: Recorder | None) -> None:
        self.recorder = recorder
        self.frame: LocalFrame | None = None
        # A round that ended but whose (repaired) agreement :meth:`plan` has not logged:
        # a renegotiation's. Logged with its final claims when the next round starts or
        # the run's summary is written, so every round is closed in the recording.
        self._ended: tuple[str, int, dict[str, float], dict[str, float], float] | None = None

    def _log_ended_round(self) -> None:
        rec, ended = self.recorder, self._ended
        self._ended = None
        if rec is None or ended is None:
            return
        outcome, steps, shares, predicted, t_s = ended
        rec.log_agreement(shares, predicted, {}, steps, outcome, t_s=t_s)

    def survey(self, config: FleetConfig, survey: Survey, *, mode: str | None = None,
               kind: str = "run", private_zones_of: Sequence[str] | None = None) -> None:
        """The run's header, the area, and the no-fly zones this process may know."""
        self.frame = survey.frame
        rec = self.recorder
        if rec is None:
            return
        rec.log_run_info(kind, config.path.stem, [
            {"name": v.name, "connection": v.connection, "autopilot": v.autopilot,
             "cruise_speed_m_s": v.cruise_speed_m_s, "endurance_s": v.endurance_s,
             "swath_m": survey.swath_m[v.name], "altitude_m": altitude_for(config, v)}
            for v in config.vehicles], config.negotiation.seed, mode or config.negotiation.mode)
        for poly in survey.area_geo:
            rec.log_area(lat_lon(poly.exterior), [lat_lon(h) for h in poly.holes])
        for name, zones in survey.no_fly_geo.items():
            if private_zones_of is not None and name not in private_zones_of:
                continue
            for z in zones:
                rec.log_no_fly_zone(name, lat_lon(z.exterior))

    def negotiation_observer(self, agreement_names: Sequence[str],
                             ids: dict[int, str] | None = None
                             ) -> Callable[[NegotiationEvent], None] | None:
        """An observer recording every step (agent ``k`` is ``agreement_names[k-1]``)."""
        rec = self.recorder
        if rec is None:
            return None
        names = ids or {i + 1: n for i, n in enumerate(agreement_names)}
        predicted: dict[str, float] = {}

        def observe(event: NegotiationEvent) -> None:
            if isinstance(event, AgentDecision):
                if event.predicted_share is not None:
                    predicted[names.get(event.agent_id, str(event.agent_id))] = \
                        float(event.predicted_share)
            elif isinstance(event, StepSummary):
                dim = event.dim_total or 1.0
                shares = {names.get(i, str(i)): float(s) for i, s in event.shares}
                rec.log_negotiation_step(
                    event.step, names.get(event.agent_id, str(event.agent_id)), shares,
                    dict(predicted), min(1.0, max(0.0, event.global_coverage / dim)),
                    min(1.0, max(0.0, event.overlap / dim)),
                    min(1.0, max(0.0, event.uncovered / dim)), event.action,
                    t_s=rec.elapsed_s())
            elif isinstance(event, NegotiationStarted):
                self._log_ended_round()
                rec.begin_round()
            elif isinstance(event, NegotiationEnded):
                self._ended = (event.outcome.value, event.steps,
                               {names.get(i, str(i)): float(s) for i, s in event.shares},
                               dict(predicted), rec.elapsed_s())
            elif isinstance(event, AgentDropped):
                rec.log_event(rec.elapsed_s(), "warning", f"negotiation: agent "
                              f"{names.get(event.subject, event.subject)} dropped "
                              f"({event.reason})")

        return observe

    def agreement(self, agreement: AreaAgreement, t_s: float) -> None:
        """A negotiation round's agreement, repaired (what is flown); replaces the final
        claims the observer would otherwise log for the round. A renegotiation calls it
        with the remainder's agreement."""
        rec = self.recorder
        if rec is None:
            return
        a = agreement
        self._ended = None
        rec.log_agreement(dict(a.repaired_shares), dict(a.predicted_shares),
                          dict(a.capability_shares), a.steps, a.outcome.value, t_s=t_s)

    def plan(self, config: FleetConfig, plan: FleetPlan, t_s: float) -> None:
        rec = self.recorder
        if rec is None:
            return
        self.agreement(plan.agreement, t_s)
        for name, vp in plan.vehicles.items():
            rec.log_sub_area(name, _polygons(vp.sub_area_geo), t_s=t_s)
            self._mission(name, vp.mission, vp.path_geo, t_s)

    def _mission(self, name: str, mission: SurveyMission, path_geo: Sequence[GeoPoint],
                 t_s: float) -> None:
        rec = self.recorder
        assert rec is not None
        alt = mission.altitude_m
        rec.log_mission(name, [(p.latitude_deg, p.longitude_deg, alt) for p in path_geo],
                        len(mission.items), mission.estimates.path_length_m,
                        mission.estimates.flight_time_s, t_s=t_s)

    def extended_mission(self, name: str, piece: BaseGeometry, survey: Survey,
                         mission: SurveyMission, t_s: float) -> None:
        rec = self.recorder
        if rec is None:
            return
        rec.log_sub_area(name, _polygons(survey.frame.geometry_to_geodetic(piece)), t_s=t_s)
        self._mission(name, mission, survey.frame.points_to_geodetic(mission.waypoints_m), t_s)

    def upload_progress(self, name: str, sent: int, total: int, t_s: float) -> None:
        if self.recorder is not None:
            self.recorder.log_upload_progress(name, sent, total, t_s)

    def upload_result(self, name: str, verified: bool, attempts: int, error: str | None,
                      t_s: float) -> None:
        if self.recorder is not None:
            self.recorder.log_upload_result(name, verified, attempts, error, t_s)

    def telemetry(self, name: str, t_s: float, latitude_deg: float, longitude_deg: float,
                  relative_altitude_m: float, ground_speed_m_s: float,
                  battery_percent: float | None, current_item: int | None) -> None:
        if self.recorder is not None:
            self.recorder.log_telemetry(name, t_s, latitude_deg, longitude_deg,
                                        relative_altitude_m, ground_speed_m_s, battery_percent,
                                        current_item)

    def event(self, t_s: float, level: str, text: str) -> None:
        if self.recorder is not None:
            self.recorder.log_event(t_s, level, text)

    def coverage(self, t_s: float, fraction: float) -> None:
        if self.recorder is not None:
            self.recorder.log_coverage(t_s, min(1.0, max(0.0, fraction)))

    def summary(self, values: dict) -> None:
        self._log_ended_round()
        if self.recorder is not None:
            self.recorder.log_summary(values)
