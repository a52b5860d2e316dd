"""Mission surgery for a takeover: what is left of a mission, and a new one spliced from
it and a newly assigned part (the vehicle flies on without landing)."""

from __future__ import annotations

from missions.geodesy import GeoPoint
from missions.items import MavCmd
from missions.items import MissionItem as PlanItem

_END_COMMANDS = {MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.NAV_LAND}


def remaining_survey_items(items: list[PlanItem], current: int) -> list[PlanItem]:
    """The items still to fly from ``current`` on, without the final RTL/land."""
    rest = items[max(current, 0):]
    return [i for i in rest if i.command not in _END_COMMANDS]


def last_position(items: list[PlanItem]) -> GeoPoint | None:
    for item in reversed(items):
        if item.command == MavCmd.NAV_WAYPOINT:
            return GeoPoint(item.latitude_deg, item.longitude_deg)
    return None


def splice(old: list[PlanItem], keep: list[PlanItem], extra: list[PlanItem]) -> list[PlanItem]:
    """A new mission: a takeoff (completes at once when airborne), what was left of the
    old mission, the new part's survey (without its own takeoff), then the old ending."""
    takeoff = next((i for i in old if i.command == MavCmd.NAV_TAKEOFF), None)
    ending = [i for i in old[-2:] if i.command in _END_COMMANDS] or \
        [i for i in extra if i.command in _END_COMMANDS]
    body = [i for i in extra if i.command not in _END_COMMANDS and i.command != MavCmd.NAV_TAKEOFF]
    keep = [i for i in keep if i.command != MavCmd.NAV_TAKEOFF]
    head = [takeoff] if takeoff is not None else []
    merged = head + keep + body + ending[-1:]
    return [i.with_seq(k) for k, i in enumerate(merged)]
