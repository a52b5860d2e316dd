"""The client's model of what an autopilot stores and the simulator's copy of the firmware
were written apart, each from the firmware's source (AP_Mission.cpp, mavlink_mission.cpp).
They must agree on every item our planner emits, or a mission the real autopilot keeps
would fail verification (or the simulator would hide a real mismatch). One of them was
wrong for NAV_LAND's param4 (AP_Mission.cpp: ``packet.param4 = loiter_ccw ? -1 : 1``)
until this test compared them."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mavlink_io.autopilots import autopilot_named
from mavlink_io.mission_items import item_difference
from mavlink_io.sim.storage import stored_item
from mavlink_io.types import MissionItem

QUAD, PLANE = 2, 1  # MAV_TYPE_QUADROTOR, MAV_TYPE_FIXED_WING
NAN = math.nan


def _items() -> list[MissionItem]:
    """Every command the planner writes (missions/coverage/build.py, wing_paths.py), with
    the params it writes, plus the awkward values (NaN yaw, negative radii, fractions)."""
    located = dict(latitude_e7=404500123, longitude_e7=-37500456, altitude_m=40.123)
    raw = [
        (16, 6, (0.0, 0.0, 0.0, NAN), located),            # NAV_WAYPOINT, yaw unchanged
        (16, 3, (2.0, 5.0, 0.0, 0.0), located),            # with a hold and an acceptance radius
        (16, 6, (0.0, 5.7, 0.0, NAN), located),            # PX4's acceptance radius (not a float32)
        (17, 6, (0.0, 0.0, -60.0, NAN), located),          # NAV_LOITER_UNLIM counter-clockwise
        (17, 6, (0.0, 0.0, 75.5, NAN), located),
        (19, 6, (30.0, 0.0, 1.0, 0.0), located),           # NAV_LOITER_TIME
        (20, 2, (0.0, 0.0, 0.0, 0.0), {}),                 # NAV_RETURN_TO_LAUNCH
        (21, 6, (0.0, 0.0, 0.0, NAN), located),            # NAV_LAND, yaw unchanged
        (21, 6, (0.0, 0.0, 0.0, -1.0), located),
        (22, 6, (15.0, 0.0, 0.0, NAN), located),           # NAV_TAKEOFF with a pitch
        (178, 2, (1.0, 8.5, -1.0, 0.0), {}),               # DO_CHANGE_SPEED
        (189, 6, (0.0, 0.0, 0.0, 0.0), located),           # DO_LAND_START
        (206, 2, (12.5, 0.0, 1.0, 0.0), {}),               # DO_SET_CAM_TRIGG_DIST
    ]
    return [MissionItem(seq=i + 1, command=c, frame=f, param1=p[0], param2=p[1], param3=p[2],
                        param4=p[3], **loc) for i, (c, f, p, loc) in enumerate(raw)]


@pytest.mark.parametrize("autopilot,vehicle_type", [("ardupilot", QUAD),
                                                    ("ardupilot", PLANE),
                                                    ("px4", QUAD)])
def test_client_and_simulator_agree_on_what_the_autopilot_stores(autopilot, vehicle_type):
    client = autopilot_named(autopilot)
    for item in _items():
        expected = client.stored_form(item, vehicle_type)
        simulated = stored_item(autopilot, vehicle_type, item)
        assert item_difference(expected, simulated) is None, (
            f"{autopilot} type {vehicle_type} command {item.command}: client expects "
            f"{expected}, simulator stores {simulated}")


def test_nav_land_reads_back_its_direction_not_its_yaw():
    land = next(i for i in _items() if i.command == 21)
    for model in (autopilot_named("ardupilot").stored_form(land, PLANE),
                  stored_item("ardupilot", PLANE, land)):
        assert model.param4 == 1.0


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_client_and_simulator_agree_on_what_the_autopilot_stores_of_a_fence(autopilot):
    """The geofence the planner writes (fleet.convert.to_fence_items: an inclusion and an
    exclusion polygon) read back as the firmware rebuilds it: ArduPlane SITL returned
    autocontinue 0 for every vertex sent with 1, and the fence failed verification until
    the client knew (MissionItemProtocol_Fence.cpp)."""
    from mavlink_io.mission_items import fence_items, readback_difference
    from mavlink_io.sim.storage import stored_fence_item

    items = fence_items(inclusion=[[(40.45, -3.75), (40.46, -3.75), (40.46, -3.74)]],
                        exclusion=[[(40.452, -3.748), (40.453, -3.748), (40.453, -3.747),
                                    (40.452, -3.747)]])
    client = autopilot_named(autopilot)
    simulated = [stored_fence_item(autopilot, item) for item in items]
    assert all(not s.autocontinue for s in simulated)
    assert [s.param1 for s in simulated] == [3.0] * 3 + [4.0] * 4
    for item, stored in zip(items, simulated, strict=True):
        assert item_difference(client.stored_form(item, PLANE), stored) is None
    # What the upload checks: the read-back is what the autopilot stores of what was sent,
    assert readback_difference(items, simulated,
                               lambda it: client.stored_form(it, PLANE)) is None
    # and a moved vertex still fails it.
    moved = [*simulated[:2], replace(simulated[2], latitude_e7=simulated[2].latitude_e7 + 50),
             *simulated[3:]]
    assert "latitude_e7" in str(readback_difference(items, moved,
                                                    lambda it: client.stored_form(it, PLANE)))
