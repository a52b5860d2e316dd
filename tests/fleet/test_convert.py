from dataclasses import fields

from fleet.convert import to_plan_items, to_wire_items
from mavlink_io.types import MissionItem as WireItem
from missions.items import MissionItem as PlanItem


def test_items_convert_both_ways_losslessly():
    plan = [PlanItem.waypoint(seq=i, latitude_deg=40.1 + i * 1e-5, longitude_deg=-3.2,
                              relative_altitude_m=35.5 + i) for i in range(5)]
    back = to_plan_items(to_wire_items(plan))
    assert back == plan


def test_every_plan_field_exists_on_the_wire_item():
    wire = {f.name for f in fields(WireItem)}
    assert {f.name for f in fields(PlanItem)} <= wire
