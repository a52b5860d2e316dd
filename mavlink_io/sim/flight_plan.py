"""What flying one mission item means, as segments for the vehicle model to fly.

A NAV_WAYPOINT is "go there, then hold param1 seconds"; a NAV_TAKEOFF is a climb;
NAV_LAND descends (after flying to its position, if it has one); NAV_RETURN_TO_LAUNCH
climbs to the return altitude, flies home and descends. DO_CHANGE_SPEED and DO_JUMP
take no time. A latitude/longitude of exactly 0/0 means "where the vehicle is", as
ArduPilot reads it. A fixed wing reads them as ArduPlane does (``plan_item``'s
``fixed_wing``): holds are loiters, NAV_LAND is an approach and a landing, an RTL
loiters at home. How a segment is flown (straight and exact, or like a real autopilot)
is the airframe model's business (mavlink_io.sim.kinematics).

Example:
    >>> from mavlink_io.types import MissionItem
    >>> plan = plan_item(MissionItem(1, 16, param1=5.0, latitude_e7=470010000,
    ...                              longitude_e7=80000000, altitude_m=30.0),
    ...                  here=(47.0, 8.0, 0.0), home=(47.0, 8.0, 400.0),
    ...                  takeoff_altitude_m=10.0, rtl_altitude_m=15.0)
    >>> [s.kind.value for s in plan.segments]  # on the ground: climb first
    ['climb', 'goto', 'hold']
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from mavlink_io.sim.kinematics import Fillet
from mavlink_io.types import MissionItem
from mavlink_io.wire import const

NAV_WAYPOINT = const("MAV_CMD_NAV_WAYPOINT")
NAV_LOITER_UNLIM = const("MAV_CMD_NAV_LOITER_UNLIM")
NAV_LOITER_TURNS = const("MAV_CMD_NAV_LOITER_TURNS")
NAV_LOITER_TIME = const("MAV_CMD_NAV_LOITER_TIME")
NAV_RETURN_TO_LAUNCH = const("MAV_CMD_NAV_RETURN_TO_LAUNCH")
NAV_LAND = const("MAV_CMD_NAV_LAND")
NAV_TAKEOFF = const("MAV_CMD_NAV_TAKEOFF")
NAV_DELAY = const("MAV_CMD_NAV_DELAY")
DO_JUMP = const("MAV_CMD_DO_JUMP")
DO_CHANGE_SPEED = const("MAV_CMD_DO_CHANGE_SPEED")

_AMSL_FRAMES = frozenset({const("MAV_FRAME_GLOBAL"), const("MAV_FRAME_GLOBAL_INT")})
_POSITION_ITEMS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME})


class SegmentKind(Enum):
    CLIMB = "climb"  # vertical, to an altitude above home
    GOTO = "goto"  # straight line in 3-D at cruise speed (climb/descent rate capped)
    DESCEND = "descend"  # vertical, down to the ground: the vehicle lands
    HOLD = "hold"  # stay put for a while, or forever (duration None)


@dataclass
class Segment:
    kind: SegmentKind
    latitude_deg: float = 0.0
    longitude_deg: float = 0.0
    relative_altitude_m: float = 0.0
    duration_s: float | None = None  # HOLD only
    elapsed_s: float = 0.0  # HOLD only: how much of it has been spent
    radius_m: float | None = None  # HOLD: a fixed wing's loiter radius (None: WP_LOITER_RAD)
    turns: float | None = None  # HOLD, fixed wing: done after this many circles
    swept_rad: float = 0.0  # HOLD with turns: the angle flown about the centre so far
    acceptance_m: float | None = None  # GOTO: reached this close (None: the airframe decides)
    next_turn_deg: float | None = None  # GOTO, fixed wing: the turn at the target (None: 90)
    end_speed_m_s: float = 0.0  # GOTO, multirotor: the speed to pass the target at
    fillet: Fillet | None = None  # GOTO, multirotor: the turn onto the next leg
    origin: tuple[float, float, float] | None = None  # where flying it began (local metres)


@dataclass(frozen=True)
class ItemPlan:
    segments: tuple[Segment, ...] = ()
    is_nav: bool = False  # reported with MISSION_ITEM_REACHED when its segments are done
    lands: bool = False  # the vehicle is on the ground (and the mission over) after it
    speed_m_s: float | None = None  # a new cruise speed, from here on
    jump_to: tuple[int, int] | None = None  # DO_JUMP: (target seq, repeats; -1 = forever)
    rtl: bool = False  # the item hands over to the RTL behaviour (ArduPlane)


def relative_altitude_m(item: MissionItem, home_amsl_m: float) -> float:
    """An item's altitude above home, whatever frame it is given in (terrain frames are
    taken as above-home: the simulated world is flat)."""
    if item.frame in _AMSL_FRAMES:
        return item.altitude_m - home_amsl_m
    return item.altitude_m


def return_segments(here: tuple[float, float, float], home: tuple[float, float, float],
                    rtl_altitude_m: float, loiter_s: float = 0.0) -> list[Segment]:
    """A multirotor's RTL: climb to the return altitude, fly home, hover ``loiter_s``
    (ArduCopter/mode_rtl.cpp: climb, return, loiter RTL_LOIT_TIME, land; PX4's
    src/modules/navigator/rtl.cpp likewise climbs to RTL_RETURN_ALT, returns and lands)."""
    lat, lon, alt = here
    climb_to = max(alt, rtl_altitude_m)
    segments = [Segment(SegmentKind.CLIMB, lat, lon, climb_to),
                Segment(SegmentKind.GOTO, home[0], home[1], climb_to)]
    if loiter_s > 0:
        segments.append(Segment(SegmentKind.HOLD, home[0], home[1], climb_to, duration_s=loiter_s))
    segments.append(Segment(SegmentKind.DESCEND, home[0], home[1], 0.0))
    return segments


def plan_item(item: MissionItem, here: tuple[float, float, float],
              home: tuple[float, float, float], takeoff_altitude_m: float,
              rtl_altitude_m: float, fixed_wing: bool = False,
              rtl_loiter_s: float = 0.0) -> ItemPlan:
    """The segments that fly ``item`` from ``here`` = (lat, lon, metres above home).

    ``fixed_wing``: ArduPlane's reading of the items (ArduPlane/commands_logic.cpp):
    a NAV_WAYPOINT's param1 is no hold time but its acceptance radius (low byte); a
    NAV_LAND is an approach from where the vehicle is; NAV_RETURN_TO_LAUNCH switches to
    RTL mode (``ItemPlan.rtl``), which loiters at home."""
    lat, lon, alt = here
    cmd = item.command
    if item.latitude_e7 == 0 and item.longitude_e7 == 0:
        target_lat, target_lon = lat, lon
    else:
        target_lat, target_lon = item.latitude_e7 * 1e-7, item.longitude_e7 * 1e-7
    target_alt = max(0.0, relative_altitude_m(item, home[2]))
    on_ground = alt < 0.05

    if cmd in _POSITION_ITEMS:
        segments: list[Segment] = []
        if on_ground:
            segments.append(Segment(SegmentKind.CLIMB, lat, lon, max(target_alt, 1.0)))
        goto = Segment(SegmentKind.GOTO, target_lat, target_lon, target_alt)
        segments.append(goto)
        radius_m = float(item.param3) if cmd != NAV_WAYPOINT and abs(item.param3) > 0 else None
        if fixed_wing and cmd == NAV_WAYPOINT:
            acceptance = int(item.param1) & 0xFF if math.isfinite(item.param1) else 0
            goto.acceptance_m = float(acceptance) if acceptance > 0 else None
        elif fixed_wing and cmd == NAV_LOITER_TURNS and item.param1 > 0:
            # ArduPlane/commands_logic.cpp verify_loiter_turns: done once the angle flown
            # about the centre reaches param1 turns.
            segments.append(Segment(SegmentKind.HOLD, target_lat, target_lon, target_alt,
                                    radius_m=radius_m, turns=float(item.param1)))
        elif cmd == NAV_LOITER_UNLIM:
            segments.append(Segment(SegmentKind.HOLD, target_lat, target_lon, target_alt,
                                    duration_s=None, radius_m=radius_m))
        elif cmd in (NAV_WAYPOINT, NAV_LOITER_TIME) and item.param1 > 0:
            segments.append(Segment(SegmentKind.HOLD, target_lat, target_lon, target_alt,
                                    duration_s=float(item.param1), radius_m=radius_m))
        return ItemPlan(tuple(segments), is_nav=True)
    if cmd == NAV_TAKEOFF:
        climb_to = target_alt if target_alt > 0 else takeoff_altitude_m
        return ItemPlan((Segment(SegmentKind.CLIMB, lat, lon, max(climb_to, alt)),), is_nav=True)
    if cmd == NAV_LAND and fixed_wing:
        return ItemPlan((Segment(SegmentKind.DESCEND, target_lat, target_lon, 0.0),),
                        is_nav=True, lands=True)
    if cmd == NAV_LAND:
        segments = []
        if (target_lat, target_lon) != (lat, lon) and not on_ground:
            segments.append(Segment(SegmentKind.GOTO, target_lat, target_lon, alt))
        segments.append(Segment(SegmentKind.DESCEND, target_lat, target_lon, 0.0))
        return ItemPlan(tuple(segments), is_nav=True, lands=True)
    if cmd == NAV_RETURN_TO_LAUNCH:
        if on_ground:
            return ItemPlan((), is_nav=True, lands=True)
        if fixed_wing:
            return ItemPlan(rtl=True)
        return ItemPlan(tuple(return_segments(here, home, rtl_altitude_m, rtl_loiter_s)),
                        is_nav=True, lands=True)
    if cmd == NAV_DELAY:
        wait_s = float(item.param1) if item.param1 > 0 else 0.0
        return ItemPlan((Segment(SegmentKind.HOLD, duration_s=wait_s),), is_nav=True)
    if cmd == DO_CHANGE_SPEED:
        return ItemPlan(speed_m_s=float(item.param2) if item.param2 > 0 else None)
    if cmd == DO_JUMP:
        if not (math.isfinite(item.param1) and math.isfinite(item.param2)):
            return ItemPlan()  # a jump to nowhere: skipped
        return ItemPlan(jump_to=(round(item.param1), round(item.param2)))
    return ItemPlan()  # other DO_/CONDITION_ items: nothing to fly
