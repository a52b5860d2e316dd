"""The simulator as a mission-protocol server, over real loopback sockets."""

from __future__ import annotations

import time

import pytest
from test_sim_support import MiniGcs, quiet_config, survey_items

from mavlink_io.sim import MissionServerSettings, SimVehicle
from mavlink_io.types import MissionItem, MissionResult, MissionType


@pytest.fixture(params=["ardupilot", "px4"])
def flavour(request: pytest.FixtureRequest) -> str:
    return request.param


def test_upload_and_download_round_trip_in_both_flavours(flavour: str) -> None:
    with SimVehicle(quiet_config(autopilot=flavour)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.wait_heartbeat() is not None
        items = survey_items(60, sim.config.home)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        got = gcs.download()
        assert got is not None and len(got) == len(items)
        first = 1 if flavour == "ardupilot" else 0
        # ArduPilot returns a relative-altitude item in MAV_FRAME_GLOBAL_RELATIVE_ALT (3)
        # whatever relative frame it was sent in (AP_Mission.cpp: mission_cmd_to_mavlink_int).
        frame = 3 if flavour == "ardupilot" else 6
        for item, msg in list(zip(items, got, strict=True))[first:]:
            assert (msg.seq, msg.command, msg.frame, msg.x, msg.y, msg.z) == (
                item.seq, item.command, frame, item.latitude_e7, item.longitude_e7,
                item.altitude_m)
        if flavour == "ardupilot":  # seq 0 reads back as the vehicle's home, in AMSL
            home = sim.config.home
            assert (got[0].frame, got[0].x, got[0].y, got[0].z) == (
                0, round(home[0] * 1e7), round(home[1] * 1e7), pytest.approx(home[2]))
        assert [m.seq for m in got if m.current] == [first]
        assert len(sim.state.mission) == len(items)
        assert sim.errors == []


@pytest.mark.parametrize("style", ["legacy", "mixed"])
def test_legacy_mission_request_style(style: str) -> None:
    settings = MissionServerSettings(request_style=style)  # type: ignore[arg-type]
    with SimVehicle(quiet_config(mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        items = survey_items(6, sim.config.home)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        kinds = [m.get_type() for m in gcs.history if m.get_type().startswith("MISSION_REQUEST")]
        expected = (["MISSION_REQUEST"] * 6 if style == "legacy"
                    else ["MISSION_REQUEST_INT", "MISSION_REQUEST"] * 3)
        assert kinds == expected
        # A legacy request is answered with the legacy float item, as ArduPilot answers it.
        gcs.send("MISSION_REQUEST", target_system=1, target_component=1, seq=3, mission_type=0)
        legacy = gcs.recv("MISSION_ITEM")
        assert legacy is not None and legacy.seq == 3
        assert legacy.x == pytest.approx(items[3].latitude_e7 * 1e-7, abs=1e-5)


def test_error_answers_name_the_problem() -> None:
    settings = MissionServerSettings(mission_capacity=20, nack_out_of_sequence=True,
                                     supported_commands=frozenset({16, 22}))
    # PX4 numbering: seq 0 is a real item, checked like the others (ArduPilot's home
    # slot at seq 0 is accepted whatever it holds).
    with SimVehicle(quiet_config(autopilot="px4", mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        home = sim.config.home
        assert gcs.upload(survey_items(21, home)) == MissionResult.NO_SPACE

        bad_frame = [MissionItem(0, 16, frame=1, latitude_e7=1, longitude_e7=1)]
        assert gcs.upload(bad_frame) == MissionResult.UNSUPPORTED_FRAME
        off_globe = [MissionItem(0, 16, latitude_e7=950_000_000, longitude_e7=1)]
        assert gcs.upload(off_globe) == MissionResult.INVALID_PARAM5_X
        unsupported = [MissionItem(0, 178, frame=2, param2=5.0)]  # not in supported_commands
        assert gcs.upload(unsupported) == MissionResult.UNSUPPORTED
        fence_in_mission = [MissionItem(0, 5001, param1=3, latitude_e7=1, longitude_e7=1)]
        assert gcs.upload(fence_in_mission) == MissionResult.UNSUPPORTED

        # An item ahead of the one requested: INVALID_SEQUENCE, and the transfer goes on.
        items = survey_items(3, home)
        gcs.drain()
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=3, mission_type=0)
        assert gcs.recv("MISSION_REQUEST_INT").seq == 0
        send_item(gcs, items[2])
        ack = gcs.recv("MISSION_ACK")
        assert ack is not None and ack.type == MissionResult.INVALID_SEQUENCE
        assert gcs.upload(items) == MissionResult.ACCEPTED
        assert sim.errors == []


def test_second_uploader_and_reader_are_denied_mid_upload() -> None:
    with SimVehicle(quiet_config()) as sim, MiniGcs(sim.connection_string) as first, \
            MiniGcs(sim.connection_string, system_id=254) as second:
        first.send("MISSION_COUNT", target_system=1, target_component=1, count=5, mission_type=0)
        assert first.recv("MISSION_REQUEST_INT") is not None
        second.send("MISSION_COUNT", target_system=1, target_component=1, count=2,
                    mission_type=0)
        assert second.recv("MISSION_ACK").type == MissionResult.DENIED
        second.send("MISSION_REQUEST_LIST", target_system=1, target_component=1, mission_type=0)
        assert second.recv("MISSION_ACK").type == MissionResult.DENIED
        # A fence upload is a different list: it is not blocked by the mission upload.
        fence = [MissionItem(i, 5001, param1=3, latitude_e7=473977000 + 1000 * i,
                             longitude_e7=85455000 + 700 * (i % 2), mission_type=MissionType.FENCE)
                 for i in range(3)]
        assert second.upload(fence, mission_type=1) == MissionResult.ACCEPTED


def test_fence_and_rally_lists_and_clear() -> None:
    with SimVehicle(quiet_config(autopilot="px4")) as sim, MiniGcs(sim.connection_string) as gcs:
        fence = [MissionItem(i, 5002, param1=4, latitude_e7=473977000 + 500 * (i // 2),
                             longitude_e7=85455000 + 500 * (i % 2)) for i in range(4)]
        fence.append(MissionItem(4, 5004, param1=25.0, latitude_e7=473977200,
                                 longitude_e7=85455200))  # a no-fly circle of 25 m
        rally = [MissionItem(0, 5100, latitude_e7=473978000, longitude_e7=85456000,
                             altitude_m=20.0)]
        assert gcs.upload(fence, mission_type=1) == MissionResult.ACCEPTED
        assert gcs.upload(rally, mission_type=2) == MissionResult.ACCEPTED
        too_few = [MissionItem(0, 5001, param1=2, latitude_e7=1, longitude_e7=1)]
        assert gcs.upload(too_few, mission_type=1) == MissionResult.INVALID_PARAM1
        assert [m.command for m in gcs.download(mission_type=1)] == [5002] * 4 + [5004]
        assert len(sim.state.fence) == 5 and len(sim.state.rally) == 1
        gcs.send("MISSION_CLEAR_ALL", target_system=1, target_component=1, mission_type=255)
        assert gcs.recv("MISSION_ACK").type == MissionResult.ACCEPTED
        assert sim.state.fence == () and sim.state.rally == () and sim.state.mission == ()


def test_rerequest_on_timeout_and_cancel_after_silence() -> None:
    settings = MissionServerSettings(item_request_timeout_s=0.1, transfer_timeout_s=0.6)
    with SimVehicle(quiet_config(mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=2, mission_type=0)
        t0 = time.monotonic()
        ack = gcs.recv("MISSION_ACK", timeout_s=3.0)
        elapsed = time.monotonic() - t0
        assert ack is not None and ack.type == MissionResult.OPERATION_CANCELLED
        # Not before the transfer timeout (0.6 s): the re-requests came first.
        assert elapsed > 0.5
        requests = [m for m in gcs.history if m.get_type() == "MISSION_REQUEST_INT"]
        assert len(requests) >= 4 and {m.seq for m in requests} == {0}
        assert sim.state.mission == ()  # the old (empty) mission stays


def test_repeated_count_and_repeated_last_item_are_answered_not_restarted() -> None:
    with SimVehicle(quiet_config(autopilot="px4")) as sim, MiniGcs(sim.connection_string) as gcs:
        items = survey_items(4, sim.config.home)
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=4, mission_type=0)
        for seq in range(2):
            assert gcs.recv("MISSION_REQUEST_INT").seq == seq
            send_item(gcs, items[seq])
        assert gcs.recv("MISSION_REQUEST_INT").seq == 2
        # The client missed our requests and repeats its COUNT: we ask for 2 again, not 0.
        gcs.send("MISSION_COUNT", target_system=1, target_component=1, count=4, mission_type=0)
        assert gcs.recv("MISSION_REQUEST_INT").seq == 2
        for seq in (2, 3):
            send_item(gcs, items[seq])
        assert gcs.recv("MISSION_ACK").type == MissionResult.ACCEPTED
        send_item(gcs, items[3])  # our ACK was "lost": the last item comes again
        assert gcs.recv("MISSION_ACK").type == MissionResult.ACCEPTED
        assert len(sim.state.mission) == 4


def test_set_current_is_reported() -> None:
    with SimVehicle(quiet_config(autopilot="px4")) as sim, MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(survey_items(5, sim.config.home)) == MissionResult.ACCEPTED
        gcs.send("MISSION_SET_CURRENT", target_system=1, target_component=1, seq=3)
        assert gcs.recv("MISSION_CURRENT", where=lambda m: m.seq == 3) is not None
        assert sim.state.mission_seq == 3
        assert gcs.command(224, 1.0) == 0  # MAV_CMD_DO_SET_MISSION_CURRENT
        assert sim.state.mission_seq == 1
        assert gcs.command(224, 9.0) == 4  # no item 9: FAILED
        assert gcs.recv("STATUSTEXT", where=lambda m: "does not exist" in m.text) is not None


def send_item(gcs: MiniGcs, item: MissionItem, mission_type: int = 0) -> None:
    gcs.send("MISSION_ITEM_INT", target_system=1, target_component=1, seq=item.seq,
             frame=item.frame, command=item.command, current=0, autocontinue=1,
             param1=item.param1, param2=item.param2, param3=item.param3, param4=item.param4,
             x=item.latitude_e7, y=item.longitude_e7, z=item.altitude_m,
             mission_type=mission_type)
