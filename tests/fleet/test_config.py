"""The fleet file: valid files load; every mistake is one line naming file, line and key."""

from pathlib import Path

import pytest

from fleet.config import ConfigError, load_fleet

AREA = '{"type": "Polygon", "coordinates": [[[-3.70, 40.41], [-3.69, 40.41], [-3.69, 40.42], [-3.70, 40.41]]]}'

GOOD = """\
[survey]
area = "area.geojson"
altitude_m = 50

[negotiation]
mode = "onboard"
seed = 3

[[vehicles]]
name = "hexa"
connection = "udpout:127.0.0.1:14561"
cruise_speed_m_s = 8
endurance_s = 1500
swath_m = 25
start = [40.41, -3.70]
no_fly_zones = ["nfz.geojson"]

[[vehicles]]
name = "quad"
connection = "udpout:127.0.0.1:14562"
cruise_speed_m_s = 12
endurance_s = 900

[vehicles.camera]
sensor_width_mm = 13.2
sensor_height_mm = 8.8
focal_length_mm = 8.8
image_width_px = 5472
image_height_px = 3648
"""


def write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "area.geojson").write_text(AREA)
    (tmp_path / "nfz.geojson").write_text(AREA)
    p = tmp_path / "fleet.toml"
    p.write_text(text)
    return p


def test_good_file_loads(tmp_path):
    cfg = load_fleet(write(tmp_path, GOOD))
    assert cfg.negotiation.mode == "onboard" and cfg.negotiation.seed == 3
    assert [v.name for v in cfg.vehicles] == ["hexa", "quad"]
    assert cfg.vehicles[0].no_fly_zones == (tmp_path / "nfz.geojson",)
    assert cfg.vehicles[0].start_deg == (40.41, -3.70)
    assert cfg.vehicles[1].camera is not None and cfg.vehicles[1].camera.image_width_px == 5472
    assert cfg.survey.area == tmp_path / "area.geojson"


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("cruise_speed_m_s = 8", "crusie_speed_m_s = 8", r"fleet.toml:12: vehicles\[0\] \(hexa\)\.crusie_speed_m_s: unknown key; did you mean 'cruise_speed_m_s'"),
        ("cruise_speed_m_s = 8", "cruise_speed_m_s = -8", r"fleet.toml:12: .*cruise_speed_m_s: must be > 0"),
        ('"nfz.geojson"', '"missing.geojson"', r"fleet.toml:16: .*no_fly_zones: file not found"),
        ('mode = "onboard"', 'mode = "aboard"', r"fleet.toml:6: negotiation.mode: must be one of"),
        ("image_width_px = 5472", "image_width_px = 5472.5", r"fleet.toml:28: .*camera.image_width_px: expected a whole number"),
        ("swath_m = 25", "", r"give exactly one of swath_m or a \[vehicles.camera\]"),
        ('name = "quad"', 'name = "hexa"', r"'hexa' is already used"),
        ("start = [40.41, -3.70]", "start = [-3.70, 400.41]", r"fleet.toml:15: .*start: .* is not a valid"),
        ("[negotiation]", "[negociation]", r"unknown section; did you mean \[negotiation\]"),
        ("altitude_m = 50", "altitude_m = 50\naltitude_m = 60", r"not valid TOML"),
    ],
)
def test_mistakes_are_one_clear_line(tmp_path, old, new, expected):
    assert old in GOOD
    with pytest.raises(ConfigError, match=expected) as info:
        load_fleet(write(tmp_path, GOOD.replace(old, new, 1)))
    assert "\n" not in str(info.value)


def test_missing_fleet_file(tmp_path):
    with pytest.raises(ConfigError, match="fleet file not found"):
        load_fleet(tmp_path / "nope.toml")


def test_signing_key_file(tmp_path):
    (tmp_path / "k.hex").write_text("ab" * 32 + "\n")
    cfg = load_fleet(write(tmp_path, GOOD + '\n[signing]\nkey_file = "k.hex"\n'))
    assert cfg.signing_key() == bytes([0xAB]) * 32
    (tmp_path / "k.hex").write_text("abc")
    with pytest.raises(ConfigError, match="32 raw bytes or 64 hex digits"):
        load_fleet(write(tmp_path, GOOD + '\n[signing]\nkey_file = "k.hex"\n'))


FLIGHT_KEYS = """\
[survey]
area = "area.geojson"

[[vehicles]]
name = "hexa"
connection = "udpout:127.0.0.1:14561"
cruise_speed_m_s = 8
endurance_s = 1500
swath_m = 40
overlap = 0.2
acceleration_m_s2 = 3.5
waypoint_radius_m = 4
climb_rate_m_s = 2
descent_rate_m_s = 1

[[vehicles]]
name = "wing"
connection = "udpout:127.0.0.1:14563"
cruise_speed_m_s = 22
endurance_s = 3000
swath_m = 60
min_turn_radius_m = 50
turnaround_m = 120
approach_m = 350
land_start = true
"""


def test_flight_model_keys_load_and_ends_default_per_airframe(tmp_path):
    cfg = load_fleet(write(tmp_path, FLIGHT_KEYS))
    hexa, wing = cfg.vehicles
    assert (hexa.overlap, hexa.acceleration_m_s2, hexa.waypoint_radius_m) == (0.2, 3.5, 4.0)
    assert (hexa.climb_rate_m_s, hexa.descent_rate_m_s) == (2.0, 1.0)
    assert (wing.approach_m, wing.land_start, wing.turnaround_m) == (350.0, True, 120.0)
    # No end in the file: a multicopter returns, a fixed wing lands (its RTL never ends).
    assert cfg.end_for(hexa) == "rtl" and cfg.end_for(wing) == "land"
    given = load_fleet(write(tmp_path, FLIGHT_KEYS.replace(
        'area = "area.geojson"', 'area = "area.geojson"\nend = "loiter"')))
    assert given.end_for(given.vehicles[1]) == "loiter"
    own = load_fleet(write(tmp_path, FLIGHT_KEYS.replace("land_start = true", 'end = "rtl"')))
    assert own.end_for(own.vehicles[1]) == "rtl"


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("overlap = 0.2", "overlap = 0.95", r"fleet.toml:10: vehicles\[0\] \(hexa\)\.overlap: must be <= 0.9"),
        ("overlap = 0.2", "overlpa = 0.2", r"overlpa: unknown key; did you mean 'overlap'"),
        ("acceleration_m_s2 = 3.5", "acceleration_m_s2 = 0", r"acceleration_m_s2: must be > 0"),
        ("waypoint_radius_m = 4", "waypoint_radius = 4", r"did you mean 'waypoint_radius_m'"),
        ("land_start = true", 'land_start = "yes"', r"fleet.toml:25: .*land_start: expected true or false"),
        ("land_start = true", 'end = "hover"', r"end: must be one of"),
        ("descent_rate_m_s = 1", "descent_rate_m_s = 1\napproach_m = 300",
         r"approach_m: only a fixed wing"),
    ],
)
def test_flight_model_key_mistakes_are_one_clear_line(tmp_path, old, new, expected):
    assert old in FLIGHT_KEYS
    with pytest.raises(ConfigError, match=expected) as info:
        load_fleet(write(tmp_path, FLIGHT_KEYS.replace(old, new, 1)))
    assert "\n" not in str(info.value)
