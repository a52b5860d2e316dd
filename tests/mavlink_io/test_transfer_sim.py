"""Our client against the simulated vehicle under every link fault: uploads stay verified,
nothing lost and nothing extra; reboots, refusals, outages and signing give the right
outcome; both autopilot flavours."""

from __future__ import annotations

import pytest

from mavlink_io.gcs import GroundStation, VehicleNotFoundError
from mavlink_io.links import wait_until
from mavlink_io.mission_transfer import TransferConfig
from mavlink_io.signing import signing_for_link
from mavlink_io.sim import MissionServerSettings, SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.types import MissionError, MissionItem, MissionResult, MissionType

FLAVOURS = ["ardupilot", "px4"]
QUIET = TelemetryRates(global_position_int_hz=1.0, attitude_hz=0.0, vfr_hud_hz=0.0,
                       sys_status_hz=0.0, battery_status_hz=0.0, gps_raw_int_hz=0.0,
                       extended_sys_state_hz=0.0, mission_current_hz=1.0, home_position_hz=0.0)
FAST = TransferConfig(count_timeout_s=0.2, item_timeout_s=0.3, ack_timeout_s=0.3, max_retries=1)
# Retries that outlast the 1 s between GLOBAL_POSITION_INTs (the reboot's evidence).
PATIENT = TransferConfig(count_timeout_s=0.2, item_timeout_s=0.5, ack_timeout_s=0.5,
                         max_retries=4)


def survey(n: int, home: tuple[float, float, float]) -> list[MissionItem]:
    lat0, lon0 = round(home[0] * 1e7), round(home[1] * 1e7)
    items = [MissionItem(seq=0, command=22, altitude_m=25.0)]  # takeoff
    for i in range(1, n):
        row, col = divmod(i, 10)
        items.append(MissionItem(seq=i, command=16, param2=1.5 + i / 1000,
                                 latitude_e7=lat0 + 900 * row,
                                 longitude_e7=lon0 + 900 * (col if row % 2 == 0 else 9 - col),
                                 altitude_m=25.0 + i / 3.0))
    return items


def stored_user_items(sim: SimVehicle) -> list[MissionItem]:
    """What the vehicle holds, as user items (ArduPilot's home slot dropped)."""
    user, _home = sim.autopilot.from_vehicle_list(sim.mission(), MissionType.MISSION)
    return user


def holds(sim: SimVehicle, sent: list[MissionItem]) -> bool:
    """Whether the vehicle holds exactly ``sent``, as its firmware stores items (ArduPilot
    keeps only some params, in whole centimetres: AP_Mission.cpp)."""
    from mavlink_io.mission_items import readback_difference

    vehicle_type = sim.config.vehicle_type
    return readback_difference(sent, stored_user_items(sim),
                               lambda i: sim.autopilot.stored_form(i, vehicle_type)) is None


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("fault", [
    {"loss_rate": 0.2}, {"duplicate_rate": 0.3}, {"reorder_rate": 0.2}, {"latency_s": 0.004},
], ids=["loss20", "dup30", "reorder20", "latency4ms"])
def test_upload_verified_under_link_faults(flavour, fault):
    cfg = SimVehicleConfig(autopilot=flavour, telemetry=QUIET, seed=11)
    with SimVehicle(cfg) as sim, GroundStation(sim.connection_string) as gcs:
        vehicle = gcs.wait_for_vehicle(1, timeout_s=5)
        items = survey(40, cfg.home)
        sim.faults.set(**fault)
        # Three attempts, as `fleet run` makes: with 20 % loss both ways ArduPilot may
        # answer a re-sent last item with MAV_MISSION_ERROR (GCS_Common.cpp: an item
        # outside an upload), which fails that attempt; the next one goes through.
        report = vehicle.mission.upload(items, attempts=3)
        assert report.verified
        sim.faults.clear()
        assert holds(sim, items)  # nothing lost, nothing extra
        assert sim.errors == []


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_reboot_mid_upload_is_named_and_a_second_attempt_succeeds(flavour):
    cfg = SimVehicleConfig(autopilot=flavour, telemetry=QUIET)
    with SimVehicle(cfg) as sim, GroundStation(sim.connection_string,
                                               transfer_config=FAST) as gcs:
        vehicle = gcs.wait_for_vehicle(1, timeout_s=5)
        # A time since boot to compare with (GLOBAL_POSITION_INT carries it), well past
        # the tolerance for reordered frames.
        assert wait_until(lambda: (vehicle.boot.time_boot_ms or 0) > 700, 5.0)
        items = survey(40, cfg.home)
        sim.faults.reboot(keep_mission=False, down_s=0.2, on_upload_seq=15)
        with pytest.raises(MissionError) as info:
            vehicle.mission.upload(items, config=PATIENT)
        # The rebooted vehicle forgot the transfer: its time since boot starts again.
        assert info.value.result is MissionResult.VEHICLE_REBOOTED
        assert "uploading 40 mission items to vehicle 1" in str(info.value)
        assert "the vehicle rebooted during the transfer; retry the upload" in str(info.value)
        assert vehicle.boot.reboots == 1
        assert wait_until(lambda: (vehicle.boot.time_boot_ms or 0) > 700, 5.0)
        sim.faults.reboot(keep_mission=False, down_s=0.2, on_upload_seq=15)
        report = vehicle.mission.upload(items, attempts=2)
        assert report.verified and report.attempts == 2
        assert holds(sim, items)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_vehicle_refusals_become_specific_errors(flavour):
    settings = MissionServerSettings(mission_capacity=30)
    cfg = SimVehicleConfig(autopilot=flavour, telemetry=QUIET, mission_server=settings)
    with SimVehicle(cfg) as sim, GroundStation(sim.connection_string) as gcs:
        vehicle = gcs.wait_for_vehicle(1, timeout_s=5)
        with pytest.raises(MissionError) as info:
            vehicle.mission.upload(survey(40, cfg.home))
        assert info.value.result is MissionResult.NO_SPACE
        bad_frame = [MissionItem(seq=0, command=16, frame=1, latitude_e7=1, longitude_e7=1)]
        with pytest.raises(MissionError) as info:
            vehicle.mission.upload(bad_frame)
        assert info.value.result is MissionResult.UNSUPPORTED_FRAME
        assert vehicle.mission.upload(survey(20, cfg.home)).verified  # still usable


