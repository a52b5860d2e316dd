"""From a fleet file to one mission per vehicle: survey area, negotiation, lawnmowers.

The composition of the three domain packages, without touching a vehicle:

1. :func:`load_survey` reads the survey area and every vehicle's private no-fly zones
   and chooses one local metric frame for all of them;
2. :func:`negotiate_ground` runs the negotiation with every agent in this process
   (on-board negotiation lives in :mod:`fleet.onboard` and yields the same agreement);
3. :func:`plan_missions` turns each agreed sub-area into a lawnmower mission in
   geodetic coordinates;
4. :func:`write_plan_files` writes each vehicle's ``.plan`` and ``.waypoints`` and the
   partition as GeoJSON, each file atomically.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from fleet.config import FleetConfig, VehicleConfig
from fleet.flight_models import flight_model_for
from missions.coverage.build import MissionEnd
from missions.coverage.errors import SwathWiderThanAreaError
from missions.coverage.geometry import polygons_of
from missions.coverage.pipeline import narrowest_width_m, plan_survey
from missions.coverage.spacing import CameraSpacing, SwathSpacing
from missions.files import (
    VehicleShapes,
    read_area,
    write_geojson,
    write_qgc_plan,
    write_waypoints,
)
from missions.geodesy import GeoPoint, GeoPolygon, LocalFrame
from missions.mission import SurveyMission
from negotiation.area_survey import AreaAgentSpec, AreaAgreement, negotiate_area
from negotiation.events import NegotiationEvent, Outcome
from negotiation.settings import NegotiationSettings
from negotiation.tasks.area import AreaSurveyTask

# QGroundControl's firmwareType / vehicleType codes (MAV_AUTOPILOT / MAV_TYPE).
_FIRMWARE_TYPE = {"ardupilot": 3, "px4": 12}
_MAV_TYPE_QUADROTOR = 2
_MAV_TYPE_FIXED_WING = 1


class PlanningError(ValueError):
    """The fleet cannot be planned (negotiation failed, a sub-area cannot be flown...)."""


@dataclass(frozen=True)
class Survey:
    """The survey area and the private no-fly zones, in one local frame."""

    frame: LocalFrame
    area_geo: tuple[GeoPolygon, ...]
    area_m: Polygon | MultiPolygon
    no_fly_geo: dict[str, tuple[GeoPolygon, ...]]
    no_fly_m: dict[str, tuple[Polygon | MultiPolygon, ...]]


@dataclass
class VehiclePlan:
    """One vehicle's part: its sub-area and its mission."""

    name: str
    start: GeoPoint
    sub_area_m: Polygon | MultiPolygon
    sub_area_geo: list[GeoPolygon]
    mission: SurveyMission
    share: float
    predicted_share: float
    capability_share: float


@dataclass
class FleetPlan:
    survey: Survey
    agreement: AreaAgreement
    vehicles: dict[str, VehiclePlan] = field(default_factory=dict)

    def makespan_s(self) -> float:
        """The planned time until the last vehicle is done (missions' own estimates)."""
        return max((p.mission.estimates.flight_time_s for p in self.vehicles.values()),
                   default=0.0)


def load_survey(config: FleetConfig) -> Survey:
    """The survey area and every vehicle's no-fly zones, in one local frame."""
    area_geo = tuple(read_area(config.survey.area))
    frame = LocalFrame.for_polygons(list(area_geo))
    area_m = _union([frame.polygon_to_local(p) for p in area_geo])
    no_fly_geo: dict[str, tuple[GeoPolygon, ...]] = {}
    no_fly_m: dict[str, tuple[Polygon | MultiPolygon, ...]] = {}
    for v in config.vehicles:
        zones = tuple(p for path in v.no_fly_zones for p in read_area(path))
        no_fly_geo[v.name] = zones
        no_fly_m[v.name] = tuple(frame.polygon_to_local(z) for z in zones)
        for path, zone in zip(v.no_fly_zones, no_fly_m[v.name], strict=False):
            if zone.covers(area_m):
                raise PlanningError(
                    f"{path}: vehicle {v.name!r}'s no-fly zone covers the whole survey area; "
                    "it could fly nothing: remove the vehicle or fix the zone")
    return Survey(frame, area_geo, area_m, no_fly_geo, no_fly_m)


