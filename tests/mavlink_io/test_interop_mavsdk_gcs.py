"""MAVSDK (the C++ library, through PyPI's ``mavsdk`` 4 ctypes binding) as the ground
station, our simulated vehicle as the autopilot: a third-party implementation of the
same protocols finds it, uploads and downloads missions (also with 10 % loss on our
side), drives it through a mission and reads its position."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import mavsdk
import pytest
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionRaw
from mavsdk.plugins.mission_raw.mission_raw import MissionItem as RawItem
from mavsdk.plugins.telemetry import Telemetry
from test_sim_support import survey_items

from mavlink_io.sim import SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.sim.geo import offset_m
from mavlink_io.sim.storage import stored_item
from mavlink_io.types import MissionItem

pytestmark = pytest.mark.interop


@contextmanager
def mavsdk_ground_station(sim: SimVehicle) -> Iterator[object]:
    """A MAVSDK ground station connected to ``sim``; yields the discovered system."""
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    with mavsdk.Mavsdk(config) as gcs:
        result = gcs.add_any_connection(f"udpout://127.0.0.1:{sim.udp_port}")
        assert result == mavsdk.ConnectionResult.SUCCESS
        system = gcs.first_autopilot(5.0)
        assert system is not None, "MAVSDK did not discover the simulated vehicle"
        yield system


def raw_items(items: list[MissionItem]) -> list[RawItem]:
    # MAVSDK insists on exactly one item flagged current.
    return [RawItem(seq=i.seq, frame=i.frame, command=i.command, current=int(i.seq == 0),
                    autocontinue=int(i.autocontinue), param1=i.param1, param2=i.param2,
                    param3=i.param3, param4=i.param4, x=i.latitude_e7, y=i.longitude_e7,
                    z=i.altitude_m, mission_type=0) for i in items]


def as_tuple(item: RawItem) -> tuple:
    return (item.seq, item.frame, item.command, item.param1, item.param2, item.param3,
            item.param4, item.x, item.y, item.z, item.mission_type)


@pytest.mark.parametrize("flavour, autopilot", [("px4", mavsdk.Autopilot.PX4),
                                                ("ardupilot", mavsdk.Autopilot.ARDUPILOT)])
def test_mavsdk_discovers_the_vehicle_and_its_firmware(flavour: str, autopilot: int) -> None:
    with SimVehicle(SimVehicleConfig(system_id=9, autopilot=flavour)) as sim, \
            mavsdk_ground_station(sim) as system:
        assert system.get_system_id() == 9
        assert system.autopilot_type() == autopilot
        assert system.is_connected()


@pytest.mark.slow
@pytest.mark.parametrize("flavour, loss_rate, count", [
    ("px4", 0.0, 200), ("ardupilot", 0.0, 200), ("px4", 0.1, 15)])
def test_mavsdk_uploads_and_downloads_a_mission(flavour: str, loss_rate: float,
                                                count: int) -> None:
    with SimVehicle(SimVehicleConfig(autopilot=flavour, seed=3)) as sim, \
            mavsdk_ground_station(sim) as system:
        sim.faults.loss_rate = loss_rate  # both directions, on the vehicle's side
        mission = MissionRaw(system)
        sent = raw_items(survey_items(count, sim.config.home))
        mission.upload_mission(sent)
        assert len(sim.state.mission) == count
        got = mission.download_mission()
        assert len(got) == count
        first = 1 if flavour == "ardupilot" else 0  # ArduPilot reads seq 0 back as home
        # What comes back is what the firmware keeps (ArduPilot: frame 6 reads as 3).
        kept = raw_items([stored_item(flavour, 2, i) for i in survey_items(count, sim.config.home)])
        assert [as_tuple(i) for i in got[first:]] == [as_tuple(i) for i in kept[first:]]
        if first:
            home = sim.config.home
            assert (got[0].x, got[0].y) == (round(home[0] * 1e7), round(home[1] * 1e7))
        assert sim.errors == []


@pytest.mark.slow
@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_mavsdk_flies_the_mission_and_reads_the_position(flavour: str) -> None:
    # MAVSDK asks for position and battery streams itself, never for SYS_STATUS (whose
    # PREARM_CHECK bit is its is_armable): stock PX4 streams it, stock ArduCopter streams
    # nothing, so the ArduPilot vehicle here has its SRn_ stream rates set, as a port
    # configured for a ground station has.
    rates = TelemetryRates() if flavour == "ardupilot" else None
    with SimVehicle(SimVehicleConfig(autopilot=flavour, time_scale=20.0,
                                     telemetry=rates)) as sim, \
            mavsdk_ground_station(sim) as system:
        mission = MissionRaw(system)
        mission.upload_mission(raw_items(survey_items(60, sim.config.home)))
        positions: list[tuple[float, float, float, float]] = []
        lock = threading.Lock()

        def on_position(p: object, _user_data: object) -> None:
            with lock:
                positions.append((time.monotonic(), p.latitude_deg, p.longitude_deg,
                                  p.relative_altitude_m))

        telemetry = Telemetry(system)
        telemetry.subscribe_position(on_position)
        # MAVSDK's own readiness test: SYS_STATUS's PREARM_CHECK health bit, set once
        # the simulated GPS has its fix (arming before that is refused, as on the real
        # firmware).
        deadline = time.monotonic() + 10.0
        while not telemetry.health().is_armable and time.monotonic() < deadline:
            time.sleep(0.1)
        assert telemetry.health().is_armable
        Action(system).arm()
        mission.start_mission()  # MAVSDK picks the firmware's mission mode itself
        assert sim.wait_for(lambda s: s.armed and s.relative_altitude_m > 20, 5.0)
        time.sleep(0.6)
        with lock:
            seen = list(positions)
        state = sim.state
        assert state.mode == ("MISSION" if flavour == "px4" else "AUTO")
        # What MAVSDK reports is where the vehicle is: its latest position is within
        # the distance flown in one telemetry period of the vehicle's own state.
        _, lat, lon, alt = seen[-1]
        step_m = state.cruise_speed_m_s * sim.config.time_scale * 0.25
        assert math.hypot(*offset_m(lat, lon, state.latitude_deg, state.longitude_deg)) < step_m
        assert alt == pytest.approx(state.relative_altitude_m, abs=3 * 0.25 * 20)
        assert len({(round(p[1], 6), round(p[2], 6)) for p in seen}) >= 2  # it is moving
