"""The one path from a fleet file to the negotiation's inputs (fleet/negotiation_inputs.py):
what each mode reads, and the errors a person gets."""

from __future__ import annotations

import pytest
from fleet_files import FIELD_M, polygon_geojson, write_fleet

from fleet.config import load_fleet
from fleet.error_codes import exit_code_for
from fleet.exit_codes import ExitCode
from fleet.negotiation_inputs import (
    SurveyInputError,
    agent_spec,
    agent_specs,
    load_survey,
    starts_from_config,
    swath_for,
)
from missions.errors import MissionsError


def test_the_public_survey_reads_no_zone_file_and_an_agent_reads_only_its_own(tmp_path):
    config = load_fleet(write_fleet(tmp_path))  # the last vehicle ("wing") has a zone
    (tmp_path / "nofly.geojson").unlink()  # a station whose copy leaves the zones out
    public = load_survey(config, zones_of=())
    assert public.no_fly_m == {} and public.no_fly_geo == {}
    hexa = public.with_zones_of(config, ["hexa"])  # a vehicle with no zones of its own
    assert hexa.no_fly_m == {"hexa": ()}
    with pytest.raises(MissionsError, match="nofly.geojson"):
        public.with_zones_of(config, ["wing"])
    with pytest.raises(MissionsError, match="nofly.geojson"):
        load_survey(config)  # the ground station reads every vehicle's zones


def test_the_swath_is_computed_once_per_vehicle_and_specs_carry_it(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    survey = load_survey(config)
    assert survey.swath_m == {v.name: swath_for(config, v) for v in config.vehicles}
    assert survey.swath_m == {"hexa": 25.0, "quad": 30.0, "wing": 40.0}
    specs = agent_specs(config, survey, starts_from_config(config, survey))
    assert [s.swath_m for s in specs] == [25.0, 30.0, 40.0]
    assert [len(s.forbidden_zones) for s in specs] == [0, 0, 1]
    # The on-board agent's own spec, built from the public survey plus its zones, is the
    # ground station's spec for it.
    own = agent_spec(config, load_survey(config, zones_of=["wing"]), "wing")
    assert own.position_m == specs[2].position_m
    assert own.forbidden_zones[0].equals_exact(specs[2].forbidden_zones[0], 0.0)


def test_a_private_spec_needs_its_zones_read(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    public = load_survey(config, zones_of=())
    with pytest.raises(SurveyInputError, match="'wing'.s no-fly zones were not read"):
        agent_spec(config, public, "wing")
    assert agent_spec(config, public, "wing", private=False).forbidden_zones == ()


def test_a_zone_covering_the_whole_area_is_a_configuration_error(tmp_path):
    config = load_fleet(write_fleet(tmp_path))
    grown = [(x * 3 - 320, y * 3 - 220) for x, y in FIELD_M]  # the field, three times over
    (tmp_path / "nofly.geojson").write_text(polygon_geojson(grown))
    with pytest.raises(SurveyInputError,
                       match=r"nofly.geojson: vehicle 'wing'.s no-fly zone covers the whole") \
            as error:
        load_survey(config)
    assert exit_code_for(error.value) is ExitCode.CONFIG
    assert load_survey(config, zones_of=["hexa"]).no_fly_m == {"hexa": ()}