def _union(parts: Sequence[BaseGeometry]) -> Polygon | MultiPolygon:
    merged = shapely.union_all(list(parts))
    if not isinstance(merged, Polygon | MultiPolygon) or merged.is_empty:
        raise PlanningError("the survey area has no surface; check the area file")
    return merged


def spacing_for(vehicle: VehicleConfig) -> SwathSpacing | CameraSpacing:
    """The vehicle's transect spacing: its swath, or its camera's footprint."""
    if vehicle.camera is not None:
        c = vehicle.camera
        return CameraSpacing(c.sensor_width_mm, c.sensor_height_mm, c.focal_length_mm,
                             c.image_width_px, c.image_height_px, c.side_overlap,
                             c.front_overlap)
    assert vehicle.swath_m is not None
    return SwathSpacing(vehicle.swath_m, overlap=vehicle.overlap)


def altitude_for(config: FleetConfig, vehicle: VehicleConfig) -> float:
    return vehicle.altitude_m if vehicle.altitude_m is not None else config.survey.altitude_m


def swath_for(config: FleetConfig, vehicle: VehicleConfig) -> float:
    return spacing_for(vehicle).resolve(altitude_for(config, vehicle)).swath_width_m


def default_start(config: FleetConfig, survey: Survey, index: int) -> GeoPoint:
    """Where a vehicle with no ``start`` waits: spread along the area's bounding box."""
    minx, miny, maxx, maxy = survey.area_m.bounds
    corners = [(minx, miny), (maxx, miny), (maxx, maxy), (minx, maxy)]
    x, y = corners[index % 4]
    return survey.frame.point_to_geodetic(x, y)


def starts_from_config(config: FleetConfig, survey: Survey) -> dict[str, GeoPoint]:
    return {
        v.name: (GeoPoint(*v.start_deg) if v.start_deg is not None
                 else default_start(config, survey, i))
        for i, v in enumerate(config.vehicles)
    }


def agent_specs(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                names: Sequence[str] | None = None) -> list[AreaAgentSpec]:
    """One negotiation agent per vehicle (in the fleet file's order, optionally a subset)."""
    chosen = [v for v in config.vehicles if names is None or v.name in names]
    specs = []
    for v in chosen:
        start = starts[v.name]
        specs.append(AreaAgentSpec(
            name=v.name,
            position_m=survey.frame.point_to_local(start),
            speed_m_s=v.cruise_speed_m_s,
            endurance_s=v.endurance_s,
            swath_m=swath_for(config, v),
            discount_factor=v.discount_factor,
            forbidden_zones=survey.no_fly_m[v.name],
        ))
    return specs


def negotiation_settings(config: FleetConfig) -> NegotiationSettings:
    return NegotiationSettings(seed=config.negotiation.seed,
                               max_steps=config.negotiation.max_steps,
                               timeout_s=config.negotiation.agent_timeout_s)


def negotiate_ground(
    config: FleetConfig,
    survey: Survey,
    starts: Mapping[str, GeoPoint],
    *,
    area_m: Polygon | MultiPolygon | None = None,
    names: Sequence[str] | None = None,
    observer: Callable[[NegotiationEvent], None] | None = None,
    silent_after_step: Mapping[str, int] | None = None,
) -> AreaAgreement:
    """Every vehicle's agent in this process (``negotiation.mode = "ground"``)."""
    specs = agent_specs(config, survey, starts, names)
    area = survey.area_m if area_m is None else area_m
    if len(specs) == 1:
        raise PlanningError("only one vehicle is left: nothing to negotiate")
    agreement = negotiate_area(area, specs, negotiation_settings(config), observer,
                               silent_after_step=silent_after_step)
    if not agreement.sub_areas:
        raise PlanningError(f"the negotiation ended {agreement.outcome.value} with no "
                            "agreement; raise negotiation.max_steps or check the vehicles")
    return agreement


