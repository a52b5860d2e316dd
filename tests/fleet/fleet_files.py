"""Small fleet files for the end-to-end tests: a concave field ~300 m across near Madrid,
vehicles on free loopback ports."""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

LAT0, LON0 = 40.4500, -3.7500
_M_LAT = 111_132.0
_M_LON = 111_320.0 * math.cos(math.radians(LAT0))


def lonlat(x_m: float, y_m: float) -> list[float]:
    return [round(LON0 + x_m / _M_LON, 8), round(LAT0 + y_m / _M_LAT, 8)]


def latlon(x_m: float, y_m: float) -> list[float]:
    lon, lat = lonlat(x_m, y_m)
    return [lat, lon]


def polygon_geojson(points_m: list[tuple[float, float]]) -> str:
    ring = [lonlat(*p) for p in [*points_m, points_m[0]]]
    return json.dumps({"type": "Polygon", "coordinates": [ring]})


FIELD_M = [(0, 0), (320, 0), (320, 120), (200, 120), (200, 220), (0, 220)]
NOFLY_M = [(230, 20), (300, 20), (300, 90), (230, 90)]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_fleet(folder: Path, *, vehicles: int = 3, mode: str = "ground", signed: bool = False,
                extra_vehicle_keys: dict[int, str] | None = None) -> Path:
    """A fleet file with ``vehicles`` vehicles (the last with a private no-fly zone)."""
    (folder / "field.geojson").write_text(polygon_geojson(FIELD_M))
    (folder / "nofly.geojson").write_text(polygon_geojson(NOFLY_M))
    specs = [
        ("hexa", 6.0, 1500, 25, "ardupilot", 0.0, (-20, -20)),
        ("quad", 10.0, 1200, 30, "px4", 0.0, (340, -20)),
        ("wing", 14.0, 3000, 40, "ardupilot", 0.0, (-20, 240)),
        ("octo", 8.0, 1800, 30, "px4", 0.0, (340, 240)),
    ][:vehicles]
    lines = [
        "[survey]", 'area = "field.geojson"', "altitude_m = 30", "",
        "[negotiation]", f'mode = "{mode}"', "seed = 11", "agent_timeout_s = 3", "",
        "[output]", 'folder = "out"', "",
    ]
    if signed:
        (folder / "fleet.key").write_text("5a" * 32 + "\n")
        lines += ["[signing]", 'key_file = "fleet.key"', ""]
    for i, (name, speed, endurance, swath, ap, radius, start) in enumerate(specs):
        lines += [
            "[[vehicles]]", f'name = "{name}"',
            f'connection = "udpout:127.0.0.1:{free_udp_port()}"', f"system_id = {i + 1}",
            f'autopilot = "{ap}"', f"cruise_speed_m_s = {speed}", f"endurance_s = {endurance}",
            f"swath_m = {swath}", f"min_turn_radius_m = {radius}",
            f"start = [{latlon(*start)[0]}, {latlon(*start)[1]}]",
        ]
        if i == len(specs) - 1:
            lines.append('no_fly_zones = ["nofly.geojson"]')
        if extra_vehicle_keys and i in extra_vehicle_keys:
            lines.append(extra_vehicle_keys[i])
        lines.append("")
    path = folder / "fleet.toml"
    path.write_text("\n".join(lines))
    return path


def move_quad(path: Path, x_m: float) -> Path:
    """The fleet file at ``path`` with the quad's start moved east to ``x_m`` (from 340 m:
    a vehicle far from the field)."""
    text = path.read_text()
    near = f"start = [{latlon(340, -20)[0]}, {latlon(340, -20)[1]}]"
    assert near in text, "the quad's start is where write_fleet puts it"
    path.write_text(text.replace(near, f"start = [{latlon(x_m, -20)[0]}, "
                                       f"{latlon(x_m, -20)[1]}]"))
    return path
