"""Flying, commands, telemetry and routing over the wire; many vehicles at once."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import pytest
from test_sim_support import MiniGcs, quiet_config, start_mission, survey_items

from mavlink_io.autopilots import FlightIntent
from mavlink_io.sim import MissionServerSettings, SimFleet, SimVehicle, TelemetryRates
from mavlink_io.sim.geo import offset_m
from mavlink_io.sim.kinematics import FixedWingFlight, MultirotorFlight
from mavlink_io.sim.vehicle_model import Behaviour, VehicleModel, VehicleParams
from mavlink_io.types import MissionItem, MissionResult, MissionType
from mavlink_io.wire import message_id


def _true_airspeed(state) -> float:
    """AIRSPEED_CRUISE 22 m/s is an equivalent airspeed: flown as TAS (AP_TECS.cpp)."""
    return 22.0 * FixedWingFlight.eas2tas(state.altitude_amsl_m)

ARMED_FLAG = 128


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_survey_is_flown_and_reported_like_an_autopilot(flavour: str) -> None:
    rates = TelemetryRates.quiet().with_changes(global_position_int_hz=20.0)
    with SimVehicle(quiet_config(autopilot=flavour, time_scale=100.0, telemetry=rates)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        user_items = survey_items(20, sim.config.home)
        items = sim.autopilot.to_vehicle_list(user_items, MissionType.MISSION)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        start_mission(gcs, sim)
        assert gcs.recv("HEARTBEAT", 2.0, lambda m: m.base_mode & ARMED_FLAG) is not None
        assert sim.wait_for(lambda s: not s.armed, 10.0), sim.state
        time.sleep(0.1)
        reached = [m.seq for m in gcs.history if m.get_type() == "MISSION_ITEM_REACHED"]
        first = sim.autopilot.vehicle_seq(0)
        assert reached == list(range(first, first + len(user_items)))
        currents = {m.seq for m in gcs.history if m.get_type() == "MISSION_CURRENT"}
        assert set(range(first, first + len(user_items))) <= currents
        positions = [m for m in gcs.history if m.get_type() == "GLOBAL_POSITION_INT"]
        assert max(p.relative_alt for p in positions) == pytest.approx(30_000, abs=50)
        # Each corner is rounded: within WPNAV_RADIUS (ArduCopter) or NAV_ACC_RAD (PX4).
        flight = sim.model.params.flight
        assert isinstance(flight, MultirotorFlight)
        within_m = flight.waypoint_radius_m + 0.01
        track = sim.track()
        for item in user_items:
            assert min(math.hypot(*offset_m(p.latitude_deg, p.longitude_deg,
                                            item.latitude_e7 * 1e-7, item.longitude_e7 * 1e-7))
                       for p in track) < within_m
        state = sim.state
        assert state.relative_altitude_m == 0.0 and state.battery_fraction < 1.0
        assert state.mission_state.value == "complete"
        mode = sim.autopilot.mode_name_for(FlightIntent.LAND, 2)
        assert state.mode == mode  # the mission ended without a land item: it landed
        assert sim.errors == []


def test_guided_takeoff_then_return_to_launch_on_ardupilot() -> None:
    with SimVehicle(quiet_config(time_scale=50.0)) as sim, MiniGcs(sim.connection_string) as gcs:
        ap = sim.autopilot
        assert gcs.command(400, 1.0) == 0  # arm
        assert gcs.command(22, 0, 0, 0, 0, 0, 0, 12.0) == 4  # not in GUIDED: FAILED
        assert gcs.recv("STATUSTEXT", where=lambda m: "GUIDED" in m.text) is not None
        guided = ap.set_mode_command("GUIDED", 2)
        assert gcs.command(176, guided.param1, guided.param2) == 0
        assert gcs.command(22, 0, 0, 0, 0, 0, 0, 12.0) == 0
        assert sim.wait_for(lambda s: s.relative_altitude_m == pytest.approx(12.0), 5.0)
        assert gcs.command(400, 0.0) == 4  # no disarm in flight without force
        assert gcs.command(20) == 0  # RTL
        hb = gcs.recv("HEARTBEAT", 2.0, lambda m: ap.decode_mode(m.base_mode, m.custom_mode, 2)
                      == "RTL")
        assert hb is not None
        assert sim.wait_for(lambda s: not s.armed, 10.0)
        state = sim.state
        assert (state.latitude_deg, state.longitude_deg) == pytest.approx(sim.config.home[:2])
        assert max(p.relative_altitude_m for p in sim.track()) == pytest.approx(15.0)  # RTL_ALT


def test_px4_takeoff_mode_uses_amsl_altitude_and_then_holds() -> None:
    with SimVehicle(quiet_config(autopilot="px4", time_scale=50.0)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        home_amsl = sim.config.home[2]
        assert gcs.command(400, 1.0) == 0
        assert gcs.command(22, 0, 0, 0, math.nan, math.nan, math.nan, home_amsl + 8.0) == 0
        assert sim.state.mode == "TAKEOFF"
        assert sim.wait_for(lambda s: s.mode == "LOITER", 5.0)
        assert sim.state.relative_altitude_m == pytest.approx(8.0)
        assert gcs.command(21) == 0  # NAV_LAND
        assert sim.wait_for(lambda s: not s.armed, 10.0)


def test_mission_mode_needs_a_mission_and_uploads_can_be_denied_in_flight() -> None:
    settings = MissionServerSettings(deny_upload_while_flying=True)
    with SimVehicle(quiet_config(autopilot="px4", time_scale=10.0,
                                 mission_server=settings)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        mission = sim.autopilot.set_mode_command("MISSION", 2)
        assert gcs.command(176, mission.param1, mission.param2, mission.param3) == 4
        assert gcs.recv("STATUSTEXT", where=lambda m: "no mission" in m.text) is not None
        assert gcs.command(300) == 4  # MISSION_START: FAILED as well
        items = survey_items(10, sim.config.home)
        assert gcs.upload(items) == MissionResult.ACCEPTED
        assert gcs.command(300) == 0
        assert gcs.command(400, 1.0) == 0
        assert sim.wait_for(lambda s: s.relative_altitude_m > 5, 5.0)
        assert gcs.upload(items[:3]) == MissionResult.DENIED
        assert gcs.command(193, 0.0) == 0  # pause: hold where it is
        assert sim.wait_for(lambda s: s.mode == "LOITER" and s.ground_speed_m_s == 0, 2.0)
        assert gcs.command(400, 0.0, 21196.0) == 0  # forced disarm


def test_telemetry_content_and_message_intervals() -> None:
    every_stream = TelemetryRates().with_changes(home_position_hz=2.0)
    with SimVehicle(quiet_config(telemetry=every_stream)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        home = sim.config.home
        names = ["GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD", "SYS_STATUS", "BATTERY_STATUS",
                 "GPS_RAW_INT", "EXTENDED_SYS_STATE", "HOME_POSITION", "MISSION_CURRENT"]
        got = {n: gcs.recv(n, 6.0) for n in names}
        assert all(got.values()), [n for n, m in got.items() if m is None]
        pos = got["GLOBAL_POSITION_INT"]
        assert (pos.lat, pos.lon, pos.alt) == (round(home[0] * 1e7), round(home[1] * 1e7),
                                               round(home[2] * 1000))
        assert got["HOME_POSITION"].latitude == round(home[0] * 1e7)
        assert got["SYS_STATUS"].battery_remaining == 100
        assert got["BATTERY_STATUS"].voltages[0] == 4200
        assert got["EXTENDED_SYS_STATE"].landed_state == 1  # on the ground
        assert gcs.command(512, float(message_id("AUTOPILOT_VERSION"))) == 0
        version = gcs.recv("AUTOPILOT_VERSION")
        assert version is not None and version.capabilities & 4  # MISSION_INT
        # SET_MESSAGE_INTERVAL: 20 Hz position, then off.
        assert gcs.command(511, float(message_id("GLOBAL_POSITION_INT")), 50_000.0) == 0
        time.sleep(0.1)
        gcs.drain()
        time.sleep(0.5)
        count = sum(1 for m in gcs.inbox if m.get_type() == "GLOBAL_POSITION_INT")
        assert 7 <= count <= 13
        assert gcs.command(511, float(message_id("GLOBAL_POSITION_INT")), -1.0) == 0
        time.sleep(0.05)
        gcs.drain()
        assert gcs.recv("GLOBAL_POSITION_INT", 0.6) is None
        assert gcs.command(511, float(message_id("COMMAND_ACK")), 1000.0) == 3  # not a stream


def test_routes_tunnel_between_ground_station_and_companion() -> None:
    with SimVehicle(quiet_config(tcp_port=0)) as sim, MiniGcs(sim.connection_string) as gcs, \
            MiniGcs(sim.tcp_connection_string, system_id=1, component_id=191) as companion:
        assert gcs.wait_heartbeat() is not None and companion.wait_heartbeat() is not None
        payload = list(b"negotiation offer 1".ljust(128, b"\0"))
        companion.send("TUNNEL", target_system=255, target_component=190, payload_type=42000,
                       payload_length=19, payload=payload)
        tunnel = gcs.recv("TUNNEL")
        assert tunnel is not None and (tunnel.get_srcSystem(), tunnel.get_srcComponent()) == (1, 191)
        assert bytes(tunnel.payload[:19]) == b"negotiation offer 1"
        gcs.send("TUNNEL", target_system=1, target_component=191, payload_type=42000,
                 payload_length=3, payload=list(b"ack".ljust(128, b"\0")))
        back = companion.recv("TUNNEL")
        assert back is not None and back.get_srcSystem() == 255
        # Broadcasts reach the other side; messages for unknown systems reach nobody.
        assert gcs.recv("HEARTBEAT", 2.0, lambda m: m.get_srcComponent() == 191) is not None
        companion.send("TUNNEL", target_system=42, target_component=0, payload_type=42000,
                       payload_length=1, payload=[1] * 128)
        assert gcs.recv("TUNNEL", 0.3) is None
        assert sim.errors == []


def test_fleet_behind_one_shared_port() -> None:
    base = quiet_config()
    with SimFleet.spawn(3, base, autopilots=["ardupilot", "px4"], shared_udp_port=0) as fleet:
        assert [v.autopilot.name for v in fleet] == ["ardupilot", "px4", "ardupilot"]
        with MiniGcs(fleet.shared_connection_string) as gcs:
            for sysid in (1, 2, 3):
                assert gcs.wait_heartbeat(system_id=sysid) is not None
            items = survey_items(5, fleet[2].config.home)
            assert gcs.upload(items, target=2) == MissionResult.ACCEPTED
            assert len(fleet[2].state.mission) == 5
            assert fleet[1].state.mission == () and fleet[3].state.mission == ()
            assert gcs.command(400, 1.0, target=3) == 0
            assert fleet.wait_all(lambda s: s.armed == (s.system_id == 3), 2.0)
        homes = [v.config.home for v in fleet]
        assert offset_m(*homes[0][:2], *homes[1][:2])[1] == pytest.approx(20.0, abs=0.01)
        with MiniGcs(fleet.connection_strings[1]) as own:
            assert own.wait_heartbeat(system_id=1) is not None


def test_fleet_in_child_processes_starts_answers_and_stops() -> None:
    from mavlink_io.sim.process import SimFleetProcess

    fleet = SimFleetProcess(2, autopilots=["ardupilot", "px4"], process_per_vehicle=True)
    with fleet:
        assert sorted(fleet.connection_strings) == [1, 2]
        for sysid, connection in fleet.connection_strings.items():
            with MiniGcs(connection) as gcs:
                hb = gcs.wait_heartbeat(system_id=sysid)
                assert hb is not None and hb.autopilot == (3 if sysid == 1 else 12)
        procs = list(fleet._procs)
    assert all(p.returncode == 0 for p in procs)  # each child exited cleanly on stdin EOF


def test_arduplane_mission_ends_in_rtl_loitering_over_home_and_stays_armed() -> None:
    """ArduPlane/commands_logic.cpp: NAV_RETURN_TO_LAUNCH sets mode RTL, and
    ArduPlane/mode_rtl.cpp loiters over home for good: the plane never lands by itself."""
    with SimVehicle(quiet_config(vehicle_type=1, cruise_speed_m_s=22.0, rtl_altitude_m=60.0,
                                 time_scale=400.0)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        home = sim.config.home
        takeoff = MissionItem(0, 22, frame=6, param1=15.0, altitude_m=50.0)
        legs = survey_items(4, home, spacing_e7=4000, altitude_m=50.0)  # ~45 m lanes
        items = [takeoff, *(MissionItem(i + 1, 16, frame=6, latitude_e7=p.latitude_e7,
                                        longitude_e7=p.longitude_e7, altitude_m=50.0)
                            for i, p in enumerate(legs)), MissionItem(5, 20, frame=2)]
        vehicle_items = sim.autopilot.to_vehicle_list(items, MissionType.MISSION)
        assert gcs.upload(vehicle_items) == MissionResult.ACCEPTED
        start_mission(gcs, sim)
        assert sim.wait_for(lambda s: s.mode == "RTL", 20.0), sim.state
        hb = gcs.recv("HEARTBEAT", 3.0, lambda m: sim.autopilot.decode_mode(
            m.base_mode, m.custom_mode, 1) == "RTL")
        assert hb is not None and hb.base_mode & ARMED_FLAG
        entered_s = sim.state.sim_time_s
        assert sim.wait_for(lambda s: s.sim_time_s > entered_s + 400.0, 20.0)
        state = sim.state
        flight = sim.model.params.flight
        assert isinstance(flight, FixedWingFlight)
        radius_m = flight.loiter_circle_radius_m(None, 22.0)
        distance_m = math.hypot(*offset_m(state.latitude_deg, state.longitude_deg, *home[:2]))
        assert state.armed and state.mode == "RTL" and state.landed_state.value == "in_air"
        assert abs(distance_m - radius_m) < 10.0 and state.ground_speed_m_s == pytest.approx(_true_airspeed(state), rel=5e-3)
        assert state.relative_altitude_m == pytest.approx(60.0)
        assert not [e for e in sim.events() if e.kind in ("landed", "disarmed")]
        assert sim.errors == []


@pytest.mark.parametrize("vehicle_type", [2, 1])
def test_the_time_scale_changes_nothing_of_the_flight(vehicle_type: int) -> None:
    """The airframe models step at a fixed tick of simulated time: at 100x and at 500x the
    track relative to the mission's first movement is the same, point for point."""
    def flown(time_scale: float) -> list[tuple[float, float, float, float, int]]:
        # A track point every tick (0.1 s): the flight starts at a tick, so the samples
        # are the same ticks whatever the wall-clock gap between arming and the mode
        # switch (that gap is wall time x scale, and ArduCopter refuses to arm in AUTO,
        # mavlink_io/sim/arming.py, so a GCS sends two commands).
        with SimVehicle(quiet_config(vehicle_type=vehicle_type, time_scale=time_scale,
                                     cruise_speed_m_s=12.0, track_interval_s=0.1)) as sim, \
                MiniGcs(sim.connection_string) as gcs:
            legs = survey_items(6, sim.config.home, spacing_e7=3000, altitude_m=40.0)
            items = [MissionItem(0, 22, frame=6, altitude_m=40.0),
                     *(MissionItem(i + 1, 16, frame=6, latitude_e7=p.latitude_e7,
                                   longitude_e7=p.longitude_e7, altitude_m=40.0)
                       for i, p in enumerate(legs))]
            assert gcs.upload(sim.autopilot.to_vehicle_list(items, MissionType.MISSION)) \
                == MissionResult.ACCEPTED
            start_mission(gcs, sim)
            assert sim.wait_for(lambda s: s.armed, 5.0)
            parked = sim.track()[0]
            assert sim.wait_for(lambda s: s.sim_time_s > parked.time_s + 160.0, 30.0)
            moving = [p for p in sim.track()
                      if (p.latitude_deg, p.longitude_deg, p.relative_altitude_m)
                      != (parked.latitude_deg, parked.longitude_deg, parked.relative_altitude_m)]
            first = moving[0].time_s
            return [(p.time_s - first, p.latitude_deg, p.longitude_deg, p.relative_altitude_m,
                     p.mission_seq) for p in moving if p.time_s <= first + 140.0]

    slow, fast = flown(100.0), flown(500.0)
    assert len(slow) > 600 and len(slow) == len(fast)
    for a, b in zip(slow, fast, strict=True):
        assert a[4] == b[4] and a[:4] == pytest.approx(b[:4], abs=1e-9)


