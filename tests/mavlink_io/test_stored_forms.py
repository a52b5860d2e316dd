"""Read-back verification against what each autopilot stores, not what was sent.

The scripted vehicle below keeps items the way ArduCopter 4.7 does (written here from
what a real ArduCopter SITL returned, issue 12: NaN yaw back as 0, DO_CHANGE_SPEED and
RTL back in frame 0, positions in GLOBAL_RELATIVE_ALT), independently of the client's
autopilot module.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from scripted_vehicle import Script, ScriptedVehicle

from mavlink_io.autopilots import autopilot_for
from mavlink_io.gcs import GroundStation
from mavlink_io.mission_items import readback_difference
from mavlink_io.types import MissionError, MissionItem, MissionResult

TAKEOFF, WAYPOINT, CHANGE_SPEED, RTL = 22, 16, 178, 20
QUAD, PLANE = 2, 1


def survey_items() -> list[MissionItem]:
    """The shape of a fleet survey mission (missions/coverage/build.py)."""
    items = [MissionItem(seq=0, command=TAKEOFF, frame=6, param4=math.nan,
                         latitude_e7=404547000, longitude_e7=-37503000, altitude_m=40.0),
             MissionItem(seq=1, command=CHANGE_SPEED, frame=2, param1=1.0, param2=8.0,
                         param3=-1.0)]
    for i in range(6):
        items.append(MissionItem(seq=len(items), command=WAYPOINT, frame=6, param4=math.nan,
                                 latitude_e7=404547000 + 900 * i, longitude_e7=-37503000 + 37 * i,
                                 altitude_m=40.0))
    items.append(MissionItem(seq=len(items), command=RTL, frame=2))
    return items


def arducopter_keeps(item: MissionItem) -> MissionItem:
    """What ArduCopter returned for each kind of survey item."""
    if item.seq == 0 and item.command == WAYPOINT and item.latitude_e7 == 0:
        return item  # the home slot
    if item.command in (TAKEOFF, WAYPOINT):
        return replace(item, frame=3, param4=0.0)
    return replace(item, frame=0)


def test_arducopter_stored_form_verifies_on_the_first_attempt():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, autopilot=3, vehicle_type=QUAD,
                            script=Script(storage=arducopter_keeps)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(survey_items(), attempts=3)
        assert report.verified and report.attempts == 1
        stored = sv.lists[0][1:]  # past the home slot
        assert stored[0].param4 == 0.0 and stored[1].frame == 0 and stored[-1].frame == 0


def test_a_real_difference_still_fails_the_read_back():
    def wrong_latitude(item: MissionItem) -> MissionItem:
        kept = arducopter_keeps(item)
        return replace(kept, latitude_e7=kept.latitude_e7 + 50) if item.seq == 4 else kept

    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, autopilot=3, vehicle_type=QUAD,
                            script=Script(storage=wrong_latitude)):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(MissionError) as info:
            v.mission.upload(survey_items(), attempts=2)
        assert info.value.result is MissionResult.VERIFY_MISMATCH
        assert "item 3: latitude_e7" in str(info.value)


def test_ardupilot_rules_from_ap_mission():
    ap = autopilot_for(3)
    wp = MissionItem(seq=0, command=WAYPOINT, frame=6, param1=2.7, param2=5.0, param3=3.0,
                     param4=math.nan, latitude_e7=1, longitude_e7=2, altitude_m=40.123)
    copter = ap.stored_form(wp, QUAD)
    assert (copter.frame, copter.param1, copter.param2, copter.param3, copter.param4) == \
        (3, 2.0, 0.0, 0.0, 0.0)
    assert copter.altitude_m == pytest.approx(40.12, abs=1e-5)  # whole centimetres
    plane = ap.stored_form(wp, PLANE)
    assert (plane.param1, plane.param2, plane.param3) == (0.0, 5.0, 3.0)
    rtl = ap.stored_form(MissionItem(seq=9, command=RTL, frame=2, latitude_e7=5), QUAD)
    assert (rtl.frame, rtl.latitude_e7) == (0, 0)
    land = ap.stored_form(MissionItem(seq=9, command=21, frame=6, param4=math.nan), QUAD)
    assert land.param4 == 1.0  # yaw direction flag: not negative -> 1
    speed = ap.stored_form(MissionItem(seq=1, command=CHANGE_SPEED, frame=2, param1=1.0,
                                       param2=8.5, param3=-1.0), QUAD)
    assert (speed.frame, speed.param1, speed.param2, speed.param3) == (0, 1.0, 8.5, -1.0)


def test_px4_rules_from_mavlink_mission():
    px4 = autopilot_for(12)
    wp = MissionItem(seq=0, command=WAYPOINT, frame=3, param1=1.0, param2=2.0, param3=7.0,
                     param4=-90.0, latitude_e7=1, longitude_e7=2, altitude_m=40.0)
    kept = px4.stored_form(wp, QUAD)
    assert (kept.frame, kept.param1, kept.param2, kept.param3) == (6, 1.0, 2.0, 0.0)
    assert kept.param4 == pytest.approx(270.0, abs=1e-4)  # wrap_2pi
    takeoff = px4.stored_form(MissionItem(seq=0, command=TAKEOFF, frame=6, param1=15.0,
                                          param4=math.nan), PLANE)
    assert takeoff.param1 == 0.0 and math.isnan(takeoff.param4)
    speed = MissionItem(seq=1, command=CHANGE_SPEED, frame=2, param1=1.0, param2=8.0,
                        param3=-1.0)
    assert px4.stored_form(speed, QUAD) == speed  # MAV_FRAME_MISSION: all params kept


def test_readback_difference_takes_exact_copies_and_stored_forms_only():
    ap = autopilot_for(3)
    sent = survey_items()
    stored = [ap.stored_form(it, QUAD) for it in sent]
    keep = lambda it: ap.stored_form(it, QUAD)  # noqa: E731
    assert readback_difference(sent, stored, keep) is None
    assert readback_difference(sent, sent, keep) is None  # a vehicle that keeps everything
    moved = [*stored[:3], replace(stored[3], altitude_m=41.0), *stored[4:]]
    assert "altitude_m" in readback_difference(sent, moved, keep)
