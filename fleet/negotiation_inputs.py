"""From a fleet file to the negotiation's inputs, for every mode: the one path.

The ground mode (:mod:`fleet.planning`), both sides of an on-board negotiation
(:mod:`fleet.onboard`) and a takeover (:mod:`fleet.takeover`) read the same things here,
each computed once:

- the public survey (:func:`load_survey`): the area in one local frame chosen from the
  area alone (so every participant builds bit-identical public inputs: the task digest
  is checked at a session's start and the same seed must give the same agreement), and
  every vehicle's swath;
- one vehicle's private no-fly zones, read only for the vehicles named in ``zones_of``
  (an on-board agent reads its own, never the other vehicles' zone files;
  :meth:`Survey.with_zones_of` adds them to a public survey once);
- its agent spec (:func:`agent_spec`): its public capabilities, and with ``private``
  its zones and its own discount factor.

    >>> from fleet.config import load_fleet
    >>> from importlib.resources import files
    >>> config = load_fleet(files("fleet") / "data" / "demo_fleet.toml")
    >>> public = load_survey(config, zones_of=())
    >>> round(public.task().dim_total / 1e4, 1)       # hectares
    31.5
    >>> sorted(public.swath_m), public.no_fly_m       # every swath, nobody's zones
    (['hexa', 'quad', 'wing'], {})
    >>> own = public.with_zones_of(config, ["wing"])
    >>> len(agent_spec(config, own, "wing").forbidden_zones)
    1
    >>> agent_spec(config, own, "wing", private=False).forbidden_zones
    ()
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TypeAlias

import shapely
from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig, VehicleConfig
from missions.coverage import CameraSpacing, SwathSpacing
from missions.files import read_area
from missions.geodesy import GeoPoint, GeoPolygon, LocalFrame
from negotiation.area_negotiation import AreaAgentSpec
from negotiation.tasks.area import AreaSurveyTask

AreaGeometry: TypeAlias = Polygon | MultiPolygon


class SurveyInputError(ValueError):
    """The fleet file's area or a vehicle's zones cannot be negotiated over (an area with
    no surface, a no-fly zone covering the whole area)."""


@dataclass(frozen=True)
class Survey:
    """The survey area in one local frame, every vehicle's swath (public), and the private
    no-fly zones of the vehicles that were read (all of them at the ground station, only
    its own on board)."""

    frame: LocalFrame
    area_geo: tuple[GeoPolygon, ...]
    area_m: AreaGeometry
    no_fly_geo: dict[str, tuple[GeoPolygon, ...]]
    no_fly_m: dict[str, tuple[AreaGeometry, ...]]
    swath_m: dict[str, float]

    def task(self) -> AreaSurveyTask:
        """The public task every participant divides (same bytes, same digest); its strips
        run across the area's long axis, as :func:`negotiate_area` chooses by default."""
        return AreaSurveyTask(self.area_m)

    def to_local(self, latitude_deg: float, longitude_deg: float) -> tuple[float, float]:
        """A geodetic point in this survey's frame (east, north metres)."""
        x_east_m, y_north_m = self.frame.to_local(latitude_deg, longitude_deg)
        return float(x_east_m), float(y_north_m)

    def with_zones_of(self, config: FleetConfig, names: Iterable[str]) -> Survey:
        """This survey with the named vehicles' no-fly zones read as well."""
        geo, metres = dict(self.no_fly_geo), dict(self.no_fly_m)
        for name in names:
            geo[name], metres[name] = _zones(config.vehicle(name), self.frame, self.area_m)
        return replace(self, no_fly_geo=geo, no_fly_m=metres)


def load_survey(config: FleetConfig, *, zones_of: Iterable[str] | None = None) -> Survey:
    """The survey area, every vehicle's swath, and the no-fly zones of the vehicles in
    ``zones_of`` (``None``: every vehicle, as the ground station plans)."""
    area_geo = tuple(read_area(config.survey.area))
    frame = LocalFrame.for_polygons(list(area_geo))
    area_m = shapely.union_all([frame.polygon_to_local(p) for p in area_geo])
    if not isinstance(area_m, Polygon | MultiPolygon) or area_m.is_empty:
        raise SurveyInputError(f"survey area {config.survey.area} has no surface; check the "
                               "area file")
    swaths = {v.name: swath_for(config, v) for v in config.vehicles}
    public = Survey(frame, area_geo, area_m, {}, {}, swaths)
    names = [v.name for v in config.vehicles] if zones_of is None else list(zones_of)
    return public.with_zones_of(config, names)


