"""Mission transfer against a scripted vehicle: every protocol corner the client must handle."""

from __future__ import annotations

import threading
import time

import pytest
from scripted_vehicle import Script, ScriptedVehicle

from mavlink_io.gcs import GroundStation
from mavlink_io.mission_items import fence_items, fence_polygons, rally_items
from mavlink_io.mission_transfer import TransferConfig
from mavlink_io.types import MissionError, MissionItem, MissionResult, MissionType

FAST = TransferConfig(count_timeout_s=0.1, item_timeout_s=0.3, ack_timeout_s=0.3, max_retries=3)


def waypoints(n: int) -> list[MissionItem]:
    return [MissionItem(seq=i, command=16, param1=0.5 * i, latitude_e7=473977419 + 37 * i,
                        longitude_e7=85455939 - 11 * i, altitude_m=40.0 + 0.1 * i)
            for i in range(n)]


@pytest.fixture
def gcs():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, transfer_config=FAST) as g:
        yield g


def vehicle_for(gcs: GroundStation, script: Script | None = None, **kw) -> ScriptedVehicle:
    return ScriptedVehicle(gcs.links[0].local_port, script=script or Script(), **kw)


def test_upload_verified_and_items_arrive_exactly(gcs):
    items = waypoints(30)
    with vehicle_for(gcs) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        seen = []
        report = v.mission.upload(items, progress=seen.append)
        assert report.verified and report.items == 30
        assert [it.latitude_e7 for it in sv.lists[0]] == [it.latitude_e7 for it in items]
        assert [it.altitude_m for it in sv.lists[0]] == pytest.approx([it.altitude_m for it in items])
        uploads = [p for p in seen if p.phase == "upload"]
        assert uploads[0].items_done == 0 and uploads[-1].items_done == 30
        assert all(p.items_total == 30 for p in uploads)
        assert any(p.phase == "verify" and p.items_done == 30 for p in seen)


