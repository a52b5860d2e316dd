"""From a fleet file to the negotiation's inputs: the public task and each vehicle's spec.

Both sides of an on-board negotiation, and the ground mode, must build bit-identical
public inputs (the task digest is checked at the start, and the same seed must give
the same agreement): the survey area in one local frame chosen from the area alone,
and every vehicle's public capabilities. This module builds them exactly as the ground
mode's :mod:`fleet.planning` does (same frame, same union of the area's polygons, same
swath, same default start), except that the private part, a vehicle's no-fly zones and
its own discount factor, is read only when building that vehicle's own spec: an agent
never even loads the other vehicles' zone files.

    >>> from fleet.config import load_fleet
    >>> from importlib.resources import files
    >>> config = load_fleet(files("fleet") / "data" / "demo_fleet.toml")
    >>> setup = survey_setup(config)
    >>> round(setup.task().dim_total / 1e4, 1)       # hectares
    31.5
    >>> wing = area_agent_spec(config, "wing", setup, private=True)
    >>> len(wing.forbidden_zones), len(area_agent_spec(config, "wing", setup,
    ...                                                private=False).forbidden_zones)
    (1, 0)
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely
from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig, VehicleConfig
from fleet.onboard.errors import OnboardSetupError
from fleet.planning import Survey, default_start, swath_for
from missions.errors import MissionsError
from missions.files import read_area
from missions.geodesy import GeoPolygon, LocalFrame
from negotiation.area_survey import AreaAgentSpec
from negotiation.errors import NegotiationInputError
from negotiation.tasks.area import AreaGeometry, AreaSurveyTask


@dataclass(frozen=True)
class SurveySetup:
    """The public survey: the area in local metres and the frame it was projected in."""

    frame: LocalFrame
    area_geo: tuple[GeoPolygon, ...]
    area_m: AreaGeometry

    def task(self) -> AreaSurveyTask:
        """The public task every participant divides (same bytes, same digest); its strips
        run across the area's long axis, as :func:`negotiate_area` chooses by default."""
        try:
            return AreaSurveyTask(self.area_m)
        except NegotiationInputError as exc:
            raise OnboardSetupError(f"survey area: {exc}") from None

    def to_local(self, latitude_deg: float, longitude_deg: float) -> tuple[float, float]:
        x_east_m, y_north_m = self.frame.to_local(latitude_deg, longitude_deg)
        return float(x_east_m), float(y_north_m)

    def public_survey(self) -> Survey:
        """The same as :class:`fleet.planning.Survey`, without anybody's no-fly zones."""
        return Survey(self.frame, self.area_geo, self.area_m, {}, {})


def survey_setup(config: FleetConfig) -> SurveySetup:
    """Read the survey area and project it into a frame centred on the area itself
    (:func:`fleet.planning.load_survey`'s frame and union, without the zones)."""
    try:
        polygons = tuple(read_area(config.survey.area))
        frame = LocalFrame.for_polygons(list(polygons))
        merged = shapely.union_all([frame.polygon_to_local(p) for p in polygons])
    except MissionsError as exc:
        raise OnboardSetupError(f"survey area {config.survey.area}: {exc}") from None
    if not isinstance(merged, Polygon | MultiPolygon) or merged.is_empty:
        raise OnboardSetupError(f"survey area {config.survey.area} has no surface; check the "
                                "area file")
    return SurveySetup(frame, polygons, merged)


def vehicle_system_ids(config: FleetConfig) -> dict[str, int]:
    """Each vehicle's MAVLink system id: its ``system_id``, else its 1-based place in the file.

    >>> from fleet.config import load_fleet
    >>> from importlib.resources import files
    >>> vehicle_system_ids(load_fleet(files("fleet") / "data" / "demo_fleet.toml"))
    {'hexa': 1, 'quad': 2, 'wing': 3}
    """
    ids = {v.name: v.system_id if v.system_id is not None else index + 1
           for index, v in enumerate(config.vehicles)}
    seen: dict[int, str] = {}
    for name, system_id in ids.items():
        if system_id in seen:
            raise OnboardSetupError(
                f"{config.path}: vehicles {seen[system_id]!r} and {name!r} would both be "
                f"system {system_id}; give every vehicle an explicit, distinct system_id")
        seen[system_id] = name
    return ids


def _zones(setup: SurveySetup, vehicle: VehicleConfig) -> tuple[Polygon, ...]:
    zones: list[Polygon] = []
    for path in vehicle.no_fly_zones:
        try:
            zones.extend(setup.frame.polygon_to_local(p) for p in read_area(path))
        except MissionsError as exc:
            raise OnboardSetupError(f"no-fly zone of {vehicle.name!r} ({path}): {exc}") from None
    return tuple(zones)


def area_agent_spec(
    config: FleetConfig,
    vehicle_name: str,
    setup: SurveySetup,
    *,
    private: bool,
    position_m: tuple[float, float] | None = None,
) -> AreaAgentSpec:
    """One vehicle's :class:`AreaAgentSpec`.

    ``private=True`` reads its no-fly zone files and takes its own discount factor (what
    only the vehicle itself should know); ``private=False`` gives its public side only
    (capabilities), enough for the team's capability-derived discount factors.
    ``position_m`` overrides the fleet file's ``start`` (a live position); without
    either, the vehicle waits where :func:`fleet.planning.default_start` puts it.
    """
    vehicle = config.vehicle(vehicle_name)
    if position_m is None:
        if vehicle.start_deg is not None:
            position_m = setup.to_local(*vehicle.start_deg)
        else:
            index = [v.name for v in config.vehicles].index(vehicle.name)
            start = default_start(config, setup.public_survey(), index)
            position_m = setup.to_local(start.latitude_deg, start.longitude_deg)
    try:
        return AreaAgentSpec(
            name=vehicle.name,
            position_m=position_m,
            speed_m_s=vehicle.cruise_speed_m_s,
            endurance_s=vehicle.endurance_s,
            swath_m=swath_for(config, vehicle),
            discount_factor=vehicle.discount_factor if private else None,
            forbidden_zones=_zones(setup, vehicle) if private else (),
        )
    except (NegotiationInputError, MissionsError) as exc:
        raise OnboardSetupError(f"vehicle {vehicle_name!r}: {exc}") from None