def test_vehicle_that_disappears_is_lost_and_comes_back():
    cfg = SimVehicleConfig(autopilot="px4", telemetry=QUIET.with_changes(heartbeat_hz=5.0))
    with SimVehicle(cfg) as sim, GroundStation(sim.connection_string, lost_after_s=0.8) as gcs:
        events = []
        gcs.add_listener(lambda e: events.append(e.kind))
        vehicle = gcs.wait_for_vehicle(1, timeout_s=5)
        sim.faults.outage(1.6)
        assert wait_until(lambda: vehicle.lost, 2.5)
        assert wait_until(lambda: not vehicle.lost, 3.0)
        # "discovered" may come before the listener is added (the first heartbeat races
        # add_listener: CI once saw only lost, back); lost, then back, is the point here.
        seen = [e for e in events if e != "discovered"]
        assert seen[0] == "lost" and seen[-1] == "back"
        assert vehicle.mission.upload(survey(10, cfg.home)).verified


def test_signed_link_with_the_simulator_and_unsigned_client_refused():
    key = bytes(range(100, 132))
    cfg = SimVehicleConfig(autopilot="ardupilot", telemetry=QUIET, signing_key=key)
    with SimVehicle(cfg) as sim:
        with GroundStation(sim.connection_string, signing=signing_for_link(key)) as gcs:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=5)
            assert vehicle.mission.upload(survey(20, cfg.home)).verified
            assert gcs.links[0].stats.signing_rejected == 0
        # Our unsigned heartbeats are refused, so the vehicle never learns to answer us.
        with GroundStation(sim.connection_string, heartbeat_period_s=0.1) as unsigned, \
                pytest.raises(VehicleNotFoundError):
            unsigned.wait_for_vehicle(1, timeout_s=0.7)
        assert sim.link_stats().unsigned_rejected >= 5


def test_eight_vehicles_upload_at_once_all_verified():
    configs = [SimVehicleConfig(system_id=i, autopilot=FLAVOURS[i % 2], telemetry=QUIET)
               for i in range(1, 9)]
    sims = [SimVehicle(c).start() for c in configs]
    try:
        with GroundStation([s.connection_string for s in sims]) as gcs:
            gcs.wait_for_vehicles(8, timeout_s=5)
            plans = {c.system_id: survey(100, c.home) for c in configs}
            results = gcs.upload_missions(plans)
            assert sorted(results) == list(range(1, 9))
            assert all(not isinstance(r, Exception) and r.verified for r in results.values())
            for sim, c in zip(sims, configs, strict=True):
                assert holds(sim, plans[c.system_id])
    finally:
        for s in sims:
            s.close()
