"""Commands with acknowledgement and retries, against MAVSDK's action server and a scripted
vehicle; mode encodings of both autopilot modules."""

from __future__ import annotations

import time

import pytest
from mavsdk.plugins.action_server.action_server import AllowableFlightModes, FlightMode
from mavsdk_peers import MavsdkAutopilot
from scripted_vehicle import Script, ScriptedVehicle

from mavlink_io.autopilots import FlightIntent, UnknownModeError, autopilot_for
from mavlink_io.autopilots.px4 import pack_custom_mode
from mavlink_io.commands import CommandConfig, CommandError, CommandResult
from mavlink_io.gcs import GroundStation
from mavlink_io.links import wait_until

QUICK = CommandConfig(ack_timeout_s=0.1, retries=3)


@pytest.fixture
def mavsdk_vehicle():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.5) as gcs, \
            MavsdkAutopilot(gcs.links[0].local_port, system_id=9,
                            servers=("action",)) as autopilot:
        events = []
        server = autopilot.action
        server.subscribe_arm_disarm(lambda r, d, _u: events.append(("arm", r.name, d.arm)))
        server.subscribe_flight_mode_change(lambda r, d, _u: events.append(("mode", r.name, d)))
        server.subscribe_takeoff(lambda r, d, _u: events.append(("takeoff", r.name, d)))
        yield gcs.wait_for_vehicle(9, timeout_s=5), server, events


@pytest.mark.interop
def test_arm_rejected_then_accepted_by_mavsdk(mavsdk_vehicle):
    vehicle, server, events = mavsdk_vehicle
    with pytest.raises(CommandError) as info:
        vehicle.action.arm()
    assert info.value.result is CommandResult.TEMPORARILY_REJECTED
    assert "MAV_CMD_COMPONENT_ARM_DISARM" in str(info.value)
    server.set_armable(True, True)
    vehicle.action.arm()
    # MAVSDK reports on its own callback thread: the refusal may be logged after this.
    assert wait_until(lambda: ("arm", "SUCCESS", True) in events, 2.0)
    assert wait_until(lambda: vehicle.telemetry.armed, 2.0)


@pytest.mark.interop
def test_px4_mode_encoding_understood_by_mavsdk(mavsdk_vehicle):
    vehicle, server, events = mavsdk_vehicle
    assert vehicle.autopilot.name == "px4"  # MAV_AUTOPILOT_GENERIC follows PX4's conventions
    server.set_allowable_flight_modes(AllowableFlightModes(*([True] * 7)))
    vehicle.action.set_intent(FlightIntent.MISSION)
    vehicle.action.set_mode("RTL")
    assert wait_until(lambda: len([e for e in events if e[0] == "mode"]) == 2, 2.0)
    assert [e for e in events if e[0] == "mode"] == [
        ("mode", "SUCCESS", FlightMode.MISSION), ("mode", "SUCCESS", FlightMode.RETURN_TO_LAUNCH)]
    assert wait_until(lambda: vehicle.telemetry.mode == "RTL", 2.0)


@pytest.mark.interop
def test_takeoff_accepted_by_mavsdk(mavsdk_vehicle):
    vehicle, server, events = mavsdk_vehicle
    server.set_allow_takeoff(True)
    vehicle.action.takeoff(altitude_m=25.0)
    assert wait_until(lambda: ("takeoff", "SUCCESS", True) in events, 2.0)
    with pytest.raises(ValueError, match="takeoff altitude must be > 0"):
        vehicle.action.takeoff(altitude_m=0.0)


def test_unacknowledged_command_is_retried_with_confirmation_then_times_out():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, command_config=QUICK) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, script=Script(command_silent=True)) as sv:
        vehicle = gcs.wait_for_vehicle(1, timeout_s=3)
        t0 = time.monotonic()
        with pytest.raises(CommandError) as info:
            vehicle.action.return_to_launch()
        assert info.value.result is CommandResult.TIMEOUT
        assert time.monotonic() - t0 < 1.0
        sent = [m for m in sv.received if m.get_type() == "COMMAND_LONG"]
        assert [m.confirmation for m in sent] == [0, 1, 2, 3]
        assert {m.command for m in sent} == {20}  # MAV_CMD_NAV_RETURN_TO_LAUNCH


@pytest.mark.parametrize("result", [CommandResult.DENIED, CommandResult.UNSUPPORTED,
                                    CommandResult.FAILED])
def test_each_refusal_is_its_own_command_error(result):
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, command_config=QUICK) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, autopilot=3,
                            script=Script(command_result=int(result))) as sv:
        vehicle = gcs.wait_for_vehicle(1, timeout_s=3)
        with pytest.raises(CommandError) as info:
            vehicle.action.set_mode("AUTO")
        assert info.value.result is result and f"MAV_RESULT_{result.name}" in str(info.value)
        sent = [m for m in sv.received if m.get_type() == "COMMAND_LONG"]
        assert len(sent) == 1  # a refusal is an answer: no retry
        # ArduPilot's encoding: custom mode enabled, AUTO is Copter custom_mode 3.
        assert (sent[0].command, sent[0].param1, sent[0].param2) == (176, 1.0, 3.0)


def test_start_mission_and_set_current_item_use_the_vehicle_numbering():
    with GroundStation("udpin:127.0.0.1:0", heartbeat_period_s=0.2, command_config=QUICK) as gcs, \
            ScriptedVehicle(gcs.links[0].local_port, autopilot=3) as sv:  # ArduPilot: home slot
        vehicle = gcs.wait_for_vehicle(1, timeout_s=3)
        vehicle.action.start_mission(first_index=4)
        sent = [(m.command, m.param1) for m in sv.received if m.get_type() == "COMMAND_LONG"]
        assert sent == [(224, 5.0), (300, 0.0)]  # DO_SET_MISSION_CURRENT seq 5, MISSION_START


def test_mode_tables_of_both_autopilots():
    px4 = autopilot_for(12)
    assert px4.encode_mode("MISSION", 2)[1] == pack_custom_mode(4, 4)
    assert px4.decode_mode(*px4.encode_mode("AUTO.LOITER", 2), 2) == "LOITER"
    assert px4.mode_from_command(1, 4, 5, 2) == "RTL"
    ardupilot = autopilot_for(3)
    assert ardupilot.mode_name_for(FlightIntent.HOLD, 10) == "HOLD"  # Rover
    assert ardupilot.mode_name_for(FlightIntent.HOLD, 2) == "LOITER"  # Copter
    assert ardupilot.encode_mode("RTL", 1) == (1, 11)  # Plane
    assert ardupilot.mode_from_command(1, 6, 0, 2) == "RTL"
    with pytest.raises(UnknownModeError, match="ArduPilot has no mode 'WARP'"):
        ardupilot.encode_mode("WARP", 2)
    with pytest.raises(UnknownModeError, match="PX4 has no mode"):
        px4.set_mode_command("GUIDED", 2)