def test_count_is_resent_until_requests_start(gcs):
    with vehicle_for(gcs, Script(ignore_counts=2)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(waypoints(5))
        # It ignored two counts and answered the third; on a loaded machine one more
        # may leave before its first request arrives (CI once counted 3 resends).
        assert report.verified
        assert sv.counts_seen >= 3 and 2 <= report.upload.resends <= sv.counts_seen


def test_legacy_request_is_answered_with_item_int(gcs):
    with vehicle_for(gcs, Script(legacy_requests=True)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        assert v.mission.upload(waypoints(6)).verified
        answers = {m.get_type() for m in sv.received if m.get_type().startswith("MISSION_ITEM")}
        assert answers == {"MISSION_ITEM_INT"}


def test_rerequested_items_resent_and_duplicated_frames_answered_once(gcs):
    script = Script(lose_first_arrival=frozenset({2, 5}),
                    duplicate_request_frames=frozenset({3, 7}))
    no_early = TransferConfig(count_timeout_s=0.1, item_timeout_s=0.3, early_resend=False)
    with vehicle_for(gcs, script) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(waypoints(10), verify=False, config=no_early)
        sent = [m.seq for m in sv.received if m.get_type() == "MISSION_ITEM_INT"]
        assert sorted(sent) == sorted([*range(10), 2, 5])  # 3 and 7 once each
        assert report.upload.items_resent == 2 and report.upload.ignored_messages >= 2
        assert report.upload.resends == 0


@pytest.mark.parametrize("lost", [{3}, {0, 9}])
def test_lost_items_are_resent_early_without_waiting_for_the_vehicle(gcs, lost):
    # The vehicle would re-request only after 5 s; the early re-send recovers at once.
    script = Script(lose_first_arrival=frozenset(lost), rerequest_after_s=5.0)
    with vehicle_for(gcs, script) as sv:  # PX4-like: the last item may be re-sent too
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        t0 = time.monotonic()
        report = v.mission.upload(waypoints(10))
        assert report.verified and time.monotonic() - t0 < 1.0
        assert report.upload.resends >= len(lost) and len(sv.lists[0]) == 10


@pytest.mark.parametrize("autopilot", [3, 12])
def test_lost_requests_recovered_by_sending_the_next_item_ahead(gcs, autopilot):
    # The vehicle's requests for 4, 7 and the last item vanish and it would ask again only
    # after 5 s: the item after the one last asked for goes out early instead.
    script = Script(lose_first_request=frozenset({4, 7, 9}), rerequest_after_s=5.0)
    with vehicle_for(gcs, script, autopilot=autopilot) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        t0 = time.monotonic()
        report = v.mission.upload(waypoints(10 if autopilot == 12 else 9))
        assert report.verified and time.monotonic() - t0 < 1.0
        user, _ = v.autopilot.from_vehicle_list(sv.lists[0], MissionType.MISSION)
        assert [it.latitude_e7 for it in user] == [it.latitude_e7 for it in
                                                    waypoints(10 if autopilot == 12 else 9)]


def test_last_item_not_resent_unasked_to_ardupilot(gcs):
    script = Script(drop_final_ack=True, rerequest_after_s=5.0)
    with vehicle_for(gcs, script, autopilot=3) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(waypoints(4))
        assert report.upload.ack_missing and report.verified
        last = [m for m in sv.received if m.get_type() == "MISSION_ITEM_INT" and m.seq == 4]
        assert len(last) == 1


def test_stray_messages_of_other_types_are_ignored(gcs):
    with vehicle_for(gcs, Script(stray_messages=True)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(waypoints(5))
        assert report.verified and report.upload.ignored_messages >= 2
        assert len(sv.lists[0]) == 5


@pytest.mark.parametrize("result", [MissionResult.NO_SPACE, MissionResult.DENIED,
                                    MissionResult.UNSUPPORTED_FRAME, MissionResult.UNSUPPORTED,
                                    MissionResult.INVALID_PARAM5_X, MissionResult.ERROR,
                                    MissionResult.OPERATION_CANCELLED])
def test_every_ack_error_becomes_its_own_mission_error(gcs, result):
    with vehicle_for(gcs, Script(error_at_item=(2, int(result)))):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(MissionError) as info:
            v.mission.upload(waypoints(4))
        assert info.value.result is result
        assert f"MAV_MISSION_{result.name}" in str(info.value) and "\n" not in str(info.value)


def test_error_on_count_is_reported(gcs):
    with vehicle_for(gcs, Script(count_ack=int(MissionResult.NO_SPACE))):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(MissionError, match="no space"):
            v.mission.upload(waypoints(3))


def test_invalid_sequence_mid_transfer_fails_only_if_the_vehicle_stops(gcs):
    with vehicle_for(gcs, Script(error_at_item=(1, int(MissionResult.INVALID_SEQUENCE)))):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        t0 = time.monotonic()
        with pytest.raises(MissionError) as info:
            v.mission.upload(waypoints(3))
        assert info.value.result is MissionResult.INVALID_SEQUENCE
        assert time.monotonic() - t0 < 3.0


def test_silent_vehicle_times_out_within_the_configured_retries(gcs):
    with vehicle_for(gcs, Script(silent=True)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        t0 = time.monotonic()
        with pytest.raises(MissionError) as info:
            v.mission.upload(waypoints(3))
        assert info.value.result is MissionResult.TIMEOUT
        assert time.monotonic() - t0 < 1.0  # 1 + 3 retries of 0.1 s
        assert sum(m.get_type() == "MISSION_COUNT" for m in sv.received) == FAST.max_retries + 1


def test_lost_final_ack_is_settled_by_read_back(gcs):
    with vehicle_for(gcs, Script(drop_final_ack=True)):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        report = v.mission.upload(waypoints(4), verify=False)
        assert report.upload.ack_missing and report.verified


def test_read_back_mismatch_is_verify_mismatch(gcs):
    with vehicle_for(gcs, Script(corrupt_readback_seq=2)):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(MissionError) as info:
            v.mission.upload(waypoints(4))
        assert info.value.result is MissionResult.VERIFY_MISMATCH
        assert "item 2" in str(info.value) and "latitude_e7" in str(info.value)


def test_cancel_sends_cancelled_ack_and_raises(gcs):
    with vehicle_for(gcs, Script(rerequest_after_s=10.0, silent=False)) as sv:
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        sv.script.silent = True  # the vehicle stalls after the count
        threading.Timer(0.15, v.mission.cancel).start()
        with pytest.raises(MissionError) as info:
            v.mission.upload(waypoints(4), config=TransferConfig(count_timeout_s=2.0))
        assert info.value.result is MissionResult.OPERATION_CANCELLED
        time.sleep(0.05)
        acks = [m for m in sv.received if m.get_type() == "MISSION_ACK"]
        assert acks and acks[-1].type == MissionResult.OPERATION_CANCELLED


def test_ardupilot_home_slot_added_on_upload_and_removed_on_download(gcs):
    with vehicle_for(gcs, autopilot=3) as sv:  # MAV_AUTOPILOT_ARDUPILOTMEGA
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        assert v.autopilot.name == "ardupilot"
        items = waypoints(5)
        assert v.mission.upload(items).verified
        assert len(sv.lists[0]) == 6 and sv.lists[0][1].latitude_e7 == items[0].latitude_e7
        back = v.mission.download()
        assert [b.latitude_e7 for b in back] == [it.latitude_e7 for it in items]
        assert v.home_item is not None


def test_fence_and_rally_lists_and_clear(gcs):
    boundary = [(47.0, 8.0), (47.0, 8.01), (47.01, 8.01), (47.01, 8.0)]
    no_fly = [(47.004, 8.004), (47.004, 8.006), (47.006, 8.005)]
    fence = fence_items(inclusion=[boundary], exclusion=[no_fly])
    with vehicle_for(gcs, autopilot=3) as sv:  # ArduPilot: no home slot outside MISSION
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        assert v.fence.upload(fence).verified
        assert v.rally.upload(rally_items([(47.005, 8.0, 30.0)])).verified
        assert len(sv.lists[MissionType.FENCE]) == 7 and len(sv.lists[MissionType.RALLY]) == 1
        inclusion, exclusion = fence_polygons(v.fence.download())
        assert inclusion == [boundary] and exclusion == [no_fly]
        v.fence.clear()
        assert sv.lists[MissionType.FENCE] == [] and v.fence.download() == []


def test_empty_upload_and_bad_items_are_clear_errors(gcs):
    with vehicle_for(gcs):
        v = gcs.wait_for_vehicle(1, timeout_s=3)
        assert v.mission.upload([]).verified
        with pytest.raises(ValueError, match="FENCE item in a MISSION list"):
            v.mission.upload(fence_items(inclusion=[[(47, 8), (47, 8.1), (47.1, 8)]]))
        with pytest.raises(ValueError, match="outside -90..90"):
            v.mission.upload([MissionItem(0, 16, latitude_e7=950000000)])
