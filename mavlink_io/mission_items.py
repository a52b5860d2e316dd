"""Mission items on the wire: to and from MISSION_ITEM_INT, read-back comparison, and the
fence and rally item builders.

Comparison follows what the wire can carry: latitude/longitude within one unit of 1e-7
degrees, floats as float32 (NaN equal to NaN), and the deprecated ``*_INT`` frames equal
to their plain twins (autopilots answer with either).

Example:
    >>> a = MissionItem(seq=0, command=16, latitude_e7=473977419, longitude_e7=85455939,
    ...                 altitude_m=40.1)
    >>> b = MissionItem(seq=0, command=16, latitude_e7=473977420, longitude_e7=85455939,
    ...                 altitude_m=40.099998474121094)
    >>> item_difference(a, b) is None
    True
    >>> len(fence_items(inclusion=[[(47.0, 8.0), (47.0, 8.1), (47.1, 8.1)]]))
    3
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterable, Sequence

from mavlink_io.types import MavlinkIoError, MissionItem, MissionType
from mavlink_io.wire import Message

# MAV_FRAME: the *_INT frames (5, 6, 11) mean the same as 0, 3, 10 in MISSION_ITEM_INT.
_FRAME_TWIN = {5: 0, 6: 3, 11: 10}
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})

MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
MAV_CMD_NAV_RALLY_POINT = 5100
MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3

LatLon = tuple[float, float]  # (latitude_deg, longitude_deg)


class MissionItemError(MavlinkIoError, ValueError):
    """An item list that cannot be sent as it is (the message says what to fix)."""


def to_e7(degrees: float) -> int:
    """Degrees to MAVLink's 1e-7 degree integers (rounded, not truncated)."""
    return int(round(degrees * 1e7))


def item_to_fields(item: MissionItem, target_system: int, target_component: int) -> dict:
    """MISSION_ITEM_INT fields for ``item``."""
    return dict(
        target_system=target_system, target_component=target_component, seq=item.seq,
        frame=item.frame, command=item.command, current=int(item.current),
        autocontinue=int(item.autocontinue), param1=item.param1, param2=item.param2,
        param3=item.param3, param4=item.param4, x=item.latitude_e7, y=item.longitude_e7,
        z=item.altitude_m, mission_type=int(item.mission_type),
    )


def item_from_message(msg: Message) -> MissionItem:
    """A :class:`MissionItem` from a received MISSION_ITEM_INT (or legacy MISSION_ITEM)."""
    if msg.get_type() == "MISSION_ITEM":
        # Legacy float lat/lon: only position frames carry degrees in x/y.
        if msg.frame in GLOBAL_FRAMES:
            lat, lon = to_e7(msg.x), to_e7(msg.y)
        else:
            lat, lon = int(msg.x), int(msg.y)
    else:
        lat, lon = msg.x, msg.y
    return MissionItem(
        seq=msg.seq, command=msg.command, frame=msg.frame, param1=msg.param1,
        param2=msg.param2, param3=msg.param3, param4=msg.param4, latitude_e7=lat,
        longitude_e7=lon, altitude_m=msg.z, autocontinue=bool(msg.autocontinue),
        current=bool(msg.current), mission_type=_mission_type(getattr(msg, "mission_type", 0)),
    )


def _mission_type(value: int) -> MissionType:
    try:
        return MissionType(value)
    except ValueError:
        return MissionType.MISSION


def check_items(items: Sequence[MissionItem], mission_type: MissionType) -> None:
    """Raise MissionItemError unless ``items`` can go out as one list of ``mission_type``."""
    if len(items) > 65535:
        raise MissionItemError(f"{len(items)} items do not fit one MAVLink list (65535 at "
                               "most); split the mission")
    for i, it in enumerate(items):
        if it.mission_type is not mission_type:
            raise MissionItemError(f"item {i} is a {it.mission_type.name} item in a "
                                   f"{mission_type.name} list; upload each list separately")
        if not -900_000_000 <= it.latitude_e7 <= 900_000_000 and it.frame in GLOBAL_FRAMES:
            raise MissionItemError(f"item {i} latitude {it.latitude_e7 / 1e7} deg is outside "
                                   "-90..90; check the coordinate order (lat, lon)")
        if not -1_800_000_000 <= it.longitude_e7 <= 1_800_000_000 and it.frame in GLOBAL_FRAMES:
            raise MissionItemError(f"item {i} longitude {it.longitude_e7 / 1e7} deg is outside "
                                   "-180..180")
        if not 0 <= it.command <= 65535:
            raise MissionItemError(f"item {i} command {it.command} is not a MAV_CMD number")


def _f32(x: float) -> bytes:
    return struct.pack("<f", x)


def _floats_equal(a: float, b: float) -> bool:
    if math.isnan(a) and math.isnan(b):
        return True
    return _f32(a) == _f32(b)