def _jump_loop(home: tuple[float, float, float]) -> list[MissionItem]:
    """A waypoint, then DO_CHANGE_SPEED and a DO_JUMP back to it forever: once there,
    the loop's items take no time."""
    (waypoint,) = survey_items(1, home)
    return [waypoint,
            MissionItem(seq=1, command=178, frame=2, param1=1.0, param2=5.0, param3=-1.0),
            MissionItem(seq=2, command=177, frame=2, param1=1.0, param2=-1.0)]


def test_a_mission_that_jumps_in_a_loop_without_flying_is_dropped_and_said() -> None:
    with SimVehicle(quiet_config(autopilot="px4", time_scale=50.0)) as sim, \
            MiniGcs(sim.connection_string) as gcs:
        assert gcs.upload(_jump_loop(sim.config.home)) == MissionResult.ACCEPTED
        start_mission(gcs, sim)
        said = gcs.recv("STATUSTEXT", 10.0, lambda m: "loops without flying" in m.text)
        assert said is not None
        assert sim.errors == []


def test_the_ideal_point_model_drops_a_jump_loop_too() -> None:
    model = VehicleModel(VehicleParams(cruise_speed_m_s=10.0), home=(47.0, 8.0, 500.0))
    model.load_mission([MissionItem(0, 22, altitude_m=20.0),
                        *(replace(item, seq=item.seq + 1) for item in _jump_loop(model.home))])
    model.set_behaviour(Behaviour.MISSION)
    model.arm()
    texts = [e.text for e in model.step(60.0) if e.kind == "text"]
    assert "mission loops without flying" in texts
