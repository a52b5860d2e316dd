"""Mission Planner / MAVProxy waypoint text, ``QGC WPL 110``.

One header line, then one tab-separated row per item::

    index  current  frame  command  param1  param2  param3  param4  lat  lon  alt  autocontinue

Row 0 is home (frame 0, altitude above mean sea level); rows 1..N are the mission
items in flight order (read back as seq 0..N-1, without home).
``pymavlink.mavwp.MAVWPLoader`` and QGroundControl read it.
Latitude and longitude are written with 7 decimals, exactly the degrees × 1e7 integers
the items hold, so a write-read cycle gives the same items back.

Example:
    >>> from missions.items import MissionItem
    >>> item = MissionItem.waypoint(seq=0, latitude_deg=47.3977419, longitude_deg=8.5455939,
    ...                             relative_altitude_m=40.0)
    >>> print(waypoints_text([item], home=GeoPoint(47.3977, 8.5456)).replace("\\t", " "), end="")
    QGC WPL 110
    0 1 0 16 0 0 0 0 47.3977000 8.5456000 0 1
    1 0 3 16 0 0 0 0 47.3977419 8.5455939 40 1
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from missions.errors import BrokenFileError, UnknownFormatError
from missions.files.atomic import write_text_atomically
from missions.files.common import (
    LoadedMission,
    PathLike,
    check_capacity,
    check_items,
    frame_for_file,
    frame_from_file,
    naming,
    read_text,
)
from missions.geodesy import GeoPoint
from missions.items import MavCmd, MavFrame, MissionItem, deg_to_e7

HEADER = "QGC WPL 110"
_FIELD_COUNT = 12


def _number(value: float) -> str:
    """Shortest text that reads back to the same float (``40`` not ``40.000000``)."""
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _degrees_e7(value_e7: int) -> str:
    return f"{value_e7 / 1e7:.7f}"


def _row(
    index: int,
    current: bool,
    frame: int,
    command: int,
    params: Sequence[float],
    latitude_e7: int,
    longitude_e7: int,
    altitude_m: float,
    autocontinue: bool,
) -> str:
    fields = [str(index), str(int(current)), str(frame), str(command)]
    fields += [_number(value) for value in params]
    fields += [_degrees_e7(latitude_e7), _degrees_e7(longitude_e7), _number(altitude_m)]
    fields.append(str(int(autocontinue)))
    return "\t".join(fields)


def waypoints_text(
    items: Sequence[MissionItem], home: GeoPoint, home_altitude_amsl_m: float = 0.0
) -> str:
    """The ``QGC WPL 110`` text for a mission (items in rows 1..N after home's row 0).

    The items' own ``seq`` is not written: rows follow the order of ``items``.
    """
    check_items(items)
    rows = [HEADER]
    # Home row as Mission Planner writes it: current=1, MAV_FRAME_GLOBAL, NAV_WAYPOINT.
    rows.append(
        _row(
            0,
            True,
            int(MavFrame.GLOBAL),
            int(MavCmd.NAV_WAYPOINT),
            (0, 0, 0, 0),
            deg_to_e7(home.latitude_deg),
            deg_to_e7(home.longitude_deg),
            home_altitude_amsl_m,
            True,
        )
    )
    for index, item in enumerate(items, start=1):
        rows.append(
            _row(
                index,
                item.current,
                frame_for_file(item.frame),
                int(item.command),
                (item.param1, item.param2, item.param3, item.param4),
                item.latitude_e7,
                item.longitude_e7,
                item.altitude_m,
                item.autocontinue,
            )
        )
    return "\n".join(rows) + "\n"


def write_waypoints(
    path: PathLike,
    items: Sequence[MissionItem],
    home: GeoPoint,
    *,
    home_altitude_amsl_m: float = 0.0,
    capacity_items: int | None = None,
) -> None:
    """Write a mission as ``QGC WPL 110`` text, atomically (nothing written on error).

    Raises :class:`missions.errors.MissionTooLongError` when ``len(items)`` exceeds
    ``capacity_items``.
    """
    with naming(str(path)):
        check_capacity(items, capacity_items)
        text = waypoints_text(items, home, home_altitude_amsl_m)
    write_text_atomically(path, text)


def _parse_row(fields: list[str], line_number: int) -> MissionItem:
    where = f"line {line_number}"
    try:
        index, current, frame, command = (int(text) for text in fields[:4])
        param1, param2, param3, param4, latitude_deg, longitude_deg, altitude_m = (
            float(text) for text in fields[4:11]
        )
        autocontinue = int(fields[11])
    except ValueError:
        raise BrokenFileError(
            f"{where}: a field is not a number ({' '.join(fields)}); columns are index, "
            "current, frame, command, param1-4, latitude, longitude, altitude, autocontinue"
        ) from None
    if not (math.isfinite(latitude_deg) and math.isfinite(longitude_deg)):
        raise BrokenFileError(f"{where}: latitude/longitude must be finite numbers")
    if frame != MavFrame.MISSION:
        with naming(where):
            GeoPoint(latitude_deg, longitude_deg)  # range and lat/lon-swap check
    return MissionItem(
        seq=index,
        command=command,
        frame=frame_from_file(frame),
        param1=param1,
        param2=param2,
        param3=param3,
        param4=param4,
        latitude_e7=deg_to_e7(latitude_deg),
        longitude_e7=deg_to_e7(longitude_deg),
        altitude_m=altitude_m,
        autocontinue=bool(autocontinue),
        current=bool(current),
    )


def parse_waypoints(text: str) -> LoadedMission:
    """Parse ``QGC WPL 110`` text: row 0 is home, rows 1..N the items (seq 0..N-1)."""
    lines = text.splitlines()
    numbered = [
        (number, line.strip())
        for number, line in enumerate(lines, start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not numbered or not numbered[0][1].startswith("QGC WPL"):
        raise UnknownFormatError(f"does not start with '{HEADER}'; is it a waypoint file?")
    if numbered[0][1].split() != HEADER.split():
        raise BrokenFileError(
            f"header is {numbered[0][1]!r}; only '{HEADER}' is read (re-save it from "
            "Mission Planner or QGroundControl)"
        )
    rows: list[MissionItem] = []
    for line_number, line in numbered[1:]:
        fields = line.split()
        if len(fields) != _FIELD_COUNT:
            raise BrokenFileError(
                f"line {line_number}: {len(fields)} fields where {_FIELD_COUNT} are needed"
            )
        row = _parse_row(fields, line_number)
        if row.seq != len(rows):
            raise BrokenFileError(
                f"line {line_number}: index {row.seq} where {len(rows)} was expected; "
                "rows must be numbered 0 (home), 1, 2, ..."
            )
        rows.append(row)
    if not rows:
        raise BrokenFileError("has no rows after the header; row 0 (home) is required")
    home_row = rows[0]
    return LoadedMission(
        items=tuple(row.with_seq(row.seq - 1) for row in rows[1:]),
        home=GeoPoint(home_row.latitude_deg, home_row.longitude_deg),
        home_altitude_amsl_m=home_row.altitude_m,
    )


def read_waypoints(path: PathLike) -> LoadedMission:
    """Read a ``QGC WPL 110`` mission file; errors name the file and the line."""
    with naming(str(path)):
        return parse_waypoints(read_text(path))
