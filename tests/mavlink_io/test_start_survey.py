"""The start sequence per autopilot, with temporary refusals retried and final ones quoted."""

from __future__ import annotations

import pytest
from quiet_autopilot import QuietAutopilot, Refusal

from mavlink_io.commands import CommandConfig, CommandError, CommandResult
from mavlink_io.gcs import GroundStation

QUICK = CommandConfig(ack_timeout_s=0.2, retries=2)
ARM, SET_MODE, MISSION_START = 400, 176, 300
FAILED, TEMPORARILY_REJECTED = 4, 1


@pytest.fixture
def station():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, command_config=QUICK,
                       request_telemetry=False) as gcs:
        yield gcs


def start_commands(sv: QuietAutopilot) -> list[tuple[int, float, float]]:
    return [c for c in sv.commands_seen if c[0] in (ARM, SET_MODE, MISSION_START)]


def test_arducopter_arms_in_guided_then_starts_the_mission(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert v.action.start_survey(timeout_s=5) == ["mode GUIDED", "arm", "mission start"]
        # DO_SET_MODE custom mode 4 is GUIDED on Copter; MISSION_START with params 0, 0.
        assert start_commands(sv) == [(SET_MODE, 1.0, 4.0), (ARM, 1.0, 0.0),
                                      (MISSION_START, 0.0, 0.0)]


def test_arduplane_arms_in_auto(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=1) as sv:
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert v.action.start_survey(timeout_s=5) == ["mode AUTO", "arm"]
        assert start_commands(sv) == [(SET_MODE, 1.0, 10.0), (ARM, 1.0, 0.0)]  # Plane AUTO=10


def test_px4_arms_in_mission_mode_then_starts_it(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=12, vehicle_type=2) as sv:
        v = station.wait_for_vehicle(1, timeout_s=3)
        assert v.action.start_survey(timeout_s=5) == ["mode MISSION", "arm", "mission start"]
        assert start_commands(sv) == [(SET_MODE, 1.0, 4.0), (ARM, 1.0, 0.0),  # main mode AUTO
                                      (MISSION_START, 0.0, 0.0)]


def test_temporary_refusals_are_retried_until_accepted(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.refusals[ARM] = [Refusal(TEMPORARILY_REJECTED),
                                  Refusal(FAILED, "PreArm: Need 3D Fix")]
        v = station.wait_for_vehicle(1, timeout_s=3)
        v.action.start_survey(timeout_s=10, retry_every_s=0.2)
        assert [c[0] for c in start_commands(sv)] == [SET_MODE, ARM, ARM, ARM, MISSION_START]
        assert sv.armed


def test_a_final_refusal_quotes_the_vehicle(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.refusals[ARM] = [Refusal(FAILED, "Arm: AUTO mode not armable")]
        v = station.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(CommandError) as info:
            v.action.start_survey(timeout_s=10, retry_every_s=0.2)
        assert info.value.result is CommandResult.FAILED
        assert "vehicle 1: arm refused (FAILED): Arm: AUTO mode not armable" in str(info.value)
        assert [c[0] for c in start_commands(sv)] == [SET_MODE, ARM]  # not retried


def test_temporary_refusals_give_up_at_the_deadline(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.refusals[ARM] = [Refusal(TEMPORARILY_REJECTED)] * 50
        v = station.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(CommandError, match=r"arm refused \(TEMPORARILY_REJECTED\)"):
            v.action.start_survey(timeout_s=1.0, retry_every_s=0.2)
        assert 2 <= len([c for c in start_commands(sv) if c[0] == ARM]) < 50


def test_a_refused_mission_start_disarms_again(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.refusals[MISSION_START] = [Refusal(FAILED, "Auto: Missing Takeoff Cmd")]
        v = station.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(CommandError, match=r"mission start refused \(FAILED\): Auto: "
                                               "Missing Takeoff Cmd"):
            v.action.start_survey(timeout_s=5)
        assert start_commands(sv)[-1] == (ARM, 0.0, 0.0) and not sv.armed


def test_a_plain_arm_refusal_quotes_the_vehicle_too(station):
    with QuietAutopilot(station.links[0].local_port, autopilot=3, vehicle_type=2) as sv:
        sv.state.refusals[ARM] = [Refusal(FAILED, "PreArm: Throttle below failsafe")]
        v = station.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(CommandError) as info:
            v.action.arm()
        assert info.value.status_texts == ("PreArm: Throttle below failsafe",)
        assert "arm refused (FAILED): PreArm: Throttle below failsafe" in str(info.value)


def test_which_ardupilot_refusals_are_temporary():
    from mavlink_io.autopilots import autopilot_for

    ap = autopilot_for(3)
    assert ap.refusal_is_temporary(FAILED, ["Arm: Gyros inconsistent"])  # seen on ArduPlane SITL
    assert ap.refusal_is_temporary(FAILED, ["PreArm: AHRS: waiting for home"])
    assert ap.refusal_is_temporary(TEMPORARILY_REJECTED, [])
    assert not ap.refusal_is_temporary(FAILED, ["Arm: AUTO mode not armable"])
    assert not ap.refusal_is_temporary(FAILED, [])
    assert not ap.refusal_is_temporary(3, ["PreArm: Need 3D Fix"])  # UNSUPPORTED is final


@pytest.mark.parametrize(("autopilot", "vehicle_type", "steps"), [
    ("ardupilot", 2, ["mode GUIDED", "arm", "mission start"]),
    ("ardupilot", 1, ["mode AUTO", "arm"]),
    ("px4", 2, ["mode MISSION", "arm", "mission start"]),
])
def test_the_simulator_takes_off_on_each_start_sequence(autopilot, vehicle_type, steps):
    from mavlink_io.sim import SimVehicle, SimVehicleConfig
    from mavlink_io.types import MissionItem

    home = (40.4547, -3.7503, 600.0)
    sim = SimVehicle(SimVehicleConfig(system_id=3, autopilot=autopilot, home=home,
                                      vehicle_type=vehicle_type, time_scale=20.0)).start()
    try:
        with GroundStation(sim.connection_string, heartbeat_period_s=0.2) as gcs:
            v = gcs.wait_for_vehicle(3, timeout_s=5)
            v.wait_ready(10)
            lat, lon = int(home[0] * 1e7), int(home[1] * 1e7)
            items = [MissionItem(seq=0, command=22, frame=6, latitude_e7=lat, longitude_e7=lon,
                                 altitude_m=30.0),
                     MissionItem(seq=1, command=16, frame=6, latitude_e7=lat + 20000,
                                 longitude_e7=lon, altitude_m=30.0),
                     MissionItem(seq=2, command=20, frame=2)]
            assert v.mission.upload(items).verified
            assert v.action.start_survey(timeout_s=10) == steps
            assert v.telemetry.wait_for(lambda t: t.position is not None
                                        and t.position.relative_altitude_m > 5, 10)
    finally:
        sim.close()
