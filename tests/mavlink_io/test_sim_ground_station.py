"""The project's own ground station against the simulator: the two halves of mavlink_io
meet (the simulator is tested against MiniGcs and MAVSDK elsewhere)."""

from __future__ import annotations

import pytest
from test_sim_support import quiet_config, survey_items

from mavlink_io.autopilots import FlightIntent
from mavlink_io.gcs import GroundStation
from mavlink_io.sim import SimVehicle
from mavlink_io.sim.storage import stored_item


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_ground_station_on_udpin_uploads_verifies_and_flies(flavour: str) -> None:
    with GroundStation("udpin:127.0.0.1:0") as gcs:
        port = gcs.links[0].local_port
        config = quiet_config(autopilot=flavour, time_scale=100.0, udp_port=None,
                              udp_targets=(("127.0.0.1", port),))  # SITL -> 14550 style
        with SimVehicle(config) as sim:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=5.0)
            items = survey_items(100, sim.config.home)
            report = vehicle.mission.upload(items)  # read back and compared
            assert report.verified and report.items == 100
            # Home slot handled on both sides; what comes back is what the firmware keeps.
            stored = [stored_item(flavour, 2, item) for item in items]
            assert vehicle.mission.download() == stored
            vehicle.action.arm()
            vehicle.action.start_mission()
            assert sim.wait_for(lambda s: s.mission_state.value == "complete", 10.0)
            assert sim.wait_for(lambda s: not s.armed, 10.0)
            land = sim.autopilot.mode_name_for(FlightIntent.LAND, 2)
            assert vehicle.telemetry.wait_for(lambda t: t.mode == land and t.armed is False, 3.0)
            assert sim.errors == []
