"""From a fleet file to the negotiation's inputs: the public task and each vehicle's spec.

Both sides of an on-board negotiation, and the ground mode, must build bit-identical
public inputs (the task digest is checked at the start, and the same seed must give
the same agreement): the survey area in one local frame chosen from the area alone,
and every vehicle's public capabilities. The private part, a vehicle's no-fly zones and
own discount factor, is read only when building that vehicle's own spec.

    >>> from fleet.config import load_fleet
    >>> from importlib.resources import files
    >>> config = load_fleet(files("fleet") / "data" / "demo_fleet.toml")
    >>> setup = survey_setup(config)
    >>> round(setup.task().dim_total / 1e4, 1)       # hectares
    31.5
    >>> specs = area_agent_specs(config, setup)
    >>> [(s.name, len(s.forbidden_zones)) for s in specs]
    [('hexa', 0), ('quad', 0), ('wing', 1)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import MultiPolygon, Polygon

from fleet.config import FleetConfig, VehicleConfig
from fleet.onboard.errors import OnboardSetupError
from missions.coverage.spacing import CameraSpacing
from missions.errors import MissionsError
from missions.files import read_area
from missions.geodesy import LocalFrame
from negotiation.area_survey import AreaAgentSpec
from negotiation.errors import NegotiationInputError
from negotiation.tasks.area import AreaGeometry, AreaSurveyTask


@dataclass(frozen=True)
class SurveySetup:
    """The public survey: the area in local metres and the frame it was projected in."""

    frame: LocalFrame
    area_m: AreaGeometry
    sweep_angle_rad: float | None

    def task(self) -> AreaSurveyTask:
        """The public task every participant divides (same bytes, same digest)."""
        try:
            return AreaSurveyTask(self.area_m, self.sweep_angle_rad)
        except NegotiationInputError as exc:
            raise OnboardSetupError(f"survey area: {exc}") from None

    def to_local(self, latitude_deg: float, longitude_deg: float) -> tuple[float, float]:
        x_east_m, y_north_m = self.frame.to_local(latitude_deg, longitude_deg)
        return float(x_east_m), float(y_north_m)


def survey_setup(config: FleetConfig) -> SurveySetup:
    """Read the survey area and project it into a frame centred on the area itself."""
    try:
        polygons = read_area(config.survey.area)
        frame = LocalFrame.for_polygons(polygons)
        shapes = [frame.polygon_to_local(p) for p in polygons]
    except MissionsError as exc:
        raise OnboardSetupError(f"survey area {config.survey.area}: {exc}") from None
    area: AreaGeometry = shapes[0] if len(shapes) == 1 else MultiPolygon(shapes)
    angle = config.survey.sweep_angle_deg
    return SurveySetup(frame, area, None if angle is None else math.radians(angle))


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


def swath_m(config: FleetConfig, vehicle: VehicleConfig) -> float:
    """The vehicle's swath: ``swath_m``, or its camera's footprint after side overlap."""
    if vehicle.swath_m is not None:
        return vehicle.swath_m
    camera = vehicle.camera
    assert camera is not None  # the config loader requires one of the two
    altitude_m = vehicle.altitude_m or config.survey.altitude_m
    spacing = CameraSpacing(camera.sensor_width_mm, camera.sensor_height_mm,
                            camera.focal_length_mm, camera.image_width_px,
                            camera.image_height_px, camera.side_overlap, camera.front_overlap)
    return spacing.resolve(altitude_m).swath_width_m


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
    ``position_m`` overrides the fleet file's ``start`` (a live position); a public
    spec without any position sits at the frame origin, which nothing public reads.
    """
    vehicle = config.vehicle(vehicle_name)
    if position_m is None:
        if vehicle.start_deg is not None:
            position_m = setup.to_local(*vehicle.start_deg)
        elif private:
            raise OnboardSetupError(
                f"vehicle {vehicle_name!r} has no start position: give start = [lat, lon] in "
                f"{config.path} or a live position")
        else:
            position_m = (0.0, 0.0)
    try:
        return AreaAgentSpec(
            name=vehicle.name,
            position_m=position_m,
            speed_m_s=vehicle.cruise_speed_m_s,
            endurance_s=vehicle.endurance_s,
            swath_m=swath_m(config, vehicle),
            discount_factor=vehicle.discount_factor if private else None,
            forbidden_zones=_zones(setup, vehicle) if private else (),
        )
    except (NegotiationInputError, MissionsError) as exc:
        raise OnboardSetupError(f"vehicle {vehicle_name!r}: {exc}") from None


def area_agent_specs(
    config: FleetConfig,
    setup: SurveySetup,
    names: Sequence[str] | None = None,
    positions_m: dict[str, tuple[float, float]] | None = None,
) -> list[AreaAgentSpec]:
    """Every named vehicle's full spec (turn order = ``names``, default the file's order):
    what the ground mode hands to :func:`negotiation.area_survey.negotiate_area`."""
    names = list(names) if names is not None else [v.name for v in config.vehicles]
    positions_m = positions_m or {}
    return [area_agent_spec(config, name, setup, private=True,
                            position_m=positions_m.get(name)) for name in names]