def plan_missions(config: FleetConfig, survey: Survey, agreement: AreaAgreement,
                  starts: Mapping[str, GeoPoint]) -> FleetPlan:
    """A lawnmower mission for every vehicle that got a sub-area."""
    plan = FleetPlan(survey, agreement)
    for name, sub_area in agreement.sub_areas.items():
        if sub_area.is_empty or sub_area.area <= 0:
            continue
        vehicle = config.vehicle(name)
        start = starts[name]
        mission = plan_vehicle_mission(config, survey, vehicle, sub_area, start)
        plan.vehicles[name] = VehiclePlan(
            name=name, start=start, sub_area_m=sub_area,
            sub_area_geo=survey.frame.geometry_to_geodetic(sub_area), mission=mission,
            share=agreement.repaired_shares.get(name, 0.0),
            predicted_share=agreement.predicted_shares.get(name, 0.0),
            capability_share=agreement.capability_shares.get(name, 0.0),
        )
    return plan


def plan_vehicle_mission(config: FleetConfig, survey: Survey, vehicle: VehicleConfig,
                         area_m: Polygon | MultiPolygon, start: GeoPoint) -> SurveyMission:
    """One vehicle's lawnmower over ``area_m`` (local metres), starting from ``start``."""
    spacing: SwathSpacing | CameraSpacing = spacing_for(vehicle)
    altitude = altitude_for(config, vehicle)

    def plan(spacing: SwathSpacing | CameraSpacing, turnaround_m: float) -> SurveyMission:
        return plan_survey(
            area_m, spacing, survey.frame.point_to_local(start), survey.frame,
            altitude_m=altitude, speed_m_s=vehicle.cruise_speed_m_s,
            min_turn_radius_m=vehicle.min_turn_radius_m,
            sweep_angle_deg=config.survey.sweep_angle_deg, turnaround_m=turnaround_m,
            end=MissionEnd(config.end_for(vehicle)), max_items=vehicle.max_items,
            flight_model=flight_model_for(vehicle), approach_m=vehicle.approach_m,
            land_start=vehicle.land_start,
            keep_out_m=shapely.union_all(list(zones)) if zones else None,
        )

    def plan_any_width(turnaround_m: float) -> SurveyMission:
        try:
            return plan(spacing, turnaround_m)
        except SwathWiderThanAreaError:
            # A negotiated strip (or a renegotiated remainder) narrower than the sensor's
            # swath is still covered by passes spaced at its width: one pass suffices.
            resolved = spacing.resolve(altitude)
            width = max(narrowest_width_m(p) for p in polygons_of(area_m)) * 0.999
            return plan(SwathSpacing(width, trigger_distance_m=resolved.trigger_distance_m),
                        turnaround_m)

    zones = survey.no_fly_m.get(vehicle.name, ())
    try:
        mission = plan_any_width(vehicle.turnaround_m)
        if vehicle.turnaround_m > 0 and _into_zones_m(mission, zones) > 0:
            # Overshoot legs leave the sub-area and may reach the vehicle's own no-fly
            # zone (which is not a hole of its strip): turn inside instead.
            mission = plan_any_width(0.0)
    except ValueError as exc:
        raise PlanningError(f"vehicle {vehicle.name!r}: {exc}") from None
    inside = _into_zones_m(mission, zones)
    if inside > 0:
        raise PlanningError(
            f"vehicle {vehicle.name!r}: its path would fly {inside:.0f} m inside its own no-fly "
            "zone (the leg from its start to its sub-area crosses it); move its start")
    return mission


def _into_zones_m(mission: SurveyMission, zones: Sequence[BaseGeometry]) -> float:
    """Metres of the mission's waypoint path inside any of ``zones`` (0 when none)."""
    if not zones or len(mission.waypoints_m) < 2:
        return 0.0
    path = LineString(mission.waypoints_m)
    return sum(path.intersection(z).length for z in zones)


