"""A vehicle's fleet-file keys become its flight model and its mission's spacing and end."""

from __future__ import annotations

from pathlib import Path

from fleet.config import load_fleet
from fleet.flight_models import flight_model_for
from fleet.negotiation_inputs import load_survey, spacing_for, starts_from_config
from fleet.planning import plan_vehicle_mission
from missions.flight_model import FixedWingModel, MultirotorModel
from missions.items import MavCmd

AREA = ('{"type": "Polygon", "coordinates": [[[-3.760, 40.450], [-3.745, 40.450], '
        '[-3.745, 40.458], [-3.760, 40.458], [-3.760, 40.450]]]}')

FLEET = """\
[survey]
area = "area.geojson"
altitude_m = 50

[[vehicles]]
name = "quad"
connection = "udpout:127.0.0.1:14562"
autopilot = "px4"
cruise_speed_m_s = 8
endurance_s = 1500
swath_m = 40
overlap = 0.25
waypoint_radius_m = 5

[[vehicles]]
name = "wing"
connection = "udpout:127.0.0.1:14563"
cruise_speed_m_s = 22
endurance_s = 3000
swath_m = 80
min_turn_radius_m = 50
climb_rate_m_s = 4
approach_m = 300
"""


def _config(tmp_path: Path):
    (tmp_path / "area.geojson").write_text(AREA)
    (tmp_path / "fleet.toml").write_text(FLEET)
    return load_fleet(tmp_path / "fleet.toml")


def test_keys_become_the_model_and_the_mission(tmp_path):
    config = _config(tmp_path)
    quad, wing = config.vehicles
    quad_model, wing_model = flight_model_for(quad), flight_model_for(wing)
    assert isinstance(quad_model, MultirotorModel) and quad_model.corner_rule == "px4"
    assert (quad_model.speed_m_s, quad_model.waypoint_radius_m) == (8.0, 5.0)
    assert quad_model.acceleration_m_s2 == 3.0  # PX4's MPC_ACC_HOR, not given
    assert isinstance(wing_model, FixedWingModel)
    assert (wing_model.turn_radius_m, wing_model.climb_m_s) == (50.0, 4.0)
    assert spacing_for(quad).resolve(50.0).swath_width_m == 30.0

    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    planned = {
        v.name: plan_vehicle_mission(config, survey, v, survey.area_m, starts[v.name])
        for v in config.vehicles
    }
    assert planned["quad"].swath_width_m == 30.0
    assert planned["quad"].items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    wing_items = planned["wing"].items
    assert [i.command for i in wing_items[-2:]] == [MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND]
    assert planned["wing"].end_item_count == 2
    # The wing's time is its own model's: the climb at 4 m/s is in it.
    assert planned["wing"].estimates.climb_time_s == 50.0 / 4.0
