"""Every entity path, timeline and component name of a fleet-bridge recording, in one place.

The recorder writes these paths and the reader looks them up, so the two can never drift
apart. Vehicle (agent) names are escaped into one entity-path part each, so a name such as
``"hexa 2/b"`` stays one part; :func:`split_entity_path` undoes the escaping on read.

>>> telemetry_path(ALTITUDE_M, "hexa 2/b")
'/telemetry/altitude_m/hexa\\\\ 2\\\\/b'
>>> split_entity_path(telemetry_path(ALTITUDE_M, "hexa 2/b"))
['telemetry', 'altitude_m', 'hexa 2/b']
"""

from __future__ import annotations

import re
import zlib

import rerun as rr

APPLICATION_ID = "fleet-bridge"
# Bumped when the layout below changes in a way an older reader would misread.
FORMAT_VERSION = 1
# Readers of format 1 ignore entities they do not know, so the additions below (legend,
# holes, gaps, agreed shares, plan against flown) kept the version.

# Timelines. ``negotiation_step`` is a sequence; ``time`` a duration since the run started.
TIMELINE_STEP = "negotiation_step"
TIMELINE_TIME = "time"

# Run-level static entities.
RUN_INFO = "/run/info"
RUN_SUMMARY = "/run/summary"
RUN_RECORDER = "/run/recorder"
RUN_LEGEND = "/run/legend"  # a TextDocument: vehicles, colours, what each line means
PLAN_VS_FLOWN = "/review/plan_vs_flown"  # TextDocument + values, written on close

# The map (everything under it is drawn by the blueprint's map view).
MAP = "/map"
MAP_AREA = "/map/area"  # the exterior rings
MAP_HOLES = "/map/area_holes"  # holes (ponds, buildings): not surveyed
MAP_GAPS = "/map/gaps"  # parts of the area no flown track covered (written on close)
_NO_FLY = "/map/no_fly"
_SUB_AREA = "/map/sub_area"
_MISSION_PATH = "/map/mission"
_WAYPOINTS = "/map/waypoints"
_POSITION = "/map/position"
_TRACK = "/map/track"

# Negotiation (on the negotiation_step timeline).
NEGOTIATION = "/negotiation"
_CLAIMED = "/negotiation/claimed_share"
_PREDICTED = "/negotiation/predicted_share"
NEG_G_OVER_DIM_T = "/negotiation/G_over_dim_T"
NEG_OVERLAP = "/negotiation/overlap_fraction"
NEG_UNCOVERED = "/negotiation/uncovered_fraction"
NEG_MESSAGES = "/negotiation/messages"
NEG_AGREEMENT = "/negotiation/agreement"
_AGREED = "/negotiation/agreed_share"  # the agreed (repaired) share, one point per round

# Missions, uploads, telemetry, coverage, events (on the time timeline).
_MISSIONS = "/missions"
UPLOAD = "/upload"
_UPLOAD_PROGRESS = "/upload/progress_fraction"
_UPLOAD_RESULT = "/upload/result"
TELEMETRY = "/telemetry"
ALTITUDE_M = "altitude_m"
GROUND_SPEED_M_S = "ground_speed_m_s"
BATTERY_PERCENT = "battery_percent"
CURRENT_ITEM = "current_item"
TELEMETRY_QUANTITIES = (ALTITUDE_M, GROUND_SPEED_M_S, BATTERY_PERCENT, CURRENT_ITEM)
COVERAGE = "/coverage"
COVERED_FRACTION = "/coverage/covered_fraction"
EVENTS = "/events"

# Component columns as they appear in a chunk's record batch.
COL_SCALARS = "Scalars:scalars"
COL_LINE_STRINGS = "GeoLineStrings:line_strings"
COL_GEO_POSITIONS = "GeoPoints:positions"
COL_TEXT = "TextLog:text"
COL_LEVEL = "TextLog:level"
COL_ROW_ID = "rerun.controls.RowId"

# The track of one vehicle is split into entities of at most this many points, so that
# appending costs O(segment), not O(track), and the map's latest-at query still shows the
# whole track flown so far.
TRACK_SEGMENT_POINTS = 256

# Distinct, colour-blind-friendly colours (Okabe-Ito, then Tableau), RGB.
_PALETTE: tuple[tuple[int, int, int], ...] = (
    (0, 114, 178), (230, 159, 0), (0, 158, 115), (204, 121, 167),
    (213, 94, 0), (86, 180, 233), (240, 228, 66), (148, 103, 189),
    (140, 86, 75), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)
