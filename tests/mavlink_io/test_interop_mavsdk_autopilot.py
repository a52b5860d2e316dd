"""Our client against a third-party autopilot: MAVSDK's mission_raw_server (C++ MAVSDK 4)."""

from __future__ import annotations

import math

import pytest
from mavsdk_peers import MavsdkAutopilot

from mavlink_io.gcs import GroundStation
from mavlink_io.mission_items import fence_items, item_difference, rally_items
from mavlink_io.types import MissionItem, MissionType

pytestmark = pytest.mark.interop


def survey_items(n: int) -> list[MissionItem]:
    """Awkward values on purpose: negative coordinates, float32-inexact params, NaN yaw."""
    out = [MissionItem(seq=0, command=22, frame=3, param4=math.nan, altitude_m=35.5)]
    for i in range(1, n):
        out.append(MissionItem(seq=i, command=16, frame=3, param1=0.1 * i, param2=2.5,
                               latitude_e7=-338688000 + 123 * i, longitude_e7=1512093000 - 71 * i,
                               altitude_m=35.5 + i / 7.0, autocontinue=i % 5 != 0))
    return out


def as_item(mavsdk_item, mission_type: MissionType) -> MissionItem:
    return MissionItem(seq=mavsdk_item.seq, command=mavsdk_item.command, frame=mavsdk_item.frame,
                       param1=mavsdk_item.param1, param2=mavsdk_item.param2,
                       param3=mavsdk_item.param3, param4=mavsdk_item.param4,
                       latitude_e7=mavsdk_item.x, longitude_e7=mavsdk_item.y,
                       altitude_m=mavsdk_item.z, autocontinue=bool(mavsdk_item.autocontinue),
                       mission_type=mission_type)


@pytest.fixture
def gcs_and_autopilot():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.5) as gcs, \
            MavsdkAutopilot(gcs.links[0].local_port, system_id=3) as autopilot:
        yield gcs, gcs.wait_for_vehicle(3, timeout_s=5), autopilot


def test_mission_arrives_intact_at_mavsdk_and_reads_back(gcs_and_autopilot):
    _gcs, vehicle, autopilot = gcs_and_autopilot
    items = survey_items(200)
    report = vehicle.mission.upload(items)
    assert report.verified and report.items == 200
    (result, received), = autopilot.wait_received(1)
    assert result.name == "SUCCESS"
    assert len(received) == len(items)
    for sent, got in zip(items, received, strict=True):
        assert got.mission_type == MissionType.MISSION
        assert item_difference(sent, as_item(got, MissionType.MISSION)) is None


def test_fence_and_rally_arrive_intact_at_mavsdk(gcs_and_autopilot):
    _gcs, vehicle, autopilot = gcs_and_autopilot
    boundary = [(-33.87, 151.20), (-33.87, 151.21), (-33.86, 151.21), (-33.86, 151.20)]
    no_fly = [(-33.866, 151.204), (-33.866, 151.206), (-33.864, 151.205)]
    fence = fence_items(inclusion=[boundary], exclusion=[no_fly])
    assert vehicle.fence.upload(fence).verified
    vehicle.rally.upload(rally_items([(-33.865, 151.20, 25.0)]), verify=False)
    received = autopilot.wait_received(2)
    assert [r.name for r, _ in received] == ["SUCCESS", "SUCCESS"]
    (_, fence_got), (_, rally_got) = received
    assert [g.mission_type for g in fence_got] == [MissionType.FENCE] * 7
    assert [g.command for g in fence_got] == [5001] * 4 + [5002] * 3
    assert [g.param1 for g in fence_got] == [4.0] * 4 + [3.0] * 3
    for sent, got in zip(fence, fence_got, strict=True):
        assert item_difference(sent, as_item(got, MissionType.FENCE)) is None
    assert rally_got[0].mission_type == MissionType.RALLY and rally_got[0].command == 5100


def test_500_items_upload_fast(gcs_and_autopilot):
    _gcs, vehicle, autopilot = gcs_and_autopilot
    report = vehicle.mission.upload(survey_items(500), verify=False)
    (result, received), = autopilot.wait_received(1)
    assert result.name == "SUCCESS" and [it.seq for it in received] == list(range(500))
    # An early re-send on a scheduling hiccup is harmless (MAVSDK drops the duplicate),
    # but they stay a minority even on a loaded machine (56 of 500, 11 %, once in CI's
    # six workers on two cores; a runaway timer would re-send every item); the upload's
    # speed is measured by tools/bench_upload.py, not timed here.
    assert report.upload.items_resent == 0 and report.upload.resends <= 0.25 * 500
