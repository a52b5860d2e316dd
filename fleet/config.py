"""The fleet file: a TOML file a person writes by hand, read into typed values.

Every problem is one :class:`ConfigError` naming the file, the line, the key and what
to do. Paths in the file are relative to the file's own folder.

Example fleet file::

    [survey]
    area = "field.geojson"          # GeoJSON, KML or a QGroundControl .plan
    altitude_m = 40

    [negotiation]
    mode = "ground"                  # or "onboard"
    seed = 7

    [[vehicles]]
    name = "hexa"
    connection = "udpout:127.0.0.1:14561"
    cruise_speed_m_s = 8
    endurance_s = 1500
    swath_m = 25
    start = [40.4168, -3.7038]       # lat, lon (deg): where it waits on the ground
    no_fly_zones = ["school.geojson"]
"""

from __future__ import annotations

import difflib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fleet.config_reader import ConfigError, TableReader, TomlLines
from mavlink_io.links import parse_connection_string


@dataclass(frozen=True)
class CameraConfig:
    """A camera for the survey spacing (as a ground station's camera calculator)."""

    sensor_width_mm: float
    sensor_height_mm: float
    focal_length_mm: float
    image_width_px: int
    image_height_px: int
    side_overlap: float = 0.7
    front_overlap: float = 0.8


@dataclass(frozen=True)
class VehicleConfig:
    name: str
    connection: str
    cruise_speed_m_s: float
    endurance_s: float
    swath_m: float | None = None
    camera: CameraConfig | None = None
    system_id: int | None = None
    autopilot: str = "ardupilot"
    altitude_m: float | None = None
    min_turn_radius_m: float = 0.0
    turnaround_m: float = 0.0
    no_fly_zones: tuple[Path, ...] = ()
    discount_factor: float | None = None
    start_deg: tuple[float, float] | None = None
    max_items: int | None = None
    companion_connection: str | None = None
    # The flight model (missions.flight_model); None = the autopilot's stock value.
    acceleration_m_s2: float | None = None
    waypoint_radius_m: float | None = None
    climb_rate_m_s: float | None = None
    descent_rate_m_s: float | None = None
    # Side overlap of a swath_m vehicle (a camera has its own side_overlap).
    overlap: float = 0.0
    # How this vehicle's mission ends; None = [survey] end, or "land" for a fixed wing.
    end: str | None = None
    approach_m: float | None = None
    land_start: bool = False

    @property
    def fixed_wing(self) -> bool:
        return self.min_turn_radius_m > 0.0


@dataclass(frozen=True)
class SurveyConfig:
    area: Path
    altitude_m: float = 40.0
    sweep_angle_deg: float | None = None
    end: str = "rtl"
    end_given: bool = False


@dataclass(frozen=True)
class NegotiationConfig:
    mode: str = "ground"
    seed: int = 0
    max_steps: int = 400
    agent_timeout_s: float = 10.0


@dataclass(frozen=True)
class FleetConfig:
    path: Path
    survey: SurveyConfig
    vehicles: tuple[VehicleConfig, ...]
    negotiation: NegotiationConfig = field(default_factory=NegotiationConfig)
    signing_key_file: Path | None = None
    output_folder: Path = Path("runs")

    def vehicle(self, name: str) -> VehicleConfig:
        for v in self.vehicles:
            if v.name == name:
                return v
        names = ", ".join(v.name for v in self.vehicles)
        raise ConfigError(f"{self.path}: no vehicle named {name!r}; the file has: {names}")

    def end_for(self, vehicle: VehicleConfig) -> str:
        """How ``vehicle``'s mission ends: its own ``end``, else the survey's ``end`` if
        the file gives one, else "rtl" for a multicopter and "land" for a fixed wing
        (ArduPlane's RTL circles over home for good)."""
        if vehicle.end is not None:
            return vehicle.end
        if self.survey.end_given or not vehicle.fixed_wing:
            return self.survey.end
        return "land"

    def signing_key(self) -> bytes | None:
        """The 32-byte signing key, read from the key file (raw bytes or 64 hex digits)."""
        if self.signing_key_file is None:
            return None
        return read_signing_key(self.signing_key_file)