# Light on the map's dark background (tiles or not); holes in a water blue; gaps magenta.
AREA_COLOR = (240, 240, 240)
HOLE_COLOR = (80, 190, 255)
GAP_COLOR = (255, 0, 200)
# The negotiation's global figures, in colours far apart from each other.
G_COLOR = (240, 240, 240)
OVERLAP_COLOR = (230, 50, 50)
UNCOVERED_COLOR = (240, 200, 0)
_COLOR_NAMES = ("blue", "orange", "green", "pink", "vermillion", "sky blue", "yellow",
                "purple", "brown", "grey", "olive", "cyan")


def vehicle_color(index: int | None, name: str) -> tuple[int, int, int]:
    """The colour of the vehicle at ``index`` in the run's vehicle list.

    A vehicle the run never listed (``index`` None) gets a colour from a stable hash of its
    name, so a recording looks the same each time it is made.

    >>> vehicle_color(0, "alpha")
    (0, 114, 178)
    >>> vehicle_color(None, "zulu") == vehicle_color(None, "zulu")
    True
    """
    if index is None:
        index = zlib.crc32(name.encode("utf-8"))
    return _PALETTE[index % len(_PALETTE)]


_STAMP = re.compile(r"^ *\d+\.\d+ s  ")


def stamped(t_s: float, text: str, digits: int = 1) -> str:
    """An event line as the recording stores it: its run time first, then the text.

    >>> stamped(12.345, "quad: lost")
    '   12.3 s  quad: lost'
    >>> unstamped(stamped(12.345, "quad: lost"))
    'quad: lost'
    """
    return f"{t_s:{6 + digits}.{digits}f} s  {text}"


def unstamped(line: str) -> str:
    """The text of a stored event line without its time (lines without one unchanged)."""
    return _STAMP.sub("", line, count=1)


def color_name(color: tuple[int, int, int]) -> str:
    """A word for a palette colour, for the legend (hex for colours off the palette).

    >>> color_name(vehicle_color(1, "quad"))
    'orange'
    >>> color_name((1, 2, 3))
    '#010203'
    """
    if color in _PALETTE:
        return _COLOR_NAMES[_PALETTE.index(color)]
    return "#{:02x}{:02x}{:02x}".format(*color)


def _part(name: str) -> str:
    return rr.escape_entity_path_part(name)


def no_fly_path(vehicle: str) -> str:
    return f"{_NO_FLY}/{_part(vehicle)}"


def sub_area_path(vehicle: str) -> str:
    return f"{_SUB_AREA}/{_part(vehicle)}"


def mission_path_path(vehicle: str) -> str:
    """The waypoint path (a line through the mission's waypoints) on the map."""
    return f"{_MISSION_PATH}/{_part(vehicle)}"


def waypoints_path(vehicle: str) -> str:
    return f"{_WAYPOINTS}/{_part(vehicle)}"


def position_path(vehicle: str) -> str:
    return f"{_POSITION}/{_part(vehicle)}"


def track_segment_path(vehicle: str, segment_index: int) -> str:
    return f"{_TRACK}/{_part(vehicle)}/{segment_index:05d}"


def claimed_share_path(agent: str) -> str:
    return f"{_CLAIMED}/{_part(agent)}"


def agreed_share_path(agent: str) -> str:
    return f"{_AGREED}/{_part(agent)}"


def predicted_share_path(agent: str) -> str:
    return f"{_PREDICTED}/{_part(agent)}"


def mission_stats_path(vehicle: str) -> str:
    return f"{_MISSIONS}/{_part(vehicle)}"


def upload_progress_path(vehicle: str) -> str:
    return f"{_UPLOAD_PROGRESS}/{_part(vehicle)}"


def upload_result_path(vehicle: str) -> str:
    return f"{_UPLOAD_RESULT}/{_part(vehicle)}"


def telemetry_path(quantity: str, vehicle: str) -> str:
    return f"{TELEMETRY}/{quantity}/{_part(vehicle)}"


def split_entity_path(path: str) -> list[str]:
    """Split an entity path into its unescaped parts (the inverse of the ``*_path`` helpers).

    >>> split_entity_path("/map/track/a\\\\/b/00001")
    ['map', 'track', 'a/b', '00001']
    """
    parts: list[str] = []
    current: list[str] = []
    escaped = False
    for char in path.lstrip("/"):
        if escaped:
            current.append(char)
            escaped = False
        elif char == "\\":
            escaped = True
        elif char == "/":
            parts.append("".join(current))
            current = []
        else:
            current.append(char)
    parts.append("".join(current))
    return parts