def write_plan_files(config: FleetConfig, plan: FleetPlan, folder: Path) -> list[Path]:
    """Each vehicle's ``NAME.plan`` and ``NAME.waypoints`` and ``partition.geojson``."""
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    shapes = []
    for name, vp in plan.vehicles.items():
        v = config.vehicle(name)
        items = vp.mission.items
        firmware = _FIRMWARE_TYPE[v.autopilot]
        mav_type = _MAV_TYPE_FIXED_WING if v.min_turn_radius_m > 0 else _MAV_TYPE_QUADROTOR
        plan_path = folder / f"{name}.plan"
        write_qgc_plan(plan_path, items, vp.start, capacity_items=v.max_items,
                       firmware_type=firmware, vehicle_type=mav_type,
                       cruise_speed_m_s=v.cruise_speed_m_s, hover_speed_m_s=v.cruise_speed_m_s)
        wp_path = folder / f"{name}.waypoints"
        write_waypoints(wp_path, items, vp.start, capacity_items=v.max_items)
        written += [plan_path, wp_path]
        path_geo = plan.survey.frame.points_to_geodetic(vp.mission.waypoints_m)
        shapes.append(VehicleShapes(
            vehicle=name, areas=tuple(vp.sub_area_geo), path=tuple(path_geo),
            properties={
                "share": round(vp.share, 6), "predicted_share": round(vp.predicted_share, 6),
                "capability_share": round(vp.capability_share, 6),
                "path_length_m": round(vp.mission.estimates.path_length_m, 1),
                "flight_time_s": round(vp.mission.estimates.flight_time_s, 1),
                "items": len(items),
            }))
    partition = folder / "partition.geojson"
    write_geojson(partition, shapes)
    written.append(partition)
    return written


def plan_summary(plan: FleetPlan, dropped: Sequence[str] = ()) -> dict[str, object]:
    """The plan as plain values (the CLI's ``--json`` and the recording's summary)."""
    a = plan.agreement
    return {
        "outcome": a.outcome.value,
        "steps": a.steps,
        "negotiation_wall_time_s": round(a.wall_time_s, 4),
        "G_over_dim_T": round(a.coverage_ratio, 6),
        "G_repaired_over_dim_T": round(a.global_coverage_repaired_m2 / a.dim_total_m2, 9),
        "dropped": sorted(set(a.dropped) | set(dropped)),
        "makespan_s": round(plan.makespan_s(), 1),
        "vehicles": [
            {
                "name": name,
                "share": round(vp.share, 6),
                "predicted_share": round(vp.predicted_share, 6),
                "capability_share": round(vp.capability_share, 6),
                "area_m2": round(vp.sub_area_m.area, 1),
                "items": len(vp.mission.items),
                "passes": vp.mission.estimates.passes,
                "path_length_m": round(vp.mission.estimates.path_length_m, 1),
                "flight_time_s": round(vp.mission.estimates.flight_time_s, 1),
                "covered_fraction": round(vp.mission.estimates.covered_fraction, 6),
            }
            for name, vp in plan.vehicles.items()
        ],
    }


def whole_area_agreement(survey: Survey, name: str) -> AreaAgreement:
    """The agreement when one vehicle is left: it takes the whole area (nothing to negotiate)."""
    task = AreaSurveyTask(survey.area_m)
    return AreaAgreement(
        outcome=Outcome.FAILED, steps=0, wall_time_s=0.0, messages=0, wire_bytes=0,
        names=(name,), dropped=(), claims={name: (0.0, 1.0)}, sub_areas={name: survey.area_m},
        shares={name: 1.0}, repaired_shares={name: 1.0}, predicted_shares={name: 1.0},
        capability_shares={name: 1.0}, discount_factors={name: 1.0},
        dim_total_m2=task.dim_total, global_coverage_m2=task.dim_total,
        global_coverage_repaired_m2=task.dim_total, task=task)

