"""Value conversions between the packages (the composition root is the only place that
knows both sides)."""

from __future__ import annotations

from collections.abc import Iterable

from mavlink_io.types import MissionItem as WireItem
from mavlink_io.types import MissionType
from mavlink_io.vehicle import fence_items
from missions.geo_types import GeoPoint, GeoPolygon
from missions.items import MissionItem as PlanItem


def to_wire_items(items: Iterable[PlanItem],
                  mission_type: MissionType = MissionType.MISSION) -> list[WireItem]:
    """Planned mission items as mavlink_io items, field for field."""
    return [
        WireItem(
            seq=i.seq, command=int(i.command), frame=int(i.frame), param1=i.param1,
            param2=i.param2, param3=i.param3, param4=i.param4, latitude_e7=i.latitude_e7,
            longitude_e7=i.longitude_e7, altitude_m=i.altitude_m, autocontinue=i.autocontinue,
            current=i.current, mission_type=mission_type,
        )
        for i in items
    ]


def to_plan_items(items: Iterable[WireItem]) -> list[PlanItem]:
    """Items read back from a vehicle as missions items (for files and comparison)."""
    return [
        PlanItem(
            seq=i.seq, command=i.command, frame=i.frame, param1=i.param1, param2=i.param2,
            param3=i.param3, param4=i.param4, latitude_e7=i.latitude_e7,
            longitude_e7=i.longitude_e7, altitude_m=i.altitude_m, autocontinue=i.autocontinue,
            current=i.current,
        )
        for i in items
    ]


def lat_lon(points: Iterable[GeoPoint]) -> list[tuple[float, float]]:
    """Geodetic points as ``(latitude_deg, longitude_deg)`` pairs (a ring, a path)."""
    return [(p.latitude_deg, p.longitude_deg) for p in points]


def to_fence_items(fence: GeoPolygon) -> list[WireItem]:
    """A vehicle's geofence (:attr:`fleet.planning.VehiclePlan.fence_geo`) as fence list
    items: its exterior an inclusion polygon, each hole an exclusion one."""
    return fence_items(inclusion=[lat_lon(fence.exterior)],
                       exclusion=[lat_lon(hole) for hole in fence.holes])