def _zones(vehicle: VehicleConfig, frame: LocalFrame, area_m: AreaGeometry
           ) -> tuple[tuple[GeoPolygon, ...], tuple[AreaGeometry, ...]]:
    """One vehicle's no-fly zones, geodetic and in ``frame``; none may cover the area."""
    geo: list[GeoPolygon] = []
    metres: list[AreaGeometry] = []
    for path in vehicle.no_fly_zones:
        for polygon in read_area(path):
            zone = frame.polygon_to_local(polygon)
            if zone.covers(area_m):
                raise SurveyInputError(
                    f"{path}: vehicle {vehicle.name!r}'s no-fly zone covers the whole survey "
                    "area; it could fly nothing: remove the vehicle or fix the zone")
            geo.append(polygon)
            metres.append(zone)
    return tuple(geo), tuple(metres)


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
    """The vehicle's survey altitude (m): its own, else the survey's."""
    return vehicle.altitude_m if vehicle.altitude_m is not None else config.survey.altitude_m


def swath_for(config: FleetConfig, vehicle: VehicleConfig) -> float:
    """The vehicle's swath (m) at its altitude; read it from :attr:`Survey.swath_m`."""
    return spacing_for(vehicle).resolve(altitude_for(config, vehicle)).swath_width_m


def default_start(config: FleetConfig, survey: Survey, index: int) -> GeoPoint:
    """Where a vehicle with no ``start`` waits: spread along the area's bounding box."""
    minx, miny, maxx, maxy = survey.area_m.bounds
    corners = [(minx, miny), (maxx, miny), (maxx, maxy), (minx, maxy)]
    x, y = corners[index % 4]
    return survey.frame.point_to_geodetic(x, y)


def starts_from_config(config: FleetConfig, survey: Survey) -> dict[str, GeoPoint]:
    """Every vehicle's start: the fleet file's ``start``, else :func:`default_start`."""
    return {
        v.name: (GeoPoint(*v.start_deg) if v.start_deg is not None
                 else default_start(config, survey, i))
        for i, v in enumerate(config.vehicles)
    }


def agent_spec(config: FleetConfig, survey: Survey, vehicle_name: str, *,
               position_m: tuple[float, float] | None = None,
               private: bool = True) -> AreaAgentSpec:
    """One vehicle's :class:`AreaAgentSpec`.

    ``private=True`` takes its no-fly zones (they must have been read: ``zones_of``) and
    its own discount factor, what only the vehicle itself should know; ``private=False``
    gives its public side only (capabilities), enough for the team's capability-derived
    discount factors. ``position_m`` overrides the fleet file's ``start`` (a live
    position); without either, the vehicle waits where :func:`default_start` puts it.
    """
    vehicle = config.vehicle(vehicle_name)
    if position_m is None:
        start = starts_from_config(config, survey)[vehicle.name]
        position_m = survey.to_local(start.latitude_deg, start.longitude_deg)
    if private and vehicle.name not in survey.no_fly_m:
        raise SurveyInputError(f"vehicle {vehicle.name!r}'s no-fly zones were not read; "
                               "load the survey with zones_of naming it")
    return AreaAgentSpec(
        name=vehicle.name,
        position_m=position_m,
        speed_m_s=vehicle.cruise_speed_m_s,
        endurance_s=vehicle.endurance_s,
        swath_m=survey.swath_m[vehicle.name],
        discount_factor=vehicle.discount_factor if private else None,
        forbidden_zones=survey.no_fly_m[vehicle.name] if private else (),
    )


def agent_specs(config: FleetConfig, survey: Survey, starts: Mapping[str, GeoPoint],
                names: Sequence[str] | None = None) -> list[AreaAgentSpec]:
    """One private agent spec per vehicle at ``starts`` (fleet-file order, optionally a
    subset), as the ground station builds them."""
    return [agent_spec(config, survey, v.name,
                       position_m=survey.to_local(starts[v.name].latitude_deg,
                                                  starts[v.name].longitude_deg))
            for v in config.vehicles if names is None or v.name in names]