def item_difference(sent: MissionItem, got: MissionItem) -> str | None:
    """None if ``got`` is ``sent`` as the wire can carry it, else what differs (one line)."""
    diffs = []
    if sent.seq != got.seq:
        diffs.append(f"seq {sent.seq} != {got.seq}")
    if sent.command != got.command:
        diffs.append(f"command {sent.command} != {got.command}")
    if _FRAME_TWIN.get(sent.frame, sent.frame) != _FRAME_TWIN.get(got.frame, got.frame):
        diffs.append(f"frame {sent.frame} != {got.frame}")
    for name in ("param1", "param2", "param3", "param4", "altitude_m"):
        a, b = getattr(sent, name), getattr(got, name)
        if not _floats_equal(a, b):
            diffs.append(f"{name} {a!r} != {b!r}")
    if abs(sent.latitude_e7 - got.latitude_e7) > 1:
        diffs.append(f"latitude_e7 {sent.latitude_e7} != {got.latitude_e7}")
    if abs(sent.longitude_e7 - got.longitude_e7) > 1:
        diffs.append(f"longitude_e7 {sent.longitude_e7} != {got.longitude_e7}")
    if sent.autocontinue != got.autocontinue:
        diffs.append(f"autocontinue {sent.autocontinue} != {got.autocontinue}")
    return f"item {sent.seq}: " + ", ".join(diffs) if diffs else None


def list_difference(sent: Sequence[MissionItem], got: Sequence[MissionItem]) -> str | None:
    """None if two lists match item by item, else the first difference (one line)."""
    if len(sent) != len(got):
        return f"{len(sent)} items sent but {len(got)} read back"
    for a, b in zip(sent, got, strict=True):
        d = item_difference(a, b)
        if d is not None:
            return d
    return None


def readback_difference(sent: Sequence[MissionItem], got: Sequence[MissionItem],
                        stored_form: Callable[[MissionItem], MissionItem]) -> str | None:
    """None if ``got`` (a download) is what the autopilot stores of ``sent``, else the first
    difference (one line). ``stored_form`` is the autopilot's own normalisation
    (:meth:`~mavlink_io.autopilots.base.Autopilot.stored_form`): what it drops or rewrites
    is no mismatch, anything else (a changed position, a lost item) is. An item read
    back exactly as sent also matches: a vehicle may keep more than the firmware we
    documented (a newer version, or a simulator)."""
    if len(sent) != len(got):
        return f"{len(sent)} items sent but {len(got)} read back"
    for a, b in zip(sent, got, strict=True):
        if item_difference(a, b) is None:
            continue
        expected = stored_form(a)
        d = item_difference(expected, b)
        if d is not None:
            return d if expected == a else f"{d} (compared with what the autopilot stores)"
    return None


def _polygon_items(polygon: Sequence[LatLon], command: int, what: str) -> list[MissionItem]:
    if len(polygon) < 3:
        raise MissionItemError(f"a fence {what} polygon needs at least 3 vertices, got "
                               f"{len(polygon)}")
    ring = list(polygon)
    if len(ring) > 3 and ring[0] == ring[-1]:
        ring = ring[:-1]  # closed rings (GeoJSON style) repeat the first vertex; MAVLink does not
    return [
        MissionItem(seq=0, command=command, frame=MAV_FRAME_GLOBAL, param1=float(len(ring)),
                    latitude_e7=to_e7(lat), longitude_e7=to_e7(lon),
                    mission_type=MissionType.FENCE)
        for lat, lon in ring
    ]


def fence_items(
    inclusion: Iterable[Sequence[LatLon]] = (),
    exclusion: Iterable[Sequence[LatLon]] = (),
) -> list[MissionItem]:
    """Fence list items: inclusion polygons (the survey boundary) and exclusion polygons
    (no-fly zones) as MAV_CMD_NAV_FENCE_POLYGON_VERTEX_* items, numbered from 0.

    Each vertex carries its polygon's vertex count in param1 (the MAVLink convention).
    """
    out: list[MissionItem] = []
    for poly in inclusion:
        out.extend(_polygon_items(poly, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, "inclusion"))
    for poly in exclusion:
        out.extend(_polygon_items(poly, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, "exclusion"))
    return [_with_seq(it, i) for i, it in enumerate(out)]


def rally_items(points: Iterable[tuple[float, float, float]]) -> list[MissionItem]:
    """Rally list items from ``(latitude_deg, longitude_deg, relative_altitude_m)`` points."""
    return [
        MissionItem(seq=i, command=MAV_CMD_NAV_RALLY_POINT, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    latitude_e7=to_e7(lat), longitude_e7=to_e7(lon), altitude_m=float(alt),
                    mission_type=MissionType.RALLY)
        for i, (lat, lon, alt) in enumerate(points)
    ]


def fence_polygons(items: Sequence[MissionItem]) -> tuple[list[list[LatLon]], list[list[LatLon]]]:
    """``(inclusion polygons, exclusion polygons)`` back from fence list items."""
    inclusion: list[list[LatLon]] = []
    exclusion: list[list[LatLon]] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command not in (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                              MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            i += 1  # circles and return points are not polygons
            continue
        n = max(1, int(it.param1))
        ring = [(v.latitude_e7 / 1e7, v.longitude_e7 / 1e7) for v in items[i:i + n]]
        (inclusion if it.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
         else exclusion).append(ring)
        i += n
    return inclusion, exclusion


def _with_seq(item: MissionItem, seq: int) -> MissionItem:
    from dataclasses import replace

    return replace(item, seq=seq)
