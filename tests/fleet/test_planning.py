"""Planning a fleet without vehicles: the partition, and no-fly zones kept by the paths."""

from __future__ import annotations

from dataclasses import replace

import pytest
import shapely
from fleet_files import latlon, write_fleet
from shapely.geometry import LineString

from fleet.config import load_fleet
from fleet.planning import (
    PlanningError,
    load_survey,
    negotiate_ground,
    plan_missions,
    starts_from_config,
)
from missions.geodesy import GeoPoint


def plan(config):
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    return survey, plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)


def test_partition_is_exact_and_every_path_avoids_its_own_zone(tmp_path):
    config = load_fleet(write_fleet(tmp_path, vehicles=4))
    survey, fleet_plan = plan(config)
    union = shapely.union_all([vp.sub_area_m for vp in fleet_plan.vehicles.values()])
    assert abs(union.area - survey.area_m.area) <= 1e-6 * survey.area_m.area
    for name, vp in fleet_plan.vehicles.items():
        path = LineString(vp.mission.waypoints_m)
        assert all(path.intersection(z).length == 0 for z in survey.no_fly_m[name])
        assert vp.mission.estimates.covered_fraction > 0.99


def test_turnaround_legs_never_enter_the_vehicles_own_zone(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    owner = config.vehicles[-1].name
    config = replace(config, vehicles=tuple(
        replace(v, turnaround_m=25.0) if v.name == owner else v for v in config.vehicles))
    survey, fleet_plan = plan(config)
    path = LineString(fleet_plan.vehicles[owner].mission.waypoints_m)
    assert path.intersection(survey.no_fly_m[owner][0]).length == 0


def test_a_start_inside_the_own_zone_is_a_clear_planning_error(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    owner = config.vehicles[-1].name
    inside = tuple(latlon(265, 55))
    config = replace(config, vehicles=tuple(
        replace(v, start_deg=inside) if v.name == owner else v for v in config.vehicles))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    assert starts[owner] == GeoPoint(*inside)
    with pytest.raises(PlanningError, match="inside its own no-fly zone"):
        plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)