def read_signing_key(path: Path) -> bytes:
    """A MAVLink signing key from a file holding 32 raw bytes or 64 hex digits."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the signing key file ({exc.strerror})") from None
    text = data.strip()
    if len(text) == 64 and re.fullmatch(rb"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text.decode())
    if len(data) == 32:
        return data
    raise ConfigError(
        f"{path}: a signing key file must hold 32 raw bytes or 64 hex digits, "
        f"found {len(data)} bytes; make one with: python -c \"import secrets; "
        f"print(secrets.token_hex(32))\" > {path.name}"
    )


_TOP_LEVEL = ("survey", "negotiation", "signing", "output", "vehicles")
_ENDS = ("rtl", "land", "loiter")


def load_fleet(path: str | Path) -> FleetConfig:
    """Read and validate a fleet file.

    Raises :class:`ConfigError` (one line: file, line, key, what to do) on any problem.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: fleet file not found; pass the path of a fleet TOML "
                          f"file (see 'fleet --help')") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the fleet file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    lines = TomlLines(text)
    top = TableReader(path, lines, "", 0, data, "fleet file")
    for key in data:
        if key not in _TOP_LEVEL:
            close = difflib.get_close_matches(key, _TOP_LEVEL, n=1)
            hint = f"; did you mean [{close[0]}]?" if close else ""
            raise top.fail(key, f"unknown section{hint}")

    survey = _survey(_table(path, lines, data, "survey", required=True))
    negotiation = _negotiation(_table(path, lines, data, "negotiation"))
    signing = _table(path, lines, data, "signing")
    key_file = signing.file("key_file", required=bool(signing.data))
    signing.check_unknown()
    output = _table(path, lines, data, "output")
    folder_raw = output.string("folder", default="runs")
    output.check_unknown()
    folder = Path(folder_raw).expanduser()
    if not folder.is_absolute():
        folder = path.parent / folder

    raw_vehicles = data.get("vehicles")
    if not isinstance(raw_vehicles, list) or not raw_vehicles:
        raise top.fail(None, "needs at least one [[vehicles]] table (two or more to negotiate)")
    vehicles = tuple(
        _vehicle(TableReader(path, lines, "vehicles", i, v if isinstance(v, dict) else {},
                         f"vehicles[{i}]"))
        for i, v in enumerate(raw_vehicles)
    )
    _check_unique(path, lines, vehicles)
    config = FleetConfig(path=path, survey=survey, vehicles=vehicles, negotiation=negotiation,
                         signing_key_file=key_file, output_folder=folder)
    if key_file is not None:
        config.signing_key()  # a broken key file is a config error now, not a link error later
    return config


def _table(path: Path, lines: TomlLines, data: dict[str, Any], name: str,
           required: bool = False) -> TableReader:
    value = data.get(name)
    if value is None:
        if required:
            raise ConfigError(f"{path}: missing section [{name}]")
        value = {}
    if not isinstance(value, dict):
        raise ConfigError(f"{path}:{lines.line('', 0, name) or '?'}: {name} must be a "
                          f"[{name}] table")
    return TableReader(path, lines, name, 0, value, name)


def _survey(r: TableReader) -> SurveyConfig:
    area = r.file("area", required=True)
    assert area is not None
    s = SurveyConfig(
        area=area,
        altitude_m=r.number("altitude_m", default=40.0, minimum=1.0, maximum=10_000.0),
        sweep_angle_deg=r.number("sweep_angle_deg", minimum=-360.0, maximum=360.0),
        end=r.string("end", default="rtl", choices=_ENDS) or "rtl",
        end_given="end" in r.data,
    )
    r.check_unknown()
    return s


def _negotiation(r: TableReader) -> NegotiationConfig:
    n = NegotiationConfig(
        mode=r.string("mode", default="ground", choices=("ground", "onboard")),
        seed=r.integer("seed", default=0, minimum=0),
        max_steps=r.integer("max_steps", default=400, minimum=2, maximum=1_000_000),
        agent_timeout_s=r.number("agent_timeout_s", default=10.0, minimum=0.0,
                                 exclusive_minimum=True),
    )
    r.check_unknown()
    return n


def _camera(r: TableReader) -> CameraConfig:
    c = CameraConfig(
        sensor_width_mm=r.number("sensor_width_mm", required=True, minimum=0, exclusive_minimum=True),
        sensor_height_mm=r.number("sensor_height_mm", required=True, minimum=0,
                                  exclusive_minimum=True),
        focal_length_mm=r.number("focal_length_mm", required=True, minimum=0, exclusive_minimum=True),
        image_width_px=r.integer("image_width_px", required=True, minimum=1),
        image_height_px=r.integer("image_height_px", required=True, minimum=1),
        side_overlap=r.number("side_overlap", default=0.7, minimum=0.0, maximum=0.95),
        front_overlap=r.number("front_overlap", default=0.8, minimum=0.0, maximum=0.95),
    )
    r.check_unknown()
    return c


