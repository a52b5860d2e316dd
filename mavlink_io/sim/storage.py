"""What each autopilot keeps of a mission item, and so what a download returns.

Real autopilots do not store MISSION_ITEM_INT verbatim: they convert it to their own
command record and rebuild a message from that record when a ground station downloads
the list. The simulator stores the rebuilt form, so a client that verifies by read-back
meets the same differences as on the real vehicle.

ArduPilot (libraries/AP_Mission/AP_Mission.cpp: ``mavlink_int_to_mission_cmd`` stores,
``mission_cmd_to_mavlink_int`` rebuilds):

- the rebuilt packet starts zeroed, so every param the command does not keep reads 0
  (a NaN yaw in param4 comes back as 0) and ``autocontinue`` is always 1;
- commands without a location (``stored_in_location``) come back with frame 0 and
  x = y = z = 0 (DO_CHANGE_SPEED and RETURN_TO_LAUNCH sent in MAV_FRAME_MISSION read 0);
- commands with a location come back in MAV_FRAME_GLOBAL_RELATIVE_ALT (3) when the
  altitude was relative (frames 3 and 6), MAV_FRAME_GLOBAL (0) when absolute (0, 5),
  MAV_FRAME_GLOBAL_TERRAIN_ALT (10) above terrain (10, 11); the altitude is kept in
  whole centimetres (``Location::alt`` is an int32 in cm);
- Copter keeps NAV_WAYPOINT's param1 (the delay, in a uint16); Plane keeps param2
  (acceptance radius) and param3 (pass-by distance), each a byte;
- NAV_TAKEOFF keeps param1 (minimum pitch, uint16); NAV_LAND param1 (abort altitude)
  and reads param4 back as the loiter direction, -1 if it was negative else 1 (a NaN yaw
  reads back 1); NAV_LOITER_UNLIM keeps only param3 (radius in a uint16, signed by the
  direction);
  NAV_LOITER_TIME param1 (seconds, uint16) and param3 as the direction (+1 / -1);
  DO_CHANGE_SPEED params 1 (type, a byte), 2 and 3 (floats); DO_JUMP params 1 and 2;
  DO_SET_CAM_TRIGG_DIST params 1 (metres) and 3 (trigger now, a byte).
  Commands not listed here keep params 1 to 4 as sent.

PX4 (src/modules/mavlink/mavlink_mission.cpp: ``parse_mavlink_mission_item`` stores,
``format_mavlink_mission_item`` rebuilds): the frame is kept and NaN survives (yaw is
stored in radians and converted back), but NAV_WAYPOINT comes back without param3
(0: the pass-through orbit is not stored) and NAV_TAKEOFF without params 1 to 3 (the
minimum pitch is dropped; only the yaw in param4 is kept).

Example:
    >>> from mavlink_io.types import MissionItem
    >>> wp = MissionItem(1, 16, frame=6, param4=float("nan"), latitude_e7=470000000,
    ...                  longitude_e7=80000000, altitude_m=40.004)
    >>> stored = stored_item("ardupilot", 2, wp)
    >>> stored.frame, stored.param4, stored.altitude_m
    (3, 0.0, 40.0)
    >>> speed = MissionItem(2, 178, frame=2, param1=1.0, param2=8.0, param3=-1.0)
    >>> stored_item("ardupilot", 2, speed).frame
    0
    >>> import math
    >>> math.isnan(stored_item("px4", 2, wp).param4), stored_item("px4", 2, wp).frame
    (True, 6)
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace

from mavlink_io.types import MissionItem

# AP_Mission::stored_in_location: commands whose x/y/z are a location.
_AP_LOCATED = frozenset({16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 179, 188, 189, 191, 195,
                         201, 84, 85, 94, 5000, 5001, 5002, 5003, 5004, 5100})
_AP_RELATIVE_FRAMES = frozenset({3, 6})
_AP_TERRAIN_FRAMES = frozenset({10, 11})
_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})  # MAV_TYPE_FIXED_WING and VTOLs


def stored_item(autopilot: str, vehicle_type: int, item: MissionItem) -> MissionItem:
    """``item`` of the mission list as the autopilot stores it and returns it on
    download (a fence item: :func:`stored_fence_item`; rally lists are kept as sent)."""
    if autopilot == "ardupilot":
        return _ardupilot(vehicle_type, item)
    if autopilot == "px4":
        return _px4(item)
    return item


def stored_fence_item(autopilot: str, item: MissionItem) -> MissionItem:
    """A fence list item as the autopilot stores it and returns it on download.

    ArduPilot keeps an AC_PolyFenceItem (type, lat/lon as int32, a uint8 vertex count, a
    float radius; libraries/AC_Fence/AC_PolyFence_loader.h) and rebuilds the item from a
    zeroed packet (libraries/GCS_MAVLink/MissionItemProtocol_Fence.cpp:
    get_item_as_mission_item): command, x, y and param1 only, so frame 0, z 0 and
    autocontinue 0. PX4 keeps a mission_fence_point_s and sends it from a zeroed
    mission_item_s (src/modules/mavlink/mavlink_mission.cpp: send_mission_item,
    format_mavlink_mission_item): position, altitude (float32), param1, frame
    MAV_FRAME_GLOBAL_INT (5) and autocontinue 0.

        >>> from mavlink_io.types import MissionItem, MissionType
        >>> vertex = MissionItem(0, 5001, frame=0, param1=4.0, latitude_e7=404500000,
        ...                      longitude_e7=-37500000, mission_type=MissionType.FENCE)
        >>> stored = stored_fence_item("ardupilot", vertex)
        >>> stored.autocontinue, stored.param1, stored.frame
        (False, 4.0, 0)
        >>> stored_fence_item("px4", vertex).frame
        5
    """
    if item.command not in (5000, 5001, 5002, 5003, 5004):
        return item
    vertex = item.command in (5001, 5002)
    if autopilot == "ardupilot":
        param1 = _u8(item.param1) if vertex else (
            0.0 if item.command == 5000 else _f32(item.param1))
        return replace(item, frame=0, param1=param1, param2=0.0, param3=0.0, param4=0.0,
                       altitude_m=0.0, autocontinue=False)
    if autopilot == "px4":
        param1 = _u16(item.param1) if vertex else (
            0.0 if item.command == 5000 else _f32(item.param1))
        return replace(item, frame=5, param1=param1, param2=0.0, param3=0.0, param4=0.0,
                       altitude_m=_f32(item.altitude_m), autocontinue=False)
    return item


# AP_Mission::sanity_check_params: NaN is refused in every param except param4 (yaw) of
# these commands (and param3 of NAV_VTOL_LAND); infinity is refused everywhere.
_AP_NAN_PARAM4_OK = frozenset({16, 17, 21, 22, 84})


def ardupilot_param_error(item: MissionItem) -> int | None:
    """The param number (1..4) ArduPilot refuses in ``item`` (answered with
    MAV_MISSION_INVALID_PARAMn), or None when it takes them all."""
    for number, value in enumerate((item.param1, item.param2, item.param3, item.param4), 1):
        nan_ok = ((number == 4 and item.command in _AP_NAN_PARAM4_OK)
                  or (item.command == 85 and number in (3, 4)))
        if math.isinf(value) or (math.isnan(value) and not nan_ok):
            return number
    return None


def _u16(value: float) -> float:
    """A float parameter through a uint16 field (C's conversion: truncation, then range)."""
    if not math.isfinite(value):
        return 0.0
    return float(min(0xFFFF, max(0, int(value))))


def _u8(value: float) -> float:
    if not math.isfinite(value):
        return 0.0
    return float(min(0xFF, max(0, int(value))))


def _ardupilot(vehicle_type: int, item: MissionItem) -> MissionItem:
    cmd = item.command
    p = [0.0, 0.0, 0.0, 0.0]
    if cmd == 16:  # NAV_WAYPOINT
        if vehicle_type in _FIXED_WING_TYPES:
            p[1], p[2] = _u8(item.param2), _u8(item.param3)
        else:
            p[0] = _u16(item.param1)
    elif cmd == 19:  # NAV_LOITER_TIME
        p[0] = _u16(item.param1)
        p[2] = -1.0 if item.param3 < 0 else 1.0
        p[3] = 1.0 if item.param4 > 0 else 0.0
    elif cmd == 17:  # NAV_LOITER_UNLIM: |param3| (radius) in a uint16, its sign as loiter_ccw
        radius = _u16(abs(item.param3)) if math.isfinite(item.param3) else 0.0
        p[2] = -radius if item.param3 < 0 else radius
    elif cmd == 21:  # NAV_LAND: param1 in a uint16; param4 read back as loiter_ccw ? -1 : 1
        p[0] = _u16(item.param1)
        p[3] = -1.0 if item.param4 < 0 else 1.0  # NaN < 0 is False: a NaN yaw reads back 1
    elif cmd == 22:  # NAV_TAKEOFF: param1 in a uint16
        p[0] = _u16(item.param1)
    elif cmd == 20:  # NAV_RETURN_TO_LAUNCH keeps nothing
        pass
    elif cmd == 178:  # DO_CHANGE_SPEED
        p[0], p[1], p[2] = _u8(item.param1), item.param2, item.param3
    elif cmd == 206:  # DO_SET_CAM_TRIGG_DIST: metres (float) and trigger (a byte)
        p[0], p[2] = item.param1, _u8(item.param3)
    elif cmd == 177:  # DO_JUMP: target uint16, repeats int16
        p[0] = _u16(item.param1)
        p[1] = float(max(-32768, min(32767, int(item.param2)))) if math.isfinite(item.param2) else 0.0
    else:
        p = [v if math.isfinite(v) else 0.0
             for v in (item.param1, item.param2, item.param3, item.param4)]
    if cmd in _AP_LOCATED:
        if item.frame in _AP_TERRAIN_FRAMES:
            frame = 10
        elif item.frame in _AP_RELATIVE_FRAMES:
            frame = 3
        else:
            frame = 0
        # Location::alt is an int32 in cm (alt = z * 100), sent back as alt * 0.01f: a
        # float32 product, so 32.33 comes back as 32.329998, not 32.33 (AP_Mission.cpp).
        alt_m = _f32(float(int(_f32(_f32(item.altitude_m) * _f32(100.0)))) * _f32(0.01)) \
            if math.isfinite(item.altitude_m) else 0.0
        lat, lon = item.latitude_e7, item.longitude_e7
    else:
        frame, alt_m, lat, lon = 0, 0.0, 0, 0
    return replace(item, frame=frame, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                   latitude_e7=lat, longitude_e7=lon, altitude_m=alt_m, autocontinue=True)


def _px4_yaw_deg(param4: float) -> float:
    """``degrees(wrap_2pi(radians(p4)))`` in float32, as parse/format do (NaN survives)."""
    if math.isnan(param4):
        return param4
    # Each step in float32, as the firmware computes it (math::radians, wrap_2pi and
    # math::degrees on floats): -1 deg comes back as 359.00003, not 359.
    two_pi = _f32(2.0 * math.pi)
    yaw_rad = _f32(_f32(param4) * _f32(math.pi / 180.0))
    while yaw_rad < 0.0:
        yaw_rad = _f32(yaw_rad + two_pi)
    while yaw_rad >= two_pi:
        yaw_rad = _f32(yaw_rad - two_pi)
    return _f32(yaw_rad * _f32(180.0 / math.pi))


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _px4(item: MissionItem) -> MissionItem:
    # mission_item_s holds per command only these fields (parse_mavlink_mission_item),
    # and format_mavlink_mission_item writes back only them, from a zeroed packet.
    cmd, p1, p2, p3, p4 = item.command, item.param1, item.param2, item.param3, item.param4
    if cmd == 16:  # NAV_WAYPOINT: hold time, acceptance radius, yaw; param3 is not stored
        return replace(item, param3=0.0, param4=_px4_yaw_deg(p4))
    if cmd == 17:  # NAV_LOITER_UNLIM: radius and yaw
        return replace(item, param1=0.0, param2=0.0, param4=_px4_yaw_deg(p4))
    if cmd == 19:  # NAV_LOITER_TIME: time, force_heading (bool), radius, exit xtrack (bool)
        return replace(item, param2=1.0 if p2 > 0 else 0.0, param4=1.0 if p4 > 0 else 0.0)
    if cmd == 21:  # NAV_LAND: the abort altitude (param1) is a TODO in PX4; precision, yaw
        return replace(item, param1=0.0, param3=0.0, param4=_px4_yaw_deg(p4))
    if cmd in (22, 84, 85):  # NAV_TAKEOFF, NAV_VTOL_TAKEOFF/LAND: the yaw only
        return replace(item, param1=0.0, param2=0.0, param3=0.0, param4=_px4_yaw_deg(p4))
    if cmd == 31:  # NAV_LOITER_TO_ALT: force_heading (bool), radius, exit xtrack (bool)
        return replace(item, param1=1.0 if p1 > 0 else 0.0, param3=0.0,
                       param4=1.0 if p4 > 0 else 0.0)
    del p3
    return item