def _vehicle(r: TableReader) -> VehicleConfig:
    name = r.string("name", required=True)
    assert name is not None
    r.label = f"vehicles[{r.index}] ({name})"
    camera_raw = r.raw("camera", False)
    camera = None
    if camera_raw is not None:
        if not isinstance(camera_raw, dict):
            raise r.fail("camera", "must be a table [vehicles.camera]")
        camera = _camera(TableReader(r.path, r.lines, "vehicles.camera", r.index, camera_raw,
                                 f"{r.label}.camera"))
    swath = r.number("swath_m", minimum=0.0, exclusive_minimum=True)
    if (swath is None) == (camera is None):
        raise r.fail(None, "give exactly one of swath_m or a [vehicles.camera] table")
    zones_raw = r.raw("no_fly_zones", False) or []
    if not isinstance(zones_raw, list):
        raise r.fail("no_fly_zones", "expected a list of file paths")
    zones = tuple(r.file("no_fly_zones", value=z) for z in zones_raw)
    start_raw = r.raw("start", False)
    start = None
    if start_raw is not None:
        if (not isinstance(start_raw, list) or len(start_raw) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           for v in start_raw)):
            raise r.fail("start", f"expected [latitude_deg, longitude_deg], got {start_raw!r}")
        lat, lon = float(start_raw[0]), float(start_raw[1])
        if not -90 <= lat <= 90 or not -180 <= lon <= 180:
            raise r.fail("start", f"[{lat}, {lon}] is not a valid [latitude_deg, longitude_deg]")
        start = (lat, lon)
    connection = r.string("connection", required=True) or ""
    try:
        parse_connection_string(connection)
    except ValueError as exc:
        raise r.fail("connection", str(exc)) from None
    v = VehicleConfig(
        name=name,
        connection=connection,
        cruise_speed_m_s=r.number("cruise_speed_m_s", required=True, minimum=0,
                                  exclusive_minimum=True, maximum=150),
        endurance_s=r.number("endurance_s", required=True, minimum=0, exclusive_minimum=True),
        swath_m=swath,
        camera=camera,
        system_id=r.integer("system_id", minimum=1, maximum=254),
        autopilot=r.string("autopilot", default="ardupilot", choices=("ardupilot", "px4")),
        altitude_m=r.number("altitude_m", minimum=1.0, maximum=10_000.0),
        min_turn_radius_m=r.number("min_turn_radius_m", default=0.0, minimum=0.0),
        turnaround_m=r.number("turnaround_m", default=0.0, minimum=0.0),
        no_fly_zones=tuple(z for z in zones if z is not None),
        discount_factor=r.number("discount_factor", minimum=0.0, exclusive_minimum=True,
                                 maximum=1.0),
        start_deg=start,
        max_items=r.integer("max_items", minimum=2),
        companion_connection=r.string("companion_connection"),
        acceleration_m_s2=r.number("acceleration_m_s2", minimum=0.0, exclusive_minimum=True,
                                   maximum=50.0),
        waypoint_radius_m=r.number("waypoint_radius_m", minimum=0.0, exclusive_minimum=True,
                                   maximum=1000.0),
        climb_rate_m_s=r.number("climb_rate_m_s", minimum=0.0, exclusive_minimum=True,
                                maximum=50.0),
        descent_rate_m_s=r.number("descent_rate_m_s", minimum=0.0, exclusive_minimum=True,
                                  maximum=50.0),
        overlap=r.number("overlap", default=0.0, minimum=0.0, maximum=0.9) or 0.0,
        end=r.string("end", choices=_ENDS),
        approach_m=r.number("approach_m", minimum=0.0, exclusive_minimum=True,
                            maximum=10_000.0),
        land_start=_boolean(r, "land_start"),
    )
    if camera is not None and "overlap" in r.data:
        raise r.fail("overlap", "a [vehicles.camera] sets its own side_overlap; remove overlap "
                     "or give swath_m instead of the camera")
    if not v.fixed_wing:
        for key in ("approach_m", "land_start"):
            if key in r.data:
                raise r.fail(key, "only a fixed wing (min_turn_radius_m > 0) flies a landing "
                             "approach; remove it")
    r.check_unknown()
    return v


def _boolean(r: TableReader, key: str) -> bool:
    value = r.raw(key, False)
    if value is None:
        return False
    if not isinstance(value, bool):
        raise r.fail(key, f"expected true or false, got {value!r}")
    return value


def _check_unique(path: Path, lines: TomlLines, vehicles: tuple[VehicleConfig, ...]) -> None:
    seen_names: dict[str, int] = {}
    seen_ids: dict[int, int] = {}
    for i, v in enumerate(vehicles):
        if v.name in seen_names:
            line = lines.line("vehicles", i, "name")
            raise ConfigError(f"{path}:{line}: vehicles[{i}].name: {v.name!r} is already used by "
                              f"vehicles[{seen_names[v.name]}]; names must be unique")
        seen_names[v.name] = i
        if v.system_id is not None:
            if v.system_id in seen_ids:
                line = lines.line("vehicles", i, "system_id")
                raise ConfigError(f"{path}:{line}: vehicles[{i}].system_id: {v.system_id} is "
                                  f"already used by vehicles[{seen_ids[v.system_id]}]")
            seen_ids[v.system_id] = i
